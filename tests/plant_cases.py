"""Random plants shared by the governor tests (test_csg, test_csg3, test_csg_output)."""

import deadtime as dt


def random_plant(rng, kind):
    """A random plant of one kind: 0 stable, 1 integrating, 2 unstable (first order with dead time), 3
    underdamped second order with dead time, possibly with a right-half-plane zero.

    The random numbers are drawn in a fixed order (K, T, L, then wn, z and the zero for kind 3), so a
    seeded generator gives the same plants whichever test draws them.
    """
    K, T, L = rng.uniform(0.2, 3), rng.uniform(0.3, 5), rng.uniform(0, 2)
    if kind < 3:
        return [dt.fopdt(K, T, L), dt.ipdt(K, L), dt.ufopdt(K, T, L)][kind]
    wn, z, nz = rng.uniform(0.5, 5), rng.uniform(0.05, 0.7), rng.uniform(-2, 2)
    return dt.DelayedTF([nz * wn ** 2, wn ** 2], [1.0, 2 * z * wn, wn ** 2], L)
