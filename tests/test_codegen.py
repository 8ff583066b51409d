"""The generated C of the PID + predictor + governor against the Python controller (issue 17, part 4).

Each configuration is compiled once with the system compiler (strict C99,
``-Wall -Wextra -Werror -pedantic``, ``-O2``) and its harness is fed many
samples per process call. Tolerances:

* double: ``|u_C - u_Py| <= 1e-12 max(1, |u_Py|)`` per sample, in closed
  loop (the same arithmetic in the same order; in practice the moves are
  bit-identical);
* float, fed the same ``r``, ``y`` and applied ``u`` as the Python
  controller: ``|u_C - u_Py| <= 4 eps_f (|u_Py| + G T)``, where ``eps_f = 2^-23``,
  ``T`` is the sum of the absolute values of the terms of both laws
  (``|v r| + sum |l_y y| + |l_u1 Δu(k-1)|`` for ``Δu_UC(k)`` and for
  ``Δu_UC(k+1)``) and ``G = max(1, |h12/h11|, |h12/h22|, |w|)`` the largest
  gain of the governor's projections (a heuristic scale, not a proof: float
  rounds each term, and the governor's projections scale that rounding by
  gains of the size of G). Measured: the worst sample uses
  about half of ``eps_f (|u| + G T)`` (24 random plants), an eighth on the case study.

Without a compiler the tests are skipped, except when ``CI=true`` (then they fail).
"""

import math
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

import deadtime as dt
from deadtime import codegen

EPS_F = 2.0 ** -23
TOL_D = 1e-12
MOTOR = dt.DelayedTF([2.0], [1.0, 12.0, 24.0])        # eq. 5.52
LIM = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))        # section 5.4
CASE = dict(r=dt.step(0.5, at=0.5), q=dt.step(5.0, at=1.5))


@pytest.fixture(scope="module")
def cc():
    path = codegen.find_compiler()
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail("no C compiler (cc, gcc or clang) on the PATH, and CI=true: install gcc")
        pytest.skip("no C compiler (cc, gcc or clang) on the PATH: the generated C cannot be compiled")
    return path


@pytest.fixture(scope="module")
def build(cc, tmp_path_factory):
    """build(controller, real) -> Harness, compiled once per (controller, real)."""
    cache = {}
    root = tmp_path_factory.mktemp("codegen")

    def make(ctrl, real="double"):
        key = (id(ctrl), real)
        if key not in cache:
            src = codegen.generate_c(ctrl, real=real, harness=True)
            exe, obj = codegen.compile_harness(src, root / f"c{len(cache)}", cc=cc)
            cache[key] = Harness(exe, obj, src, ctrl)
        return cache[key]

    return make


