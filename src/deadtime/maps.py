"""Indices over a grid of processes and tunings, computed in batch (issue 16, "PID or an advanced controller?").

Section 3.1.1 of the thesis compares the PID of eqs. 2.16-2.20 with the FSP of
eqs. 2.8-2.15, both tuned by the single parameter ``T0``, on four processes.
:func:`process_map` does the same comparison over a whole plane of processes
and tunings: for one process class (``"stable"`` ``K e^{-Ls}/(tau s + 1)``,
``"integrating"`` ``K e^{-Ls}/s`` or ``"unstable"`` ``K e^{-Ls}/(tau s - 1)``,
with ``K = 1`` and ``tau = 1`` s as in section 3.1.1) it spans ``L/tau`` (``L``
for the integrating class) against ``T0/L``, designs both controllers with the
library (:func:`deadtime.pid_from_fsp`, :func:`deadtime.fsp_tuning`) and
evaluates, per design,

* ``Ms``, every gain crossover and the delay margin ``DM`` exactly as
  :func:`deadtime.margins` defines them (eqs. 2.77-2.78: ``DM`` is the minimum
  over the crossovers of ``PM_i/wc_i``, a negative ``PM_i`` counting as
  ``PM_i + 360 deg``, and 0 for an unstable loop), on the continuous loop with
  the exact delay ``e^{-jwL}``;
* whether ``R_I(w) > dP(w)`` at every frequency (eq. 2.76) for relative errors
  in gain, time constant and dead time (:func:`deadtime.uncertainty_bound`),
  and the smallest ratio ``R_I/dP``;
* ``J`` of eq. 2.75 for a reference step and a load step, noise-free, on the
  per-sample scale (``performance_index(..., per_sample=True)``), from the
  sampled closed loop that :func:`deadtime.simulate` runs with the designs'
  discrete implementations (``controller(Ts)``).

How it is fast
--------------
The frequency responses of all the designs of one process are evaluated at
once with numpy, each on the log grid ``margins`` starts from (400 points a
decade over the plant's and the design's corners, padded into one array). For
every stable and integrating design this finds the crossovers ``margins``
finds; ``margins`` then refines its grid further where the dead time turns
fast near ``|L| = 1`` (see the unstable class below). Crossovers are the
sign changes of ``log|L|``, refined by a vectorised bisection; the ``Ms`` peak
by a vectorised golden section. Stability of the PID loop is the Nyquist count
that ``margins`` makes (winding of ``1 + L``, integrators read from the loop's
type, grid refined where a step turns ``1 + L`` by more than 0.3 rad). The
nominal FSP loop needs no count: ``1 + C_eq P = D_r (C_d G_d + C_n G_num)/(a + b
e^{-Ls})`` (eq. 2.12 with ``P = G_n e^{-Ls}``), whose zeros are the filter's
poles and the delay-free closed-loop poles, all at ``-1/T0`` or ``-1/T_f``: it
is stable by construction. ``R_I`` is compared with ``dP`` on one grid per
process, :func:`ri_grid`.

``J`` uses an exact closed form of the *sampled* loop rather than a step-by-step
simulation (a Python loop over samples costs about 0.1 s per design): with the
exact ZOH model ``P = x^{d+1} B/A`` (``x = z^-1``, from
:func:`deadtime.c2d`, once per process) and the discrete controllers of the
designs (the blocks of ``SeriesPID.controller(Ts)`` and
``FSPDesign.controller(Ts)``, rebuilt from the same rules without their
per-call overhead and checked equal to them in ``tests/test_maps.py``), the
responses to the two steps are rational functions of ``x``, run with
:func:`scipy.signal.lfilter` (C speed), and ``J`` is then computed by
:func:`deadtime.performance_index` itself. For the PID,
``y = x^{d+1}B [N_c N_F r/D_F + D_c q]/(D_c A + N_c x^{d+1} B)``; for the FSP,
whose prediction is nominally ``y_p = G_n u + F_r P q``,
``y = x^{d+1}B [N_c N_F r/(D_F T) + Q q/(A_s D_r T)]`` with
``T = D_c A + N_c x B``, ``A = A_u A_s`` and
``Q = [T D_r - N_c N_r x^{d+1} B]/A_u``, where the division by the factor
``A_u`` of an unstable or integrating model pole is exact because the
robustness filter puts that zero in the bracket (``A_u = 1`` for a stable model). The closed
form is exact, as the sampled output of ``simulate`` is, so the two agree to
rounding. The PID loop's denominator has clusters of roots near ``z = 1`` that
make its direct form sensitive to the last bit of its coefficients (up to
``4e-6`` in J for slow tunings of unstable processes), so the response is
refined twice by the residual of the loop's own low-order equations
(iterative refinement; see ``_responses``). The run lasts until every mode
has decayed to ``1e-7`` (read from the closed-loop poles), so the "infinite"
upper limit of eq. 2.75 is honoured: ``t_p`` is that time and the run ends at
``2 t_p``. The sampling period is ``Ts = L/samples_per_delay``, so that ``J``
on the per-sample scale depends only on the point of the map.

What the flags say
------------------
* ``valid`` False: the T0 rule gives no design there. The PID of eq. 2.18
  has ``Ti <= 0`` or ``kc K <= 0`` for slow tunings of stable processes (369
  of the 1600 points of the default stable map, from ``L/tau = 0.5`` on): the
  largest allowed ``T0/L`` falls to 0.37 at ``L/tau = 20`` (0.55 at 12.6),
  except in a band around ``L = 2 tau`` (``L/tau`` from 1.95 to 2.84) where a
  PID exists at every ``T0/L`` of the map (up to 5; at ``L = 2 tau`` exactly,
  at every ``T0``). Eq. 2.20 needs ``L < 2 tau``.
* ``J = inf``: the *sampled* loop is unstable (a continuous loop with
  ``Ms`` of 50 or more that sampling at ``Ts = L/20`` destabilises).
  ``settled`` False: a mode slower than 40,000 samples (J then covers the
  capped run only).
* The unstable class beyond ``L/tau`` of about 3 is numerically hopeless for
  the FSP (``beta ~ tau e^{L/tau}``): ``DM < 0.01 L``, ``Ms`` in the hundreds or
  more, and hundreds to thousands of gain crossovers up to ``w L`` of several
  thousand. The batch's grid of 400 points a decade under-resolves them there:
  its ``n_crossovers`` is a lower bound and its ``DM`` an upper bound (at
  ``L/tau = 5``, ``T0 = L``: 275 of 681 crossovers, with the same DM, because
  the smallest ``PM/wc`` is among those both find). ``margins`` follows every
  turn of the dead time and finds them all, and says the nominal FSP is stable
  up to ``L/tau`` of about 8; beyond, it would need more than two million
  frequencies, so it warns and leaves stability undetermined. The batch reports
  it stable, as it is by construction. Among the 2000 unstable-class designs
  with ``L/tau <= 2``, 14 have 2 to 4 crossovers more in ``margins`` (DM within
  ``2e-11``). Beyond ``L/tau`` of about 15 (``beta > 1e7 tau``, ``J > 1e8``) the
  closed form and ``simulate`` give J values that differ by up to ``4e-4``
  relative: both lose digits there.

Maps are cached on disk (see :func:`default_cache_dir`; one ``.npz`` file per
map), keyed by a hash of their inputs, the library version and the source of
the modules used, so a second build is instant and an edited library never
reads stale maps. A progress bar (tqdm, on stderr) shows while a map is
computed, unless ``progress=False``. ``maps`` is a sub-module (``from deadtime
import maps``), not re-exported by ``deadtime``, so ``import deadtime`` stays light.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import uuid
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as npoly
from scipy.signal import lfilter

from .discretize import c2d
from .fsp import fsp_tuning
from .indices import nyquist_stable_batch, performance_index, uncertainty_bound
from .pid import pid_from_fsp
from .plants import fopdt, ipdt, ufopdt
from .smith import fsp_discrete_blocks
from .validation import ParameterTypeError, check_integer, check_positive, check_real

__all__ = ["KINDS", "CasePoint", "THESIS_CASES", "ProcessMap", "process_map", "process_maps", "default_cache_dir",
           "ri_grid", "source_digest", "library_version", "cache_file", "load_cached", "save_cached"]

KINDS = ("stable", "integrating", "unstable")
CONTROLLERS = ("pid", "fsp")
_PER_CONTROLLER = ("valid", "stable", "settled", "Ms", "DM", "wc", "n_crossovers", "J", "ri_ok", "ri_margin")
_FORMAT = 1                      # bump when the arrays or their meaning change (part of the cache key)
_SETTLE_TOL = 1e-7               # every closed-loop mode decays to this before t_p and before t_end
_MAX_SETTLE = 40000              # samples: a loop slower than this is flagged "not settled"


# ------------------------------------------------------------------ case points
@dataclass(frozen=True)
class CasePoint:
    """A process and tuning of section 3.1.1 with its printed delay margins.

    Parameters
    ----------
    kind : {"stable", "integrating", "unstable"}
        The process class (``K = 1``, ``tau = 1`` s).
    L : float
        Dead time (seconds).
    T0 : float
        The tuning parameter (seconds).
    DM_pid, DM_fsp : str
        The printed delay margins (seconds), as printed (their digits matter).

    Examples
    --------
    >>> c = THESIS_CASES[0]
    >>> c.kind, c.L, c.T0, c.DM_pid, round(c.T0 / c.L, 3)
    ('stable', 0.2, 0.3, '0.271', 1.5)
    """

    kind: str
    L: float
    T0: float
    DM_pid: str
    DM_fsp: str

    @property
    def x(self):
        """The map's abscissa of the case: ``L/tau`` (``tau = 1`` s), or ``L`` for the integrating class."""
        return self.L

    @property
    def t0(self):
        """The map's ordinate of the case, ``T0/L``."""
        return self.T0 / self.L


#: The eight tunings of section 3.1.1 (Figs. 16-17) with their printed delay margins. Three printed
#: values do not reproduce (book/errata.md): both margins of the integrating case at T0 = 1 s and the
#: FSP's of the lag-dominant case at T0 = 0.3 s; the FSP's 0.06 s (lag-dominant, T0 = 0.15 s) is 0.0679 s
#: truncated.
THESIS_CASES = (
    CasePoint("stable", 0.2, 0.3, "0.271", "0.281"),
    CasePoint("stable", 0.2, 0.15, "0.11", "0.06"),
    CasePoint("stable", 5.0, 3.0, "8.94", "9.23"),
    CasePoint("stable", 5.0, 1.0, "5.52", "1.49"),
    CasePoint("integrating", 1.0, 1.0, "0.53", "0.48"),
    CasePoint("integrating", 1.0, 0.5, "0.192", "0.142"),
    CasePoint("unstable", 1.0, 2.0, "0.14", "0.18"),
    CasePoint("unstable", 1.0, 1.2, "0.06", "0.12"),
)


# ------------------------------------------------------------------ cache
def default_cache_dir():
    """The directory where computed maps are cached.

    ``$DEADTIME_MAPS_CACHE`` if set; otherwise ``deadtime/maps`` under the user
    cache directory: ``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux,
    ``~/Library/Caches`` on macOS, ``%LOCALAPPDATA%`` on Windows. Never inside
    the package. The directory is created when a map is first saved.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import os
    >>> saved = os.environ.pop("DEADTIME_MAPS_CACHE", None)
    >>> default_cache_dir().parts[-2:]
    ('deadtime', 'maps')
    >>> os.environ["DEADTIME_MAPS_CACHE"] = "my-maps"        # relative: resolved from the working directory
    >>> default_cache_dir().name
    'my-maps'
    >>> _ = os.environ.pop("DEADTIME_MAPS_CACHE") if saved is None else os.environ.update(DEADTIME_MAPS_CACHE=saved)
    """
    import pathlib

    env = os.environ.get("DEADTIME_MAPS_CACHE")
    if env:
        return pathlib.Path(env).expanduser()
    if sys.platform.startswith("win"):
        base = pathlib.Path(os.environ.get("LOCALAPPDATA", pathlib.Path.home() / "AppData" / "Local"))
    elif sys.platform == "darwin":
        base = pathlib.Path.home() / "Library" / "Caches"
    else:
        base = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    return base / "deadtime" / "maps"


_MAP_SOURCES = ("maps", "fsp", "pid", "smith", "indices", "discretize", "plants", "polynomials", "validation")