class Harness:
    def __init__(self, exe, obj, src, ctrl):
        self.exe, self.obj, self.src, self.ctrl = exe, obj, src, ctrl

    def run(self, lines):
        """Feed the command lines; one row of floats per output line."""
        proc = subprocess.run([str(self.exe)], input="\n".join(lines) + "\n", capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 0, proc.stderr
        return np.array([[float(v) for v in line.split()] for line in proc.stdout.splitlines()])


def python_run(ctrl, lines):
    """The same command script on the Python controller (and the same plant arithmetic as the harness)."""
    out = []
    a = b = yp = wp = ()
    nd = 0
    for line in lines:
        op, *args = line.split()
        if op == "R":
            ctrl.reset()
            yp, wp = [0.0] * len(a), [0.0] * (nd + len(b))
        elif op in ("C", "S"):
            u = ctrl.compute(float(args[0]), float(args[1]))
            if op == "S":
                ctrl.update(u)
            out.append((u, *ctrl.du_uc))
        elif op == "U":
            ctrl.update(float(args[0]))
        elif op == "P":
            na, nb, nd = (int(v) for v in args[:3])
            coef = [float(v) for v in args[3:]]
            a, b = coef[:na], coef[na:na + nb + 1]
            yp, wp = [0.0] * na, [0.0] * (nd + nb + 1)
        elif op == "L":
            r, noise, q = (float(v) for v in args)
            y = 0.0
            for ai, yi in zip(a, yp):
                y -= ai * yi
            for j, bj in enumerate(b):
                y += bj * wp[nd + j]
            u = ctrl.compute(r, y + noise)
            ctrl.update(u)
            yp = [y] + yp[:-1] if yp else yp
            wp = [u + q] + wp[:-1]
            out.append((y, u))
    return np.array(out)


def fed_lines(r, y, ua):
    """Reset, then compute(r, y) and update(u_applied) per sample."""
    lines = ["R"]
    for rk, yk, uk in zip(np.asarray(r, float).tolist(), np.asarray(y, float).tolist(), np.asarray(ua, float).tolist()):
        lines += [f"C {rk!r} {yk!r}", f"U {uk!r}"]
    return lines


def loop_lines(model, r, noise, q, extra_delay=0, gain=1.0):
    """A closed loop against the difference equation of ``model`` (b scaled by ``gain``, delay increased)."""
    a = [float(v) for v in model.a[1:]]
    b = [gain * float(v) for v in model.b]
    lines = [f"P {len(a)} {len(b) - 1} {model.d + extra_delay} " + " ".join(repr(v) for v in a + b), "R"]
    lines += [f"L {rk!r} {nk!r} {qk!r}" for rk, nk, qk in zip(r.tolist(), noise.tolist(), q.tolist())]
    return lines


def rel_err(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def float_bound(ctrl, r, y, ua):
    """eps_f (|u| + G T) per sample for the fed sequence (see the module docstring)."""
    d = ctrl.design
    ly, lyt = np.asarray(d.l_y, float), np.asarray(d.ly_tilde, float)
    lu1 = float(d.l_u[0]) if d.l_u.size else 0.0
    ny = ly.size
    yy = np.concatenate([np.zeros(ny - 1), y])
    uu = np.concatenate([[0.0, 0.0], ua])
    H = ctrl.csg.H
    Hi = np.linalg.inv(H)
    G = max(1.0, abs(H[0, 1] / H[0, 0]), abs(H[0, 1] / H[1, 1]), abs((Hi[0, 0] + Hi[0, 1]) / Hi.sum()))
    T = np.empty(len(r))
    for k in range(len(r)):
        yv = yy[k:k + ny][::-1]
        dup = uu[k + 1] - uu[k]
        T[k] = (abs(d.v_sum * r[k]) + np.abs(ly * yv).sum() + abs(lu1 * dup)
                + abs(d.v_tilde * r[k]) + np.abs(lyt * yv).sum() + abs(d.lu1_tilde * dup))
    return EPS_F * (np.abs(uu[1:-1]) + G * T)


def case_controller(limits=LIM, lam=0.0):
    return dt.pid_from_gpc(MOTOR, N=10, lam=lam, Ts=0.02).controller(limits)


# ------------------------------------------------------------------ the source itself
@pytest.mark.parametrize("real", ["double", "float"])
def test_strict_c99_no_libm_no_calls(build, real):
    h = build(case_controller(), real)
    # the controller's object file calls nothing at all: no libm, no libc, no allocation
    if shutil.which("nm"):
        nm = subprocess.run(["nm", "-u", str(h.obj)], capture_output=True, text=True, check=True)
        assert nm.stdout.split() == [], f"undefined symbols in the controller: {nm.stdout}"
    for text in (h.src.header, h.src.source):
        assert text.isascii()
        text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)      # the code, without its comments
        assert "/" not in text                                 # no division either
        for word in ("malloc", "free(", "math.h", "sqrt", "fabs", "fmin", "fmax", "INFINITY", "NAN", "static int",
                     "static double", "static float"):
            assert word not in text, word
    # every file-scope object is a static const
    decls = [line for line in h.src.source.splitlines() if line.startswith("static ")]
    assert decls and all(line.startswith("static const dt_real dt_") for line in decls)
    size = int(h.run(["Z"])[0, 0])
    assert size == h.src.state_bytes == (3 + 5) * (8 if real == "double" else 4)
    pi = dt.pid_from_gpc(dt.DelayedTF([1.0], [1.0, 1.0]), N=5, lam=0.1, Ts=0.1).controller(dt.Limits(u=(-1, 1)))
    hp = build(pi, real)
    assert int(hp.run(["Z"])[0, 0]) == hp.src.state_bytes == (2 + 5) * (8 if real == "double" else 4)


def test_literals_round_trip():
    ctrl = case_controller()
    src = codegen.generate_c(ctrl)
    vals = {line.split()[3]: line.split()[5].rstrip(";") for line in src.source.splitlines()
            if line.startswith("static const")}
    d = ctrl.design
    assert float(vals["dt_v_sum"]) == d.v_sum
    assert [float(vals[f"dt_ly{i}"]) for i in range(3)] == [float(v) for v in d.l_y]
    assert float(vals["dt_lu1_tilde"]) == d.lu1_tilde
    srcf = codegen.generate_c(ctrl, real="float")
    vf = {line.split()[3]: line.split()[5].rstrip(";") for line in srcf.source.splitlines()
          if line.startswith("static const")}
    assert all(v.endswith("f") for v in vf.values())
    assert float(np.float32(float(vf["dt_v_sum"][:-1]))) == float(np.float32(d.v_sum))


def test_refuses_what_it_does_not_support():
    d = dt.pid_from_gpc(MOTOR, N=10, lam=0.0, Ts=0.02)
    with pytest.raises(TypeError, match="GPCPIDController"):
        codegen.generate_c(dt.GPC(MOTOR, 10, Nu=2, lam=0.0, Ts=0.02))
    with pytest.raises(TypeError, match="GPCPIDController"):
        codegen.generate_c(d.controller(LIM, handling="bc"))
    with pytest.raises(ValueError, match="'csg' only"):
        codegen.generate_c(d.controller(LIM, handling="clip"))
    with pytest.raises(ValueError, match="'exact' only"):
        codegen.generate_c(d.controller(LIM, method="thesis"))
    with pytest.raises(ValueError, match="real"):
        codegen.generate_c(d.controller(LIM), real="long double")
    with pytest.raises(ValueError, match="prefix"):
        codegen.generate_c(d.controller(LIM), prefix="9x")
    with pytest.raises(ValueError, match="feedforward"):
        codegen.generate_c(dt.pid_from_gpc(MOTOR, N=10, lam=0.0, Ts=0.02, disturbance="input").controller(LIM))
    with pytest.raises(ValueError, match="no harness"):
        codegen.compile_harness(codegen.generate_c(d.controller(LIM)), "unused")


# ------------------------------------------------------------------ the case study (section 5.4)
def test_case_study_double_closed_loop(build):
    ctrl = case_controller()
    h = build(ctrl)
    # 1. the loop of section 5.4 simulated in Python (exact continuous plant, noise): the C is fed what
    #    the Python controller saw and applied, and must send the same controls
    res = dt.simulate(MOTOR, ctrl, 3.0, **CASE, noise_var=1e-6, seed=3)
    c = h.run(fed_lines(res.r, res.y_meas, res.u_applied))
    assert rel_err(c[:, 0], res.u) <= TOL_D
    u_prev = np.concatenate([[0.0], res.u_applied[:-1]])
    governed = np.abs(c[:, 0] - (u_prev + c[:, 1])) > 1e-9          # the move is not du_UC(k)
    assert governed.mean() > 0.3 and set(res.active[governed]) >= {"du_max", "du_min", "u_next"}
    # 2. the same loop closed in C, against the sampled motor (eq. 5.53) as a difference equation
    n = res.t.size
    rng = np.random.default_rng(53)
    lines = loop_lines(ctrl.design.gpc.model, res.r, rng.normal(0.0, 1e-3, n), res.q)
    c, p = h.run(lines), python_run(ctrl, lines)
    assert rel_err(c[:, 0], p[:, 0]) <= TOL_D and rel_err(c[:, 1], p[:, 1]) <= TOL_D
    governed = np.abs(c[1:, 1] - c[:-1, 1]) >= 1.0 - 1e-12
    assert governed.any() and (p[:, 1] >= 14.0 - 1e-12).any()     # on the increment and the magnitude limits


def test_case_study_float(build):
    ctrl = case_controller()
    h = build(ctrl, "float")
    res = dt.simulate(MOTOR, ctrl, 3.0, **CASE, noise_var=1e-6, seed=3)
    c = h.run(fed_lines(res.r, res.y_meas, res.u_applied))
    bound = float_bound(ctrl, res.r, res.y_meas, res.u_applied)
    assert np.all(np.abs(c[:, 0] - res.u) <= 4 * bound)
    # closed in C (float controller, double plant) against Python: the loops stay together
    rng = np.random.default_rng(54)
    lines = loop_lines(ctrl.design.gpc.model, res.r, rng.normal(0.0, 1e-3, res.t.size), res.q)
    cf, p = h.run(lines), python_run(ctrl, lines)
    assert np.max(np.abs(cf[:, 0] - p[:, 0])) < 1e-3 * np.max(np.abs(p[:, 0]))


# ------------------------------------------------------------------ random plants and tunings
def _random_case(rng):
    """A plant without dead time, its GPC tuning and limits that are active in a loop with noise and a load."""
    while True:
        kind = rng.integers(5)
        K = float(rng.uniform(0.3, 3.0)) * float(rng.choice([-1.0, 1.0]))
        T = float(rng.uniform(0.5, 5.0))
        if kind == 0:
            plant = dt.DelayedTF([K], [T, 1.0])                       # stable, first order: PI
        elif kind == 1:
            plant = dt.DelayedTF([K], [1.0, 0.0])                     # integrating: PI
        elif kind == 2:
            plant = dt.DelayedTF([K], [T, -1.0])                      # unstable: PI
        elif kind == 3:
            T2 = float(rng.uniform(0.2, 2.0))
            plant = dt.DelayedTF([K], [T * T2, T + T2, 1.0])          # stable, second order: PID
        else:
            wn, z = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.1, 0.6))
            plant = dt.DelayedTF([K * wn * wn], [1.0, 2 * z * wn, wn * wn])   # underdamped: PID
        Ts = T / float(rng.uniform(5, 30)) if kind != 4 else 1.0 / (wn * float(rng.uniform(5, 20)))
        lam = 0.0 if rng.random() < 0.25 else float(10 ** rng.uniform(-3, 1))
        try:
            design = dt.pid_from_gpc(plant, N=int(rng.integers(3, 25)), lam=lam, Ts=Ts)
        except ValueError:
            continue
        r_amp = float(rng.uniform(0.5, 2.0))
        u_ss = abs(r_amp / K)
        u_lim = (-float(rng.uniform(0.5, 2.0)) * u_ss - 0.1 * (kind == 1), float(rng.uniform(1.3, 3.0)) * u_ss + 0.1)
        du_lim = (-float(rng.uniform(0.02, 0.3)) * u_ss, float(rng.uniform(0.02, 0.3)) * u_ss)
        if K < 0:
            u_lim = (-u_lim[1], -u_lim[0])
        return design, dt.Limits(u=u_lim, du=du_lim), r_amp, u_ss