def source_digest(modules=_MAP_SOURCES):
    """A short hash of the source of some of the library's modules: part of a cache key.

    Cached results (maps here, :mod:`deadtime.comparison`'s grids) store it, so
    that editing any module they depend on makes the cache miss instead of
    returning stale values.

    Parameters
    ----------
    modules : sequence of str
        Module names inside ``deadtime`` (``"maps"``, ``"gpc"``, ...); default
        the modules a map depends on. A name without a file is skipped.

    Returns
    -------
    str
        16 hexadecimal digits (SHA-256 of the files, in the order given).

    Examples
    --------
    >>> d = source_digest(("maps", "validation"))
    >>> len(d), d == source_digest(("maps", "validation")), d == source_digest(("validation", "maps"))
    (16, True, False)
    """
    import pathlib

    if isinstance(modules, str) or not all(isinstance(m, str) for m in modules):
        raise ParameterTypeError(f"modules must be a sequence of module names; got {modules!r}")
    here = pathlib.Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in modules:
        path = here / f"{name}.py"
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def library_version():
    """The installed version of ``deadtime`` (``"unknown"`` when it runs from a source tree): part of a cache key.

    Returns
    -------
    str

    Examples
    --------
    >>> isinstance(library_version(), str)
    True
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("deadtime")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
        return "unknown"


def cache_file(name, key, cache_dir=None):
    """Where a cached result lives: ``(digest, path)`` for a name and the settings that key it.

    Parameters
    ----------
    name : str
        The start of the file name (``"stable"``, ``"comparison-fast"``, ...).
    key : dict
        Everything the result depends on (JSON-serialisable): its inputs,
        :func:`library_version` and a :func:`source_digest`.
    cache_dir : str or path, optional
        Default :func:`default_cache_dir`.

    Returns
    -------
    digest : str
        20 hexadecimal digits of the SHA-256 of ``key`` (sorted JSON).
    path : pathlib.Path
        ``<cache_dir>/<name>-<digest>.npz``.

    Examples
    --------
    >>> d, p = cache_file("stable", {"n": 40}, cache_dir="some-dir")
    >>> len(d), p.name == f"stable-{d}.npz", p.parent.name
    (20, True, 'some-dir')
    """
    import pathlib

    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
    folder = pathlib.Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    return digest, folder / f"{name}-{digest}.npz"


def load_cached(path, digest):
    """The ``(settings, arrays)`` stored by :func:`save_cached` at ``path`` if its key is ``digest``, else None.

    A missing file, another key or a damaged file all give None (the caller
    then computes the result again).

    Parameters
    ----------
    path : pathlib.Path
        The file (:func:`cache_file`).
    digest : str
        The key the stored settings must carry (``settings["key"]``).

    Returns
    -------
    (dict, dict of str to numpy.ndarray) or None

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "x.npz"
    >>> load_cached(path, "abc") is None
    True
    >>> save_cached(path, {"key": "abc"}, {"J": np.arange(3.0)})
    >>> settings, arrays = load_cached(path, "abc")
    >>> settings["key"], arrays["J"].tolist(), load_cached(path, "other") is None
    ('abc', [0.0, 1.0, 2.0], True)
    """
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if k != "settings"}
            stored = json.loads(str(data["settings"]))
    except (OSError, ValueError, KeyError):          # a damaged file: compute again
        return None
    return (stored, arrays) if stored.get("key") == digest else None


def save_cached(path, settings, arrays):
    """Store ``settings`` (JSON) and ``arrays`` at ``path``, atomically (see :func:`load_cached`).

    The file is written under a temporary name of its own per process and
    then renamed, so two builds (or test workers) that save the same result
    at once cannot leave a half-written file.

    Parameters
    ----------
    path : pathlib.Path
        The file (:func:`cache_file`); its folder is created if needed.
    settings : dict
        JSON-serialisable; must hold the ``"key"`` :func:`load_cached` checks.
    arrays : dict of str to numpy.ndarray
        The arrays (any names but ``"settings"``).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "sub" / "y.npz"
    >>> save_cached(path, {"key": "k1", "note": "two arrays"}, {"a": np.ones(2), "b": np.zeros((2, 2))})
    >>> sorted(load_cached(path, "k1")[1]), sorted(p.name for p in path.parent.iterdir())
    (['a', 'b'], ['y.npz'])
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp.npz")
    np.savez_compressed(tmp, settings=np.array(json.dumps(settings)), **arrays)
    os.replace(tmp, path)