def test_random_plants_double_and_float(build):
    rng = np.random.default_rng(1717)
    n = 300
    worst_d, worst_f, governed = 0.0, 0.0, []
    for case in range(24):
        design, lim, r_amp, u_ss = _random_case(rng)
        ctrl = design.controller(lim)
        k1, k2 = int(rng.integers(5, 60)), int(rng.integers(120, 220))
        r = np.where(np.arange(n) >= k1, r_amp, 0.0) * np.where(np.arange(n) >= k2, float(rng.uniform(-1, 1)), 1.0)
        q = np.where(np.arange(n) >= int(rng.integers(150, 250)), float(rng.uniform(-0.5, 0.5)) * u_ss, 0.0)
        noise = rng.normal(0.0, 0.01 * r_amp, n)
        model = design.gpc.model
        lines = loop_lines(model, r, noise, q, extra_delay=int(rng.integers(0, 2)), gain=float(rng.uniform(0.8, 1.2)))
        c, p = build(ctrl).run(lines), python_run(ctrl, lines)
        err = max(rel_err(c[:, 0], p[:, 0]), rel_err(c[:, 1], p[:, 1]))
        assert err <= TOL_D, (case, design, lim)
        worst_d = max(worst_d, err)
        # the share of samples where the governor changed the unconstrained move
        fed = fed_lines(r, p[:, 0] + noise, p[:, 1])
        cd = build(ctrl).run(fed)
        governed.append(np.mean(np.abs(cd[:, 0] - (np.concatenate([[0.0], p[:-1, 1]]) + cd[:, 1])) > 1e-9))
        if case % 3 == 0:                                          # float: the same samples fed
            cf = build(ctrl, "float").run(fed)
            bound = float_bound(ctrl, r, p[:, 0] + noise, p[:, 1])
            ratio = np.max(np.abs(cf[:, 0] - p[:, 1]) / bound)
            assert ratio <= 4.0, (case, ratio)
            worst_f = max(worst_f, ratio)
    governed = np.array(governed)
    assert np.mean(governed > 0.0) >= 0.75 and governed.mean() > 0.1, governed
    print(f"double: worst relative error {worst_d:.1e}; float: worst error / eps_f (|u| + G T) {worst_f:.3f}; "
          f"governed samples {governed.mean():.0%}")


# ------------------------------------------------------------------ edge cases
EDGE = {
    "case study": LIM,
    "u only, lower limit infinite": dt.Limits(u=(-math.inf, 14.0)),
    "du only": dt.Limits(du=(-1.0, 1.0)),
    "no limits": None,
    "u upper limit infinite, du": dt.Limits(u=(0.0, math.inf), du=(-1.0, 1.0)),
    "zero-width du_min": dt.Limits(u=(0.0, 14.0), du=(0.0, 0.5)),
    "zero-width du_max": dt.Limits(u=(0.0, 14.0), du=(-0.5, 0.0)),
    "du wider than u": dt.Limits(u=(0.0, 2.0), du=(-5.0, 5.0)),
}


def _edge_script(lim, rng):
    """Command lines that put u(k-1) on the limits and push the move onto several limits at once."""
    ulo, uhi = lim.u if lim is not None and lim.u is not None else (-20.0, 20.0)
    ulo, uhi = max(ulo, -20.0), min(uhi, 20.0)
    dlo, dhi = lim.du if lim is not None and lim.du is not None else (-3.0, 3.0)
    lines = ["R"]
    for _ in range(400):
        kind = rng.integers(6)
        if kind == 0:                                   # u(k-1) exactly on a limit
            lines.append(f"U {float(rng.choice([ulo, uhi]))!r}")
        elif kind == 1:                                 # u(k-1) one full increment from a limit: u and du together
            lines.append(f"U {float(rng.choice([uhi - dhi, ulo - dlo]))!r}")
        elif kind == 2:
            lines.append(f"U {float(rng.uniform(ulo, uhi))!r}")
        r, y = (float(v) for v in rng.normal(0.0, 1.0, 2) * 10 ** rng.uniform(-3, 1, 2))
        if rng.random() < 0.3:
            y = r                                       # at rest on the reference
        lines.append(f"C {r!r} {y!r}")
    return lines