# ------------------------------------------------------------------ result
@dataclass
class ProcessMap:
    """Indices of the PID and the FSP over a grid of processes and tunings (built by :func:`process_map`).

    Every array is indexed ``[i, j]`` for ``x[i]`` and ``t0[j]``; per-controller
    quantities are dicts with keys ``"pid"`` and ``"fsp"``. Points where a
    controller has no design (e.g. the PID of eq. 2.20 needs ``L < 2 tau``) have
    ``valid`` False and NaN values.

    Parameters
    ----------
    kind : {"stable", "integrating", "unstable"}
        The process class.
    x : numpy.ndarray
        Abscissa: ``L/tau`` (with ``tau = 1`` s, so also ``L`` in seconds), or ``L``
        (seconds) for the integrating class.
    t0 : numpy.ndarray
        Ordinate: ``T0/L``.
    settings : dict
        What was computed and how: ``r_step``, ``q_step`` (the steps),
        ``samples_per_delay`` (``Ts = L/samples_per_delay``), ``model_errors``,
        ``fsp_beta``, ``t_r`` (0), ``J_scale`` ("per_sample"), ``K``, ``tau``,
        ``version`` (of the library), ``source`` (a hash of the source of the
        modules used), ``format`` and ``key`` (the cache key).
    valid, stable, settled : dict of numpy.ndarray
        Per controller: a design exists; the nominal continuous loop is stable
        (1), unstable (0) or undetermined (-1, also where there is no design);
        the sampled run settled (every mode below 1e-7) before ``t_p`` and
        ``t_end``.
    Ms, DM, wc, n_crossovers : dict of numpy.ndarray
        Per controller: maximum sensitivity, delay margin (seconds), the
        crossover (rad/s) that sets it, number of gain crossovers.
    J : dict of numpy.ndarray
        Per controller: J of eq. 2.75 on the per-sample scale (``inf`` where the
        sampled loop is unstable).
    ri_ok, ri_margin : dict of numpy.ndarray
        Per controller, shape ``(len(model_errors), len(x), len(t0))``:
        ``R_I > dP`` at every frequency of the grid, and ``min_w R_I/dP``.
    Ts, t_p, t_end : numpy.ndarray
        Sampling period (per row), time of the load step and end of the run
        (seconds, per point) used for J; the reference step is at ``t = 0``.

    Examples
    --------
    >>> from deadtime import maps
    >>> m = maps.process_map("integrating", x=[1.0], t0=[0.5, 1.0], cache=False, progress=False)
    >>> print(f"{m.DM['pid'][0, 0]:.3f} {m.DM['fsp'][0, 0]:.3f}")   # section 3.1.1: 0.192, 0.142
    0.192 0.142
    >>> m.ratio("DM").shape
    (1, 2)
    """

    kind: str
    x: np.ndarray
    t0: np.ndarray
    settings: dict
    valid: dict = field(default_factory=dict)
    stable: dict = field(default_factory=dict)
    settled: dict = field(default_factory=dict)
    Ms: dict = field(default_factory=dict)
    DM: dict = field(default_factory=dict)
    wc: dict = field(default_factory=dict)
    n_crossovers: dict = field(default_factory=dict)
    J: dict = field(default_factory=dict)
    ri_ok: dict = field(default_factory=dict)
    ri_margin: dict = field(default_factory=dict)
    Ts: np.ndarray = None
    t_p: np.ndarray = None
    t_end: np.ndarray = None

    @property
    def x_label(self):
        """Axis label of ``x``."""
        return "$L$ (s)" if self.kind == "integrating" else r"$L/\tau$"

    def ratio(self, quantity, error=None):
        """The FSP's value over the PID's, point by point: ``J``, ``DM``, ``Ms`` or ``ri_margin``.

        Parameters
        ----------
        quantity : {"J", "DM", "Ms", "ri_margin"}
            Which index. ``J_FSP/J_PID < 1`` means the FSP performs better;
            ``DM_FSP/DM_PID < 1`` that it is more fragile to dead-time errors.
        error : float, optional
            For ``"ri_margin"``: which model error (one of
            ``settings["model_errors"]``; default the first).

        Returns
        -------
        numpy.ndarray
            Shape ``(len(x), len(t0))``; NaN where either controller has no
            design.
        """
        if quantity not in ("J", "DM", "Ms", "ri_margin"):
            raise ValueError(f"quantity must be 'J', 'DM', 'Ms' or 'ri_margin'; got {quantity!r}")
        if quantity == "ri_margin":
            k = self._error_index(error)
            a, b = self.ri_margin["fsp"][k], self.ri_margin["pid"][k]
        else:
            a, b = getattr(self, quantity)["fsp"], getattr(self, quantity)["pid"]
        with np.errstate(divide="ignore", invalid="ignore"):
            return a / b

    def _error_index(self, error):
        errors = list(self.settings["model_errors"])
        if error is None:
            return 0
        for k, e in enumerate(errors):
            if abs(e - float(error)) <= 1e-12:
                return k
        raise ValueError(f"error must be one of the map's model errors {errors}; got {error!r}")

    def point(self, i, j):
        """Everything needed to recompute one point one at a time: plant, designs, ``Ts`` and the run's times.

        Parameters
        ----------
        i, j : int
            Indices in ``x`` and ``t0``.

        Returns
        -------
        dict
            ``plant`` (DelayedTF), ``pid`` and ``fsp`` (designs, or None),
            ``T0``, ``L``, ``Ts``, ``t_p``, ``t_end``, ``r_step``, ``q_step``.
        """
        s = self.settings
        plant, L = _plant(self.kind, float(self.x[i]))
        T0 = float(self.t0[j]) * L
        pid, fsp = _designs(self.kind, plant, T0, s["fsp_beta"])
        return {"plant": plant, "pid": pid, "fsp": fsp, "T0": T0, "L": L, "Ts": float(self.Ts[i]),
                "t_p": float(self.t_p[i, j]), "t_end": float(self.t_end[i, j]),
                "r_step": s["r_step"], "q_step": s["q_step"]}

    def plot(self, quantity="J", *, ax=None, error=None, cases=True, levels=None, cmap="RdBu_r"):
        """Draw the ratio FSP/PID of one index over the map (log axes), with the thesis's case points.

        Parameters
        ----------
        quantity : {"J", "DM", "Ms", "ri_margin"}
            The ratio drawn (:meth:`ratio`), coloured on a log scale centred on
            1 (blue: the FSP's value is smaller; the scale spans 95 % of the
            points, the others take its end colours). The contour ratio = 1 is
            drawn black; points without both designs (or with an infinite J) are blank.
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; a new figure by default.
        error : float, optional
            The model error of ``"ri_margin"``.
        cases : bool, optional
            Mark the case points of section 3.1.1 of this class that lie inside
            the map (default True; ``T0 = 1`` s of the delay-dominant case has
            ``T0/L = 0.2``, below the default axis).
        levels : int, optional
            Number of colour levels (default: a continuous pcolormesh).
        cmap : str, optional
            A diverging matplotlib colormap.

        Returns
        -------
        matplotlib.collections.QuadMesh or matplotlib.contour.QuadContourSet
            The drawn map (for ``fig.colorbar``).
        """
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm

        if ax is None:
            _, ax = plt.subplots(figsize=(6.0, 4.2))
        R = self.ratio(quantity, error).T
        finite = R[np.isfinite(R) & (R > 0)]
        # colour span: 95 % of the points inside it (a few extreme points do not wash out the rest)
        span = float(np.percentile(np.abs(np.log10(finite)), 95)) if finite.size else 1.0
        span = min(max(span, 0.05), 3.0)
        norm = LogNorm(vmin=10 ** -span, vmax=10 ** span)
        Rm = np.ma.masked_invalid(np.where(R > 0, R, np.nan))
        X, Y = np.meshgrid(self.x, self.t0)
        if levels is None:
            art = ax.pcolormesh(X, Y, Rm, norm=norm, cmap=cmap, shading="nearest")
        else:
            art = ax.contourf(X, Y, Rm, levels=np.logspace(-span, span, int(levels) + 1), norm=norm, cmap=cmap)
        if finite.size and np.nanmin(Rm) < 1 < np.nanmax(Rm) and min(R.shape) > 1:
            ax.contour(X, Y, Rm, levels=[1.0], colors="k", linewidths=1.0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(self.x_label)
        ax.set_ylabel("$T_0/L$")
        names = {"J": "J", "DM": "D_M", "Ms": "M_s", "ri_margin": r"\min R_I/\overline{\delta P}"}
        ax.set_title(f"{self.kind}: ${names[quantity]}$ FSP / PID")
        if cases:
            inside = (lambda v, a: a.min() * (1 - 1e-9) <= v <= a.max() * (1 + 1e-9))
            pts = [c for c in THESIS_CASES if c.kind == self.kind and inside(c.x, self.x) and inside(c.t0, self.t0)]
            if pts:
                ax.plot([c.x for c in pts], [c.t0 for c in pts], "k*", ms=9, mfc="w", label="sec. 3.1.1")
                ax.legend(fontsize="small", loc="upper right")
        return art



def _map_arrays(m):
    """The arrays of a ProcessMap, flat, for np.savez."""
    out = {"x": m.x, "t0": m.t0, "Ts": m.Ts, "t_p": m.t_p, "t_end": m.t_end}
    for name in _PER_CONTROLLER:
        for c in CONTROLLERS:
            out[f"{name}:{c}"] = getattr(m, name)[c]
    return out


def _map_from_arrays(kind, settings, arrays):
    m = ProcessMap(kind=kind, x=arrays["x"], t0=arrays["t0"], settings=settings, Ts=arrays["Ts"],
                   t_p=arrays["t_p"], t_end=arrays["t_end"])
    for name in _PER_CONTROLLER:
        setattr(m, name, {c: arrays[f"{name}:{c}"] for c in CONTROLLERS})
    return m


# ------------------------------------------------------------------ designs
def _plant(kind, x):
    """(plant, L) of the class at abscissa x (K = 1, tau = 1 s)."""
    if kind == "stable":
        return fopdt(1.0, 1.0, x), x
    if kind == "integrating":
        return ipdt(1.0, x), x
    return ufopdt(1.0, 1.0, x), x


def _designs(kind, plant, T0, beta_rule):
    """(SeriesPID or None, FSPDesign or None) from the library's T0 rules."""
    try:
        pid = pid_from_fsp(plant, T0)
    except ValueError:
        pid = None
    beta = ("pade" if kind == "stable" else "exact") if beta_rule == "thesis" else beta_rule
    try:
        fsp = fsp_tuning(plant, T0, beta=beta)
    except ValueError:
        fsp = None
    return pid, fsp


# ------------------------------------------------------------ frequency batch
def _pid_C(p, s):
    """C_PID(s) of eq. 2.17 for parameter arrays p (columns) at s (broadcast)."""
    return p["kc"] * (1 + s * p["Ti"]) * (1 + s * p["Td"]) / (s * p["Ti"] * (1 + s * p["alpha"] * p["Td"]))


def _fsp_C(p, s, Gn, Gd, L):
    """C_eq(s) of eq. 2.12, n/(a + b e^{-Ls}), with the design's blocks (Gn, Gd: the fast model's values)."""
    P_ctrl = np.isinf(p["tau_i"])
    tau_i = np.where(P_ctrl, 1.0, p["tau_i"])
    Cn = np.where(P_ctrl, p["K"], p["K"] * (tau_i * s + 1.0))
    Cd = np.where(P_ctrl, 1.0 + 0 * s, tau_i * s)
    Nr = p["beta"] * s + 1.0
    Dr = p["Tf"] * s + 1.0
    n = Cn * Nr * Gd
    a = Cd * Dr * Gd + Cn * Gn * Dr
    b = -Cn * Gn * Nr
    return n / (a + b * np.exp(-L * s))


class _Loops:
    """The loops L(jw) of one controller over the designs of one process row, evaluable anywhere."""

    def __init__(self, controller, params, plant):
        self.controller = controller
        self.p = params
        self.plant = plant
        self.num = np.asarray(plant.num, dtype=float)
        self.den = np.asarray(plant.den, dtype=float)
        self.L = float(plant.delay)

    def __call__(self, idx, w):
        """L(jw) for the designs ``idx`` at frequencies ``w`` (arrays broadcast together)."""
        s = 1j * np.asarray(w, dtype=float)
        p = {k: v[idx] for k, v in self.p.items()}
        P = self.plant.freqresp(np.asarray(w, dtype=float))
        if self.controller == "pid":
            return _pid_C(p, s) * P
        Gn = np.polyval(self.num, s)
        Gd = np.polyval(self.den, s)
        return _fsp_C(p, s, Gn, Gd, self.L) * P


def _bisect_crossovers(loops, idx, lo, hi, iters=56):
    """Roots of log|L| between lo and hi (log-frequency bisection, vectorised)."""
    a, b = np.log(lo), np.log(hi)
    fa = np.log(np.abs(loops(idx, np.exp(a))))
    for _ in range(iters):
        m = 0.5 * (a + b)
        fm = np.log(np.abs(loops(idx, np.exp(m))))
        left = np.sign(fm) == np.sign(fa)
        a = np.where(left, m, a)
        fa = np.where(left, fm, fa)
        b = np.where(left, b, m)
    return np.exp(0.5 * (a + b))


def _golden_max(fun, a, b, iters=60):
    """Maximiser of fun on [a, b] (vectorised golden section); returns (x, f(x))."""
    g = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(iters):
        c = b - g * (b - a)
        d = a + g * (b - a)
        left = fun(c) > fun(d)
        b = np.where(left, d, b)
        a = np.where(left, a, c)
    x = 0.5 * (a + b)
    return x, fun(x)


def ri_grid(L):
    """The frequencies (rad/s) on which :func:`process_map` tests ``R_I(w) > dP(w)``: ``w L`` from 1e-4 to 1e4.

    400 points a decade, shared by all the designs of a process of dead time ``L``.

    Parameters
    ----------
    L : float
        Dead time (seconds, > 0).

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> w = ri_grid(2.0)
    >>> w.size, float(w[0] * 2.0), float(w[-1] * 2.0)
    (3201, 0.0001, 10000.0)
    """
    L = check_positive("L (dead time)", L)
    return np.logspace(-4.0, 4.0, 3201) / L


def _design_grid(plant, design, points_per_decade=400):
    """``margins``' default frequency grid for a continuous design (the same rule as its docs state)."""
    freqs = [abs(z) for z in np.concatenate([plant.poles(), plant.zeros()]) if abs(z) > 1e-12]
    freqs += [float(f) for f in design.characteristic_frequencies() if np.isfinite(f) and f > 0]
    if plant.delay > 0:
        freqs.append(1.0 / plant.delay)
    lo, hi = min(freqs) * 1e-3, max(freqs) * 1e3
    n = int(np.ceil(np.log10(hi / lo) * points_per_decade)) + 1
    return np.logspace(np.log10(lo), np.log10(hi), n)


def _padded(grids):
    """Grids of different lengths as one array, each padded by repeating its last frequency."""
    n = max(g.size for g in grids)
    out = np.empty((len(grids), n))
    for k, g in enumerate(grids):
        out[k, :g.size] = g
        out[k, g.size:] = g[-1]
    return out


def _frequency_row(kind, plant, controller, params, designs, errors):
    """Ms, DM, wc, crossovers, stability and the R_I tests of one controller over the designs of one row."""
    valid = np.array([d is not None for d in designs])
    n = valid.size
    out = {"Ms": np.full(n, np.nan), "DM": np.full(n, np.nan), "wc": np.full(n, np.nan),
           "n_crossovers": np.zeros(n, dtype=np.int16), "stable": np.full(n, -1, dtype=np.int8),
           "ri_ok": np.zeros((len(errors), n), dtype=bool), "ri_margin": np.full((len(errors), n), np.nan)}
    ok = np.flatnonzero(valid)
    if ok.size == 0:
        return out
    W = _padded([_design_grid(plant, designs[k]) for k in ok])
    loops = _Loops(controller, {k: v[ok] for k, v in params.items()}, plant)
    m = ok.size
    rows = np.arange(m)
    Lw = loops(rows[:, None], W)
    one = 1.0 + Lw
    absS = 1.0 / np.abs(one)

    # Ms: grid maximum refined by a golden section on the neighbouring intervals (log frequency)
    i = np.argmax(absS, axis=1)
    a = np.log(W[rows, np.maximum(i - 1, 0)])
    b = np.log(W[rows, np.minimum(i + 1, W.shape[1] - 1)])
    _, fmax = _golden_max(lambda lw: 1.0 / np.abs(1.0 + loops(rows, np.exp(lw))), a, b)
    Ms = np.maximum(absS[rows, i], fmax)

    # gain crossovers: sign changes of log|L|, refined; PM wrapped as margins does
    logmag = np.log(np.abs(Lw))
    sgn = np.sign(logmag)
    kk, jj = np.nonzero(sgn[:, :-1] != sgn[:, 1:])
    wc = _bisect_crossovers(loops, kk, W[kk, jj], W[kk, jj + 1]) if kk.size else np.zeros(0)
    exact = logmag[kk, jj] == 0.0
    wc = np.where(exact, W[kk, jj], wc)
    phase = np.degrees(np.angle(loops(kk, wc)))
    pm = (phase + 360.0) % 360.0 - 180.0
    pm = np.where(pm == -180.0, 180.0, pm)
    # drop repeats of the same crossover (an exact zero on the grid is seen from both sides)
    keep = np.ones(kk.size, dtype=bool)
    if kk.size > 1:
        same = (kk[1:] == kk[:-1]) & (np.abs(wc[1:] - wc[:-1]) <= 1e-9 * wc[1:])
        keep[1:] = ~same
    kk, wc, pm = kk[keep], wc[keep], pm[keep]
    dms = np.radians(pm % 360.0) / wc
    DM = np.full(m, np.inf)
    np.minimum.at(DM, kk, dms)
    n_cross = np.bincount(kk, minlength=m)
    wc_dm = np.full(m, np.nan)
    hit = np.isfinite(DM[kk]) & (dms == DM[kk])
    wc_dm[kk[hit]] = wc[hit]

    # stability
    if controller == "fsp":
        stable = np.ones(m, dtype=np.int8)         # nominal FSP: 1 + C_eq P has zeros at -1/T0, -1/Tf only
    else:
        n_int = 2 if kind == "integrating" else 1
        p_ol = 1 if kind == "unstable" else 0
        stable = nyquist_stable_batch(loops, [np.unique(W[k]) for k in range(m)], n_int, p_ol)
    DM = np.where(stable == 0, 0.0, DM)

    # R_I(w) = |1 + L|/|L| against dP(w)
    w = ri_grid(plant.delay)
    Lr = loops(rows[:, None], w[None, :])
    RI = np.abs(1.0 + Lr) / np.abs(Lr)
    for e, err in enumerate(errors):
        dP = uncertainty_bound(plant, w, gain=err, tau=0.0 if kind == "integrating" else err, delay=err)
        out["ri_ok"][e, ok] = np.all(RI > dP[None, :], axis=1)
        out["ri_margin"][e, ok] = np.min(RI / dP[None, :], axis=1)

    out["Ms"][ok] = Ms
    out["DM"][ok] = DM
    out["wc"][ok] = wc_dm
    out["n_crossovers"][ok] = n_cross
    out["stable"][ok] = stable
    return out


# ----------------------------------------------------------------- time batch
def _tustin1(t_zero, t_pole, Ts):
    """``(1 + s t_zero)/(1 + s t_pole)`` by Tustin's method, in powers of x = z^-1 (den[0] = 1)."""
    c = 2.0 / Ts
    num = np.array([1.0 + c * t_zero, 1.0 - c * t_zero])
    den = np.array([1.0 + c * t_pole, 1.0 - c * t_pole])
    return num / den[0], den / den[0]


def _pid_blocks(pid, Ts):
    """The discrete blocks of ``SeriesPID.controller(Ts)`` (Tustin): ((Nc, Dc), (Nf, Df) or None).

    Tustin's ``s = (2/Ts)(1 - x)/(1 + x)`` on eq. 2.17 and on ``F`` of eq. 2.11, written out
    (python-control's ``sample_system`` costs milliseconds a call); tests/test_maps.py checks them
    against the library's controllers.
    """
    c = 2.0 / Ts
    kc, Ti, Td, a = pid.kc, pid.Ti, pid.Td, pid.alpha * pid.Td
    num = kc * npoly.polymul([1.0 + c * Ti, 1.0 - c * Ti], [1.0 + c * Td, 1.0 - c * Td])
    den = npoly.polymul([c * Ti, -c * Ti], [1.0 + c * a, 1.0 - c * a])
    C = (num / den[0], den / den[0])
    F = None if pid.Tr is None else _tustin1(pid.Tr, pid.Ti, Ts)
    return C, F


def _fsp_blocks(design, model, Ts):
    """The blocks (C, Fr, F) of ``FSPDesign.controller(Ts)``, from the library on the row's model, C as arrays."""
    C, Fr, F = fsp_discrete_blocks(design, Ts, model)
    if np.ndim(C) == 0:                                  # the integrating model's P controller
        C = (np.array([float(C)]), np.array([1.0]))
    return C, Fr, F


def _pid_closed_loop(blocks, model):
    """(num_r, den_r, num_q, den_q, denominators) of the sampled PID loop, in powers of x = z^-1."""
    (Nc, Dc), Fb = blocks
    Nf, Df = (np.ones(1), np.ones(1)) if Fb is None else Fb
    A = np.asarray(model.a, dtype=float)
    XB = np.concatenate([np.zeros(model.d + 1), model.b])     # x^{d+1} B
    char = npoly.polyadd(npoly.polymul(Dc, A), npoly.polymul(Nc, XB))
    num_r = npoly.polymul(npoly.polymul(XB, Nc), Nf)
    den_r = npoly.polymul(Df, char)
    num_q = npoly.polymul(XB, Dc)
    refine = {"F": (Nf, Df), "C": (Nc, Dc), "A": A, "XB": XB, "char": char}
    return num_r, den_r, num_q, char, [char, Df], refine


def _fsp_closed_loop(blocks, model):
    """The same for the nominal sampled FSP (prediction y_p = G_n u + F_r P q)."""
    (Nc, Dc), (Nr, Dr), Fb = blocks
    Nf, Df = (np.ones(1), np.ones(1)) if Fb is None else Fb
    A = np.asarray(model.a, dtype=float)
    Bx = np.concatenate([[0.0], model.b])                        # x B
    XB = np.concatenate([np.zeros(model.d + 1), model.b])       # x^{d+1} B
    T = npoly.polyadd(npoly.polymul(Dc, A), npoly.polymul(Nc, Bx))
    Nq = npoly.polysub(npoly.polymul(T, Dr), npoly.polymul(npoly.polymul(Nc, Nr), XB))
    # divide out the model pole on or outside the unit circle (the filter's design puts it in the bracket)
    Aq = A
    if A.size == 2 and abs(A[1]) >= 1.0 - 1e-12:
        Qr, rem = npoly.polydiv(Nq, A)
        scale = max(np.max(np.abs(Nq)), 1.0)
        if rem.size and np.max(np.abs(rem)) > 1e-7 * scale:
            raise ValueError("the FSP's robustness filter does not remove the model pole from H_yq")
        Nq, Aq = Qr, np.ones(1)
    num_r = npoly.polymul(npoly.polymul(XB, Nc), Nf)
    den_r = npoly.polymul(Df, T)
    num_q = npoly.polymul(XB, Nq)
    den_q = npoly.polymul(npoly.polymul(Dr, T), Aq)
    return num_r, den_r, num_q, den_q, [T, Df, Dr, Aq], None


def _settle_samples(polys, d):
    """Samples after which every mode of the polynomials' roots (in z) is below _SETTLE_TOL; None if unstable."""
    rho = 0.0
    for p in polys:
        p = np.trim_zeros(np.asarray(p, dtype=float), "b")
        if p.size > 1:
            # roots in x of p(x); the poles in z are their inverses
            r = npoly.polyroots(p)
            rho = max(rho, float(np.max(1.0 / np.abs(r))))
    if not rho < 1.0:
        return None
    k = 0 if rho == 0.0 else int(np.ceil(1.5 * np.log(_SETTLE_TOL) / np.log(rho)))
    return k + 2 * (d + 1) + 10


def _responses(closed, N, k_p, r_step, q_step):
    num_r, den_r, num_q, den_q = closed[:4]
    r = np.full(N, float(r_step))
    q = np.zeros(N)
    q[k_p:] = float(q_step)
    y = lfilter(num_r, den_r, r)
    if q_step:
        y = y + lfilter(num_q, den_q, q)
    blocks = closed[5]
    if blocks is not None:
        # Iterative refinement. The closed loop's denominator has the degree of the dead time in samples
        # and clusters of roots near z = 1 (slow modes, the integrator, the plant's pole): run in direct
        # form its float64 coefficients alone can move J by 1e-6 (a 40-digit reference shows it). The
        # residual of the loop's own low-order equations, A y = x^{d+1} B (u + q) with u = C (F r - y),
        # is computed with short FIR convolutions, and the correction dy = -D_c res/(D_c A + N_c x^{d+1} B)
        # of that small residual carries the same relative error on a much smaller quantity.
        Nf, Df = blocks["F"]
        Nc, Dc = blocks["C"]
        rf = lfilter(Nf, Df, r)
        for _ in range(2):
            u = lfilter(Nc, Dc, rf - y)
            res = lfilter(blocks["A"], [1.0], y) - lfilter(blocks["XB"], [1.0], u + q)
            y = y - lfilter(Dc, blocks["char"], res)
    return r, y


def _time_point(pid, fsp, model, L, Ts, r_step, q_step):
    """J of both controllers at one point, plus (k_p, N, settled flags)."""
    closed = {}
    if pid is not None:
        closed["pid"] = _pid_closed_loop(_pid_blocks(pid, Ts), model)
    if fsp is not None:
        try:
            closed["fsp"] = _fsp_closed_loop(_fsp_blocks(fsp, model, Ts), model)
        except (ValueError, np.linalg.LinAlgError):
            pass
    ks = {name: _settle_samples(c[4], model.d) for name, c in closed.items()}
    finite = [k for k in ks.values() if k is not None]
    k_p = min(max(finite), _MAX_SETTLE) if finite else 2 * (model.d + 1) + 10
    N = 2 * k_p + 1
    t = np.arange(N) * Ts
    t_p = k_p * Ts
    J, settled = {}, {}
    for name, c in closed.items():
        if ks[name] is None:
            J[name], settled[name] = np.inf, False
            continue
        r, y = _responses(c, N, k_p, r_step, q_step)
        J[name] = performance_index(t=t, r=r, y=y, t_r=0.0, t_p=t_p, L=L, per_sample=True)
        settled[name] = ks[name] <= k_p
    return J, settled, k_p, N


# ------------------------------------------------------------------ driver
def _axis(name, values, default, low, high):
    if values is None:
        return default
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterTypeError(f"{name} must be a sequence of real numbers; got {values!r}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr < low) or np.any(arr > high):
        raise ValueError(f"{name} must be finite values in [{low:g}, {high:g}]; got {values!r}")
    return arr


def _compute(kind, x, t0, s, progress):
    nx, nt = x.size, t0.size
    errs = s["model_errors"]
    out = {name: {c: None for c in CONTROLLERS} for name in _PER_CONTROLLER}
    for c in CONTROLLERS:
        out["valid"][c] = np.zeros((nx, nt), dtype=bool)
        out["stable"][c] = np.full((nx, nt), -1, dtype=np.int8)
        out["settled"][c] = np.zeros((nx, nt), dtype=bool)
        for name in ("Ms", "DM", "wc", "J"):
            out[name][c] = np.full((nx, nt), np.nan)
        out["n_crossovers"][c] = np.zeros((nx, nt), dtype=np.int16)
        out["ri_ok"][c] = np.zeros((len(errs), nx, nt), dtype=bool)
        out["ri_margin"][c] = np.full((len(errs), nx, nt), np.nan)
    Ts_arr = np.zeros(nx)
    t_p = np.full((nx, nt), np.nan)
    t_end = np.full((nx, nt), np.nan)

    from tqdm import tqdm

    bar = tqdm(total=nx, desc=f"{kind} map", unit="row", disable=not progress, file=sys.stderr, leave=False)
    try:
        for i in range(nx):
            plant, L = _plant(kind, float(x[i]))
            Ts = L / s["samples_per_delay"]
            Ts_arr[i] = Ts
            model = c2d(plant, Ts)
            designs = [_designs(kind, plant, float(tj) * L, s["fsp_beta"]) for tj in t0]
            for c, pos in (("pid", 0), ("fsp", 1)):
                ds = [d[pos] for d in designs]
                if c == "pid":
                    keys = ("kc", "Ti", "Td", "alpha")
                else:
                    keys = ("K", "tau_i", "beta", "Tf")
                params = {k: np.array([getattr(d, k) if d is not None else np.nan for d in ds], dtype=float)
                          for k in keys}
                with np.errstate(all="ignore"):
                    row = _frequency_row(kind, plant, c, params, ds, errs)
                out["valid"][c][i] = [d is not None for d in ds]
                for name in ("Ms", "DM", "wc", "n_crossovers", "stable"):
                    out[name][c][i] = row[name]
                out["ri_ok"][c][:, i] = row["ri_ok"]
                out["ri_margin"][c][:, i] = row["ri_margin"]
            for j, (pid, fsp) in enumerate(designs):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    J, settled, k_p, N = _time_point(pid, fsp, model, L, Ts, s["r_step"], s["q_step"])
                t_p[i, j] = k_p * Ts
                t_end[i, j] = (N - 1) * Ts
                for c in J:
                    out["J"][c][i, j] = J[c]
                    out["settled"][c][i, j] = settled[c]
            bar.update(1)
    finally:
        bar.close()
    m = ProcessMap(kind=kind, x=x, t0=t0, settings=s, Ts=Ts_arr, t_p=t_p, t_end=t_end)
    for name, per in out.items():
        setattr(m, name, per)
    return m


def process_map(kind, *, x=None, t0=None, n=40, model_errors=(0.02, 0.10), samples_per_delay=20,
                r_step=1.0, q_step=-0.2, fsp_beta="thesis", cache=True, cache_dir=None, progress=True):
    """Compute the PID-versus-FSP indices over a grid of processes and tunings (section 3.1.1, in batch).

    Parameters
    ----------
    kind : {"stable", "integrating", "unstable"}
        The process class: ``e^{-Ls}/(s + 1)``, ``e^{-Ls}/s`` or
        ``e^{-Ls}/(s - 1)`` (``K = 1``, ``tau = 1`` s, section 3.1.1).
    x : array_like, optional
        ``L/tau`` values (``L`` in seconds for the integrating class), each in
        ``[1e-3, 1e3]``. Default: ``n`` values log-spaced from 0.05 to 20.
    t0 : array_like, optional
        ``T0/L`` values, each in ``[1e-2, 1e2]``. Default: ``n`` values
        log-spaced from 0.3 to 5.
    n : int, optional
        Points per axis of the default grid, ``>= 2`` (default 40).
    model_errors : float or sequence of float, optional
        Relative errors in gain, time constant (not for the integrating class)
        and dead time for the ``R_I > dP`` test, each in ``(0, 1)``; default 2 %
        (section 3.1.1) and 10 %.
    samples_per_delay : int, optional
        ``Ts = L/samples_per_delay`` for J (integer dead time in samples),
        ``>= 2`` (default 20; section 3.1.2 has ``L/Ts = 27``). J on the
        per-sample scale is the integral of eq. 2.75 divided by ``Ts``, so it
        grows about in proportion: compare ratios, or maps with the same setting.
    r_step, q_step : float, optional
        The reference step at ``t = 0`` and the load step at ``t_p`` (at the
        plant input); default 1 and -0.2 as in section 3.1.2. Not both 0.
    fsp_beta : {"thesis", "exact", "pade"}, optional
        The FSP's robustness filter: ``"thesis"`` (default) uses the Padé
        ``beta`` for the stable class (as section 3.1.1 does, ``F_r = 1/F``)
        and the exact one otherwise (an unstable model needs it).
    cache : bool, optional
        Load the map from the cache if it is there, save it after computing
        it (default True). The key is a hash of every input above, the
        library version and the source of the modules used.
    cache_dir : str or path-like, optional
        Where the cache lives; default :func:`default_cache_dir`
        (``$DEADTIME_MAPS_CACHE`` overrides it).
    progress : bool, optional
        Show a progress bar (tqdm, on stderr) while computing; default True.
        Nothing is shown for a map read from the cache or with ``False``.

    Returns
    -------
    ProcessMap

    Raises
    ------
    ValueError
        For an unknown ``kind`` or ``fsp_beta``, or a value out of its range.
    TypeError
        For a non-numeric axis or option.

    Examples
    --------
    The lag-dominant case of section 3.1.1 (``L = 0.2`` s) at ``T0 = 0.3`` s
    and ``0.15`` s: the printed delay margins of the PID are 0.271 s and 0.11 s.

    >>> from deadtime import maps
    >>> m = maps.process_map("stable", x=[0.2], t0=[1.5, 0.75], cache=False, progress=False)
    >>> print(" ".join(f"{v:.4f}" for v in m.DM["pid"][0]))
    0.2718 0.1107
    >>> bool(m.J["fsp"][0, 1] < m.J["pid"][0, 1])      # the fast FSP performs better
    True
    >>> maps.process_map("stable", x=[0.0], cache=False)
    Traceback (most recent call last):
        ...
    ValueError: x must be finite values in [0.001, 1000]; got [0.0]
    """
    if not isinstance(kind, str) or kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}; got {kind!r}")
    n = check_integer("n", n, low=2)
    x = _axis("x", x, np.logspace(np.log10(0.05), np.log10(20.0), n), 1e-3, 1e3)
    t0 = _axis("t0", t0, np.logspace(np.log10(0.3), np.log10(5.0), n), 1e-2, 1e2)
    if isinstance(model_errors, (int, float)):
        model_errors = (model_errors,)
    errs = tuple(check_real("model_errors (a relative error)", e, low=0.0, high=1.0, low_open=True,
                            high_open=True) for e in model_errors)
    if not errs:
        raise ValueError("model_errors must hold at least one relative error in (0, 1)")
    spd = check_integer("samples_per_delay", samples_per_delay, low=2)
    r_step = check_real("r_step", r_step)
    q_step = check_real("q_step", q_step)
    if r_step == 0 and q_step == 0:
        raise ValueError("r_step and q_step are both 0: J would be 0 for every design")
    if fsp_beta not in ("thesis", "exact", "pade"):
        raise ValueError(f"fsp_beta must be 'thesis', 'exact' or 'pade'; got {fsp_beta!r}")
    if fsp_beta == "pade" and kind == "unstable":
        raise ValueError("fsp_beta='pade' is not possible for the unstable class (the FSP needs the exact beta)")
    settings = {"r_step": r_step, "q_step": q_step, "model_errors": list(errs), "samples_per_delay": spd,
                "fsp_beta": fsp_beta, "t_r": 0.0, "J_scale": "per_sample", "K": 1.0,
                "tau": None if kind == "integrating" else 1.0, "version": library_version(), "source": source_digest(), "format": _FORMAT}
    key = {"kind": kind, "x": x.tolist(), "t0": t0.tolist(), **settings}
    digest, path = cache_file(kind, key, cache_dir)
    settings["key"] = digest
    if cache:
        hit = load_cached(path, digest)
        if hit is not None:
            return _map_from_arrays(kind, *hit)
    m = _compute(kind, x, t0, settings, bool(progress))
    if cache:
        save_cached(path, settings, _map_arrays(m))
    return m


def process_maps(kinds=KINDS, **kwargs):
    """The maps of several process classes (by default all three): a dict ``kind -> ProcessMap``.

    Parameters
    ----------
    kinds : sequence of str, optional
        Process classes, among ``"stable"``, ``"integrating"``, ``"unstable"``.
    **kwargs
        Passed to :func:`process_map` (``n``, ``model_errors``, ``cache``, ``progress``, ...).

    Returns
    -------
    dict

    Examples
    --------
    >>> from deadtime import maps
    >>> ms = maps.process_maps(n=2, cache=False, progress=False)
    >>> sorted(ms), ms["unstable"].valid["pid"].tolist()       # eq. 2.20 needs L < 2 tau
    (['integrating', 'stable', 'unstable'], [[True, True], [False, False]])
    """
    if isinstance(kinds, str):
        kinds = (kinds,)
    return {k: process_map(k, **kwargs) for k in kinds}