@pytest.mark.parametrize("name", list(EDGE))
def test_edge_cases(build, name):
    lim = EDGE[name]
    ctrl = case_controller(lim, lam=1e-4)
    rng = np.random.default_rng(sorted(EDGE).index(name))
    lines = _edge_script(lim, rng)
    c, p = build(ctrl).run(lines), python_run(ctrl, lines)
    assert rel_err(c[:, 0], p[:, 0]) <= TOL_D
    assert rel_err(c[:, 1:], p[:, 1:]) <= TOL_D
    if lim is not None and lim.u is not None and lim.du is not None:
        # some moves sit on a magnitude and an increment limit at the same sample
        ups = []
        up = 0.0
        for line in lines:
            if line[0] == "U":
                up = float(line.split()[1])
            elif line[0] == "C":
                ups.append(up)
        du = p[:, 0] - np.array(ups)
        on_u = np.isclose(p[:, 0], lim.u[0]) | np.isclose(p[:, 0], lim.u[1])
        on_du = np.isclose(du, lim.du[0]) | np.isclose(du, lim.du[1])
        assert np.any(on_u & on_du)
    fc = build(ctrl, "float").run(lines)
    scale = np.maximum(1.0, np.abs(p[:, 0]))
    assert np.all(np.abs(fc[:, 0] - p[:, 0]) <= 1e-3 * scale)


@pytest.mark.parametrize("name", [k for k in EDGE if "infinite" in k or k.startswith("no") or k == "du only"])
def test_infinite_limits_need_no_infinity(cc, tmp_path, name):
    """Infinite limits are large finite numbers: the moves survive -ffinite-math-only unchanged."""
    lim = EDGE[name]
    ctrl = case_controller(lim, lam=1e-4)
    src = codegen.generate_c(ctrl, harness=True)
    exe, obj = codegen.compile_harness(src, tmp_path, cc=cc, flags=codegen.FLAGS + ("-ffinite-math-only",))
    lines = _edge_script(lim, np.random.default_rng(99))
    c, p = Harness(exe, obj, src, ctrl).run(lines), python_run(ctrl, lines)
    assert rel_err(c[:, 0], p[:, 0]) <= TOL_D


def test_two_controllers_in_one_program(cc, tmp_path):
    """Two prefixes link into one program: no clashing symbol."""
    a = codegen.generate_c(case_controller(), prefix="a_")
    b = codegen.generate_c(dt.pid_from_gpc(dt.DelayedTF([1.0], [1.0, 1.0]), N=5, lam=0.1, Ts=0.1).controller(None),
                           prefix="b_", real="float")
    a.write(tmp_path)
    b.write(tmp_path)
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "a_pidcsg.h"\n#include "b_pidcsg.h"\n'
        "int main(void) { a_state s; b_state t; a_init(&s); b_init(&t);\n"
        '  printf("%.17g %.9g\\n", (double)a_compute(&s, 0.5, 0.0), (double)b_compute(&t, 1.0f, 0.0f)); return 0; }\n')
    exe = tmp_path / "two"
    cmd = [cc, *codegen.FLAGS, "-O2", str(tmp_path / "main.c"), str(tmp_path / "a_pidcsg.c"),
           str(tmp_path / "b_pidcsg.c"), "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True)
    ua, ub = (float(v) for v in subprocess.run([str(exe)], capture_output=True, text=True).stdout.split())
    assert ua == 1.0                                         # the increment limit (docstring of GPCPIDController)
    pb = dt.pid_from_gpc(dt.DelayedTF([1.0], [1.0, 1.0]), N=5, lam=0.1, Ts=0.1).controller(None).compute(1.0, 0.0)
    assert abs(ub - pb) <= 1e-6 * abs(pb)


def _fma_flags():
    """Flags that make the compiler fuse a*b + c, as microcontroller compilers do by default (GNU C mode)."""
    import platform

    machine = platform.machine().lower()
    base = tuple(f for f in codegen.FLAGS if f != "-ffp-contract=off") + ("-ffp-contract=fast",)
    if machine in ("aarch64", "arm64"):
        return base
    if machine in ("x86_64", "amd64"):
        try:
            flags = open("/proc/cpuinfo", encoding="utf-8").read().split()
        except OSError:
            return None
        return base + ("-mfma",) if "fma" in flags else None
    return None


def test_float_with_fused_multiply_add(cc, tmp_path):
    """A float build whose products and sums are fused (FMA, as on a Cortex-M4F) keeps the float tolerance."""
    flags = _fma_flags()
    if flags is None:
        pytest.skip("no FMA on this processor (or not x86-64/aarch64)")
    ctrl = case_controller()
    src = codegen.generate_c(ctrl, real="float", harness=True)
    try:
        exe, obj = codegen.compile_harness(src, tmp_path, cc=cc, flags=flags)
    except RuntimeError as exc:
        pytest.skip(f"the compiler refuses the FMA flags: {exc}")
    res = dt.simulate(MOTOR, ctrl, 3.0, **CASE, noise_var=1e-6, seed=3)
    c = Harness(exe, obj, src, ctrl).run(fed_lines(res.r, res.y_meas, res.u_applied))
    assert np.all(np.abs(c[:, 0] - res.u) <= 4 * float_bound(ctrl, res.r, res.y_meas, res.u_applied))
