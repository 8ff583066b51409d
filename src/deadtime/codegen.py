"""Generated C99 for the PI/PID + predictor + control signal governor (issue 17, part 4).

:func:`generate_c` writes a self-contained C99 translation of a
:class:`deadtime.GPCPIDController` with the governor ``"csg"`` and
``method="exact"`` (thesis section 5.3, Figs. 36-37: the PI/PID of
eqs. 5.43-5.48 gives ``Δu_UC(k)``, the predictor of eqs. 5.49-5.51 gives
``Δu_UC(k+1)``, and the exact ``Nu = 2`` rule of :mod:`deadtime.csg` turns the
pair into the constrained GPC's first move). Every coefficient is a
``static const`` literal that round-trips (``repr`` for double, ``%.9g`` with
an ``f`` suffix for float); the move uses no ``malloc``, no libm (minima and
maxima are comparisons) and no global mutable state: everything that changes
lives in one ``struct`` the caller owns.

The C API (``dt_`` is the ``prefix``; the header is ``<prefix>pidcsg.h``)::

    typedef double dt_real;                  /* or float: real="float" */
    typedef struct dt_state {                /* the controller's memory */
        dt_real y[DT_NY];                    /* y(k), y(k-1), ... (2 for a PI, 3 for a PID) */
        dt_real du_prev;                     /* Δu(k-1) = u_applied(k-1) - u_applied(k-2) */
        dt_real u_prev;                      /* u(k-1), the control really applied */
        dt_real du_uc0, du_uc1;              /* last (Δu_UC(k), Δu_UC(k+1)), for diagnostics */
        dt_real u_unconstrained;             /* u(k-1) + Δu_UC(k), for diagnostics */
    } dt_state;
    void    dt_init(dt_state *s);            /* = dt_reset: all memories zero (at rest) */
    void    dt_reset(dt_state *s);
    dt_real dt_compute(dt_state *s, dt_real r, dt_real y);   /* control u(k) to send */
    void    dt_update(dt_state *s, dt_real u_applied);        /* what the actuator applied */
    dt_real dt_governor(dt_real du_uc0, dt_real du_uc1, dt_real u_prev);   /* Δu*(k) alone */

It mirrors the Python controller protocol (``docs/architecture.md``, "The
controller protocol"): per sample call ``dt_compute`` once, apply the
actuator's limits, call ``dt_update`` once with what was really applied.
The arithmetic is that of :meth:`GPCPIDController.compute` and
:meth:`~GPCPIDController.update` in the same order, so a double build agrees
with Python to rounding (the test asks 1e-12, relative to ``max(1, |u|)``).
Infinite limits (``None`` or ``±inf`` in :class:`deadtime.Limits`) are
replaced by large finite numbers, ``±1e300`` in double and ``±1e30`` in float
(``DT_BIG``): the governor only compares with them, so the moves are those of
the infinite limits as long as ``|u|``, ``|Δu_UC|`` stay far below
``DT_BIG``. No infinity or NaN is needed, so the code also survives
``-ffinite-math-only``. See ``docs/codegen.md`` for dropping the files into a
microcontroller project.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
import shutil
import struct
import subprocess

import numpy as np

from .pid_gpc import GPCPIDController

__all__ = ["CSource", "generate_c", "find_compiler", "compile_harness"]

_BIG = {"double": 1e300, "float": 1e30}
_SIZE = {"double": 8, "float": 4}
_FLT_MAX = 3.4028234663852886e38


def _literal(x, real):
    """A C literal for ``x`` that reads back to the same ``real`` value."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot print a non-finite coefficient {x!r} as a C literal")
    if real == "double":
        s = repr(x)
        if "." not in s and "e" not in s and "n" not in s:
            s += ".0"
        return s
    if abs(x) > _FLT_MAX:
        raise ValueError(f"the coefficient {x!r} overflows a float; generate with real='double'")
    s = "%.9g" % struct.unpack("f", struct.pack("f", x))[0]
    if "." not in s and "e" not in s:
        s += ".0"
    return s + "f"


def _limit(value, real):
    """A limit as a finite number: ±inf becomes ±DT_BIG."""
    v = float(value)
    if math.isinf(v):
        return _BIG[real] if v > 0 else -_BIG[real]
    return v


class CSource:
    """The generated C: a header, the controller's source and (optionally) a test harness.

    Built by :func:`generate_c`; the strings are ready to write to files.

    Parameters
    ----------
    header : str
        Contents of ``<prefix>pidcsg.h`` (the C API).
    source : str
        Contents of ``<prefix>pidcsg.c`` (the controller: what goes into a firmware).
    harness : str or None
        Contents of ``<prefix>pidcsg_main.c`` (a ``main`` for a PC: a text protocol on
        stdin, a closed loop against a difference-equation plant, a timing loop), or None.
    prefix : str
        Prefix of every C name and file.
    real : {"double", "float"}
        The floating type of the build.
    state_bytes : int
        ``sizeof`` of the state ``struct`` on a machine without padding
        between members of the same type (every member is a ``real``).

    Examples
    --------
    >>> import deadtime as dt
    >>> from deadtime import codegen
    >>> plant = dt.DelayedTF([2.0], [1, 12, 24])
    >>> lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    >>> src = codegen.generate_c(dt.pid_from_gpc(plant, N=10, lam=0.0, Ts=0.02).controller(lim))
    >>> src.files()
    ['dt_pidcsg.h', 'dt_pidcsg.c']
    >>> src.state_bytes
    64
    """

    def __init__(self, header, source, harness, prefix, real, state_bytes):
        self.header = header
        self.source = source
        self.harness = harness
        self.prefix = prefix
        self.real = real
        self.state_bytes = state_bytes

    def files(self):
        """The names of the files :meth:`write` writes, header first.

        Returns
        -------
        list of str

        Examples
        --------
        >>> import deadtime as dt
        >>> from deadtime import codegen
        >>> d = dt.pid_from_gpc(dt.DelayedTF([1.0], [1.0, 1.0]), N=5, lam=0.1, Ts=0.1)
        >>> codegen.generate_c(d.controller(dt.Limits(u=(-1, 1))), prefix="pi_", harness=True).files()
        ['pi_pidcsg.h', 'pi_pidcsg.c', 'pi_pidcsg_main.c']
        """
        names = [f"{self.prefix}pidcsg.h", f"{self.prefix}pidcsg.c"]
        if self.harness is not None:
            names.append(f"{self.prefix}pidcsg_main.c")
        return names

    def write(self, directory):
        """Write the files into ``directory`` (created if missing).

        Parameters
        ----------
        directory : str or path-like
            Where to write ``<prefix>pidcsg.h``, ``<prefix>pidcsg.c`` and the harness.

        Returns
        -------
        list of pathlib.Path
            The files written, header first.

        Examples
        --------
        >>> import tempfile
        >>> import deadtime as dt
        >>> from deadtime import codegen
        >>> d = dt.pid_from_gpc(dt.DelayedTF([1.0], [1.0, 1.0]), N=5, lam=0.1, Ts=0.1)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     paths = codegen.generate_c(d.controller(None)).write(tmp)
        ...     print([p.name for p in paths], "dt_real dt_compute(dt_state *s" in paths[0].read_text())
        ['dt_pidcsg.h', 'dt_pidcsg.c'] True
        """
        directory = pathlib.Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        out = []
        for name, text in zip(self.files(), (self.header, self.source, self.harness)):
            path = directory / name
            path.write_text(text, encoding="utf-8")
            out.append(path)
        return out

    def __repr__(self):
        return f"CSource(prefix={self.prefix!r}, real={self.real!r}, files={self.files()})"


def generate_c(controller, *, real="double", prefix="dt_", harness=False):
    """C99 source of a PI/PID + predictor + governor designed in Python.

    Parameters
    ----------
    controller : GPCPIDController
        Built by :meth:`deadtime.GPCPID.controller` with ``handling="csg"``
        and ``method="exact"`` (the constrained GPC's move, ``Nu = 2``).
    real : {"double", "float"}
        Floating type of every number in the C. Double agrees with Python
        to rounding; float halves the state and suits a single-precision FPU
        (its error against Python is stated in ``docs/codegen.md``).
    prefix : str
        Prefix of every C identifier (``dt_compute``, ``DT_NY``, ...) and file
        name: a C identifier, so that two controllers can live in one firmware.
    harness : bool
        Also write ``<prefix>pidcsg_main.c``, a ``main`` for a PC that reads
        commands on stdin (see the module docstring of the generated file) and
        prints every control with ``%.17g``.

    Returns
    -------
    CSource

    Raises
    ------
    TypeError
        If ``controller`` is not a :class:`deadtime.GPCPIDController`.
    ValueError
        For the clipping governor, ``method="thesis"``, a controller with
        feedforward (``measures_disturbance``), an unknown ``real``, a prefix
        that is not a C identifier, or a coefficient a float cannot hold.

    Examples
    --------
    The case study of section 5.4 (DC motor, GPC ``N = 10``, ``Nu = 2``,
    ``λ = 0``, ``0 <= u <= 14``, ``|Δu| <= 1``):

    >>> import deadtime as dt
    >>> from deadtime import codegen
    >>> plant = dt.DelayedTF([2.0], [1, 12, 24])
    >>> lim = dt.Limits(u=(0.0, 14.0), du=(-1.0, 1.0))
    >>> ctrl = dt.pid_from_gpc(plant, N=10, lam=0.0, Ts=0.02).controller(lim)
    >>> src = codegen.generate_c(ctrl, real="float")
    >>> print([line.split(";")[0] for line in src.source.splitlines() if "dt_v_sum =" in line][0])
    static const dt_real dt_v_sum = 667.03656f
    >>> "malloc" in src.source, "math.h" in src.source
    (False, False)
    """
    if not isinstance(controller, GPCPIDController):
        raise TypeError(
            "generate_c supports a deadtime.GPCPIDController (PI/PID + predictor + CSG, built by "
            f"GPCPID.controller(limits)); got {type(controller).__name__}"
        )
    if real not in _BIG:
        raise ValueError(f"real must be 'double' or 'float', got {real!r}")
    if not isinstance(prefix, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix):
        raise ValueError(f"prefix must be the start of a C identifier (letters, digits, '_'), got {prefix!r}")
    if controller.governor != "csg" or controller.csg is None:
        raise ValueError(f"generate_c supports the governor 'csg' only, got {controller.governor!r}")
    if getattr(controller.csg, "H", None) is None or controller.csg.H.shape != (2, 2):
        raise ValueError("generate_c supports the governor of a GPC with Nu = 2 (a 2x2 H) only")
    if controller.csg.method != "exact":
        raise ValueError(f"generate_c supports the CSG method 'exact' only, got {controller.csg.method!r}")
    if getattr(controller, "measures_disturbance", False):
        raise ValueError("generate_c does not write the feedforward of a measured disturbance yet: design the "
                         "controller without disturbance= (pid_from_gpc(..., disturbance=None))")

    d = controller.design
    csg = controller.csg
    # the numbers GPCPIDController.compute uses, as it computes them
    ly = [float(v) for v in d.l_y]
    lyt = [float(v) for v in d.ly_tilde]
    lu1 = float(d.l_u[0]) if d.l_u.size else 0.0
    # the numbers CSG's exact step uses (from its public, symmetrised H, as CSG.__init__ computes them)
    H = csg.H
    h11, h12, h22 = float(H[0, 0]), float(H[0, 1]), float(H[1, 1])
    w = _sum_line_weight(H)
    dlo, dhi = csg.du_limits if csg.du_limits is not None else (-math.inf, math.inf)
    ulo, uhi = csg.u_limits if csg.u_limits is not None else (-math.inf, math.inf)
    consts = [
        ("v_sum", d.v_sum, "sum of v_i, reference gain of du_UC(k) (eq. 5.38)"),
        ("lu1", lu1, "l_u1, gain of du(k-1) in du_UC(k) (0 for a PI)"),
        ("v_tilde", d.v_tilde, "reference gain of the predictor du_UC(k+1) (eq. 5.49)"),
        ("lu1_tilde", d.lu1_tilde, "gain of du(k-1) in the predictor (eq. 5.50; 0 for a PI)"),
    ]
    consts += [(f"ly{i}", v, f"l_y{i + 1}, gain of y(k{-i or ''}) in du_UC(k)") for i, v in enumerate(ly)]
    consts += [(f"lyt{i}", v, f"l~_y{i + 1}, gain of y(k{-i or ''}) in du_UC(k+1)") for i, v in enumerate(lyt)]
    consts += [
        ("du_min", _limit(dlo, real), "increment limits (+/-DT_BIG: none)"),
        ("du_max", _limit(dhi, real), ""),
        ("u_min", _limit(ulo, real), "magnitude limits (+/-DT_BIG: none)"),
        ("u_max", _limit(uhi, real), ""),
        ("h11", h11, "Hessian H of the GPC's cost (eq. 2.37)"),
        ("h12", h12, ""),
        ("h22", h22, ""),
        ("h12x2", 2.0 * h12, "2 h12"),
        ("r1", h12 / h11, "on du(k+1) = const: du(k) = du_UC(k) - r1 (du(k+1) - du_UC(k+1))"),
        ("r2", h12 / h22, "on du(k) = const: du(k+1) = du_UC(k+1) - r2 (du(k) - du_UC(k))"),
        ("w", w, "on du(k) + du(k+1) = t: du(k) = du_UC(k) + w (t - s_UC) (eq. 5.7)"),
    ]
    p, P = prefix, prefix.upper()
    decl = []
    for name, value, comment in consts:
        c = f"   /* {comment} */" if comment else ""
        decl.append(f"static const {p}real {p}{name} = {_literal(value, real)};{c}")
    ny = len(ly)
    shift = "\n".join(f"    s->y[{i}] = s->y[{i - 1}];" for i in range(ny - 1, 0, -1))
    acc = "\n".join(f"    du0 += {p}ly{i} * s->y[{i}];\n    du1 += {p}lyt{i} * s->y[{i}];" for i in range(ny))
    lim = controller.limits
    info = (f"{d.kind} from a GPC with Nu = 2, N = {d.gpc.N}, Ts = {d.Ts!r} s; limits u = {lim.u}, du = {lim.du}; "
            f"K_du = {d.K_du:.6g}, K_u = {d.K_u:.6g} (eq. 5.34)")
    subs = {
        "@p@": p, "@P@": P, "@REAL@": real, "@NY@": str(ny), "@INFO@": info,
        "@BIG@": _literal(_BIG[real], real), "@MAXCOST@": "DBL_MAX" if real == "double" else "FLT_MAX",
        "@CONSTS@": "\n".join(decl), "@SHIFT@": shift, "@ACC@": acc,
        "@TS@": _literal(d.Ts, real),
    }
    header = _fill(_HEADER, subs)
    source = _fill(_SOURCE, subs)
    main = _fill(_HARNESS, subs) if harness else None
    return CSource(header, source, main, prefix, real, (ny + 5) * _SIZE[real])


def _sum_line_weight(H):
    """``w`` of the sum line, computed as CSG does: ``(Hi[0,0] + Hi[0,1]) / Hi.sum()`` with ``Hi = inv(H)``."""
    Hi = np.linalg.inv(H)
    return float((Hi[0, 0] + Hi[0, 1]) / Hi.sum())


def _fill(template, subs):
    for key, value in subs.items():
        template = template.replace(key, value)
    return template


def find_compiler():
    """The system C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH, else None.

    Returns
    -------
    str or None
        The compiler's path.

    Examples
    --------
    >>> from deadtime import codegen
    >>> cc = codegen.find_compiler()
    >>> cc is None or isinstance(cc, str)
    True
    """
    env = os.environ.get("CC")
    if env and shutil.which(env):
        return shutil.which(env)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off")


def compile_harness(source, directory, *, cc=None, opt="-O2", flags=FLAGS):
    """Write ``source`` (with its harness) into ``directory`` and build the harness executable.

    The controller's translation unit is compiled on its own first
    (``-c``, no ``-lm`` anywhere), then linked with the harness.

    Parameters
    ----------
    source : CSource
        From :func:`generate_c` with ``harness=True``.
    directory : str or path-like
        Build folder (created if missing).
    cc : str, optional
        The compiler (default: :func:`find_compiler`).
    opt : str
        Optimisation flag (default ``-O2``).
    flags : sequence of str
        Other compiler flags; the default is strict C99 with every warning an
        error, and no contraction of ``a*b + c`` into fused multiply-adds
        (which would round differently from Python).

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The harness executable and the controller's object file.

    Raises
    ------
    ValueError
        If ``source`` has no harness.
    RuntimeError
        If no compiler is found or the compiler fails (its messages included).

    Examples
    --------
    Compiling is slow for a doctest; the call is

    >>> from deadtime import codegen
    >>> codegen.FLAGS[:2]
    ('-std=c99', '-Wall')

    and ``exe, obj = codegen.compile_harness(src, "build")`` builds ``build/dt_pidcsg_main``.
    """
    if source.harness is None:
        raise ValueError("source has no harness: generate it with generate_c(..., harness=True)")
    cc = cc or find_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC, or install cc/gcc/clang)")
    paths = source.write(directory)
    directory = pathlib.Path(directory)
    obj = directory / (paths[1].stem + ".o")
    exe = directory / paths[2].stem
    for cmd in ([cc, *flags, opt, "-c", str(paths[1]), "-o", str(obj)],
                [cc, *flags, opt, str(paths[2]), str(obj), "-o", str(exe)]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stdout}{proc.stderr}")
    return exe, obj


_HEADER = r"""/* @p@pidcsg.h -- generated by deadtime.codegen; do not edit (regenerate from Python).
 *
 * @INFO@
 *
 * PI/PID + predictor + control signal governor (thesis Silva 2023, Figs. 36-37), C99, @REAL@.
 * Per sample: u = @p@compute(&s, r, y); apply the actuator; @p@update(&s, u_applied).
 * No dynamic allocation, no math library, no global mutable state: the struct below is the whole memory.
 */
#ifndef @P@PIDCSG_H
#define @P@PIDCSG_H

#ifdef __cplusplus
extern "C" {
#endif

typedef @REAL@ @p@real;

#define @P@NY @NY@              /* past outputs kept: 2 for a PI, 3 for a PID */
#define @P@TS @TS@             /* sampling period (s) the controller was designed for */
#define @P@BIG @BIG@          /* stands for an infinite limit */

typedef struct @p@state {
    @p@real y[@P@NY];           /* y(k), y(k-1), ... as seen by the last compute */
    @p@real du_prev;            /* du(k-1): the applied increment */
    @p@real u_prev;             /* u(k-1): the control really applied */
    @p@real du_uc0;             /* last du_UC(k) (diagnostics) */
    @p@real du_uc1;             /* last du_UC(k+1) (diagnostics) */
    @p@real u_unconstrained;    /* u(k-1) + du_UC(k) (diagnostics) */
} @p@state;

/* Back to rest: all memories zero. @p@init is the same call, for the first use. */
void @p@init(@p@state *s);
void @p@reset(@p@state *s);

/* The control u(k) to send, inside the limits, from the reference r(k) and the measured y(k). */
@p@real @p@compute(@p@state *s, @p@real r, @p@real y);

/* Record the control the actuator really applied at this sample (call once, after compute). */
void @p@update(@p@state *s, @p@real u_applied);

/* The governor alone: the constrained GPC's first move du*(k) from (du_UC(k), du_UC(k+1)) and u(k-1). */
@p@real @p@governor(@p@real du_uc0, @p@real du_uc1, @p@real u_prev);

#ifdef __cplusplus
}
#endif

#endif /* @P@PIDCSG_H */
"""

_SOURCE = r"""/* @p@pidcsg.c -- generated by deadtime.codegen; do not edit (regenerate from Python).
 *
 * @INFO@
 *
 * The arithmetic of deadtime.GPCPIDController.compute/update and of the exact CSG.step (Nu = 2), in the
 * same order. Build without -ffast-math; with GCC in a GNU mode (-std=gnu99, the default) also pass
 * -ffp-contract=off to get Python's roundings exactly (fused multiply-adds round differently).
 */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

#include <float.h>
#include "@p@pidcsg.h"

@CONSTS@

void @p@reset(@p@state *s)
{
    int i;
    for (i = 0; i < @P@NY; i++)
        s->y[i] = 0;
    s->du_prev = 0;
    s->u_prev = 0;
    s->du_uc0 = 0;
    s->du_uc1 = 0;
    s->u_unconstrained = 0;
}

void @p@init(@p@state *s)
{
    @p@reset(s);
}

@p@real @p@governor(@p@real du_uc0, @p@real du_uc1, @p@real u_prev)
{
    const @p@real dlo = @p@du_min, dhi = @p@du_max;
    const @p@real c = @p@u_min - u_prev;
    const @p@real e = @p@u_max - u_prev;
    const @p@real s = du_uc0 + du_uc1;
    @p@real a1, b1, lo, hi, x1, x2, d1, d2, m, t, j;
    @p@real best_x, best_j;
    int by_bound;

    if (dlo <= du_uc1 && du_uc1 <= dhi && c <= s && s <= e && dlo <= du_uc0 && du_uc0 <= dhi
        && c <= du_uc0 && du_uc0 <= e)
        return du_uc0;                          /* the unconstrained optimum is feasible */
    a1 = dlo > c ? dlo : c;                     /* bounds of du(k) */
    b1 = dhi < e ? dhi : e;
    best_x = du_uc0;
    best_j = @MAXCOST@;
    /* On each violated line: the H-projection of x_UC, clamped to the line's segment in the polygon;
       a clamped point (a vertex) is the optimum when its KKT multiplier has the right sign. */
    if (du_uc0 > b1 || du_uc0 < a1) {           /* the line du(k) = b1 (or a1) */
        x1 = du_uc0 > b1 ? b1 : a1;
        x2 = du_uc1 - @p@r2 * (x1 - du_uc0);
        lo = c - x1;
        if (dlo > lo)
            lo = dlo;
        hi = e - x1;
        if (dhi < hi)
            hi = dhi;
        if (lo <= x2 && x2 <= hi)
            return x1;
        if (x2 < lo) {
            by_bound = lo == dlo;
            x2 = lo;
        } else {
            by_bound = hi == dhi;
            x2 = hi;
        }
        d1 = x1 - du_uc0;
        d2 = x2 - du_uc1;
        m = @p@h11 * d1 + @p@h12 * d2;
        m = by_bound ? -m : @p@h12 * d1 + @p@h22 * d2 - m;
        if (du_uc0 > b1 ? m >= 0 : m <= 0)
            return x1;
        best_x = x1;
        best_j = d1 * (@p@h11 * d1 + @p@h12x2 * d2) + @p@h22 * d2 * d2;
    }
    if (du_uc1 > dhi || du_uc1 < dlo) {         /* the line du(k+1) = dhi (or dlo) */
        x2 = du_uc1 > dhi ? dhi : dlo;
        lo = c - x2;
        if (a1 > lo)
            lo = a1;
        hi = e - x2;
        if (b1 < hi)
            hi = b1;
        if (lo <= hi) {
            x1 = du_uc0 - @p@r1 * (x2 - du_uc1);
            if (lo <= x1 && x1 <= hi)
                return x1;
            if (x1 < lo) {
                by_bound = lo == a1;
                x1 = lo;
            } else {
                by_bound = hi == b1;
                x1 = hi;
            }
            d1 = x1 - du_uc0;
            d2 = x2 - du_uc1;
            m = @p@h12 * d1 + @p@h22 * d2;
            m = by_bound ? -m : @p@h11 * d1 + @p@h12 * d2 - m;
            if (du_uc1 > dhi ? m >= 0 : m <= 0)
                return x1;
            j = d1 * (@p@h11 * d1 + @p@h12x2 * d2) + @p@h22 * d2 * d2;
            if (j < best_j) {
                best_x = x1;
                best_j = j;
            }
        }
    }
    if (s > e || s < c) {                       /* the line du(k) + du(k+1) = e (or c) */
        t = s > e ? e : c;
        lo = t - dhi;
        if (a1 > lo)
            lo = a1;
        hi = t - dlo;
        if (b1 < hi)
            hi = b1;
        if (lo <= hi) {
            x1 = du_uc0 + @p@w * (t - s);
            if (lo <= x1 && x1 <= hi)
                return x1;
            if (x1 < lo) {
                by_bound = lo == a1;
                x1 = lo;
            } else {
                by_bound = hi == b1;
                x1 = hi;
            }
            d1 = x1 - du_uc0;
            d2 = t - x1 - du_uc1;
            m = by_bound ? -(@p@h12 * d1 + @p@h22 * d2) : -(@p@h11 * d1 + @p@h12 * d2);
            if (s > e ? m >= 0 : m <= 0)
                return x1;
            if (d1 * (@p@h11 * d1 + @p@h12x2 * d2) + @p@h22 * d2 * d2 < best_j)
                best_x = x1;
        }
    }
    return best_x;
}

@p@real @p@compute(@p@state *s, @p@real r, @p@real y)
{
    @p@real du0, du1, up;
@SHIFT@
    s->y[0] = y;
    du0 = @p@v_sum * r + @p@lu1 * s->du_prev;          /* eq. 5.38 */
    du1 = @p@v_tilde * r + @p@lu1_tilde * s->du_prev;  /* eq. 5.49 */
@ACC@
    s->du_uc0 = du0;
    s->du_uc1 = du1;
    up = s->u_prev;
    s->u_unconstrained = up + du0;
    return up + @p@governor(du0, du1, up);
}

void @p@update(@p@state *s, @p@real u_applied)
{
    s->du_prev = u_applied - s->u_prev;
    s->u_prev = u_applied;
}
"""

_HARNESS = r"""/* @p@pidcsg_main.c -- test and timing harness for @p@pidcsg.c (a PC program, not for the target).
 *
 * Reads commands on stdin, one per line, and prints numbers with %.17g:
 *   R                      reset the controller and the plant
 *   C r y                  u = compute(r, y); print "u du_uc0 du_uc1" (no update)
 *   U ua                   update(ua)
 *   S r y                  compute then update with the same u; print "u du_uc0 du_uc1"
 *   P na nb d a1..a_na b0..b_nb   plant A(z^-1) y = z^-d B(z^-1) w(k-1) (in double), history zeroed
 *   L r noise q            one closed-loop sample: y = plant, u = compute(r, y + noise), update(u),
 *                          plant input w = u + q; print "y u"
 *   D r y ua               store a sample for the timing loop
 *   B reps                 time reps passes of compute+update over the stored samples, then the
 *                          governor alone on their (du_uc0, du_uc1, u_prev); print "ns_move ns_governor sum"
 *   Z                      print sizeof(@p@state)
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "@p@pidcsg.h"

#define MAXORD 16
#define MAXDELAY 256
#define MAXDATA 65536

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(void)
{
    static char line[8192];
    static double dr[MAXDATA], dy[MAXDATA], dua[MAXDATA];
    static @p@real g0[MAXDATA], g1[MAXDATA], gu[MAXDATA];
    double pa[MAXORD], pb[MAXORD], yp[MAXORD], wp[MAXORD + MAXDELAY + 1];
    int na = 0, nb = -1, pd = 0, nw = 1, ndata = 0, i;
    @p@state st;

    @p@init(&st);
    memset(yp, 0, sizeof yp);
    memset(wp, 0, sizeof wp);
    while (fgets(line, sizeof line, stdin)) {
        char *p = line + 1;
        switch (line[0]) {
        case 'R':
            @p@reset(&st);
            memset(yp, 0, sizeof yp);
            memset(wp, 0, sizeof wp);
            break;
        case 'C':
        case 'S': {
            double r = strtod(p, &p);
            double y = strtod(p, &p);
            @p@real u = @p@compute(&st, (@p@real)r, (@p@real)y);
            if (line[0] == 'S')
                @p@update(&st, u);
            printf("%.17g %.17g %.17g\n", (double)u, (double)st.du_uc0, (double)st.du_uc1);
            break;
        }
        case 'U':
            @p@update(&st, (@p@real)strtod(p, &p));
            break;
        case 'P':
            na = (int)strtol(p, &p, 10);
            nb = (int)strtol(p, &p, 10);
            pd = (int)strtol(p, &p, 10);
            if (na < 0 || na > MAXORD || nb < 0 || nb >= MAXORD || pd < 0 || pd > MAXDELAY) {
                fprintf(stderr, "bad plant orders\n");
                return 2;
            }
            for (i = 0; i < na; i++)
                pa[i] = strtod(p, &p);
            for (i = 0; i <= nb; i++)
                pb[i] = strtod(p, &p);
            nw = pd + nb + 1;
            memset(yp, 0, sizeof yp);
            memset(wp, 0, sizeof wp);
            break;
        case 'L': {
            double r = strtod(p, &p);
            double noise = strtod(p, &p);
            double q = strtod(p, &p);
            double y = 0.0;
            @p@real u;
            for (i = 0; i < na; i++)
                y -= pa[i] * yp[i];
            for (i = 0; i <= nb; i++)
                y += pb[i] * wp[pd + i];
            u = @p@compute(&st, (@p@real)(r), (@p@real)(y + noise));
            @p@update(&st, u);
            for (i = na - 1; i > 0; i--)
                yp[i] = yp[i - 1];
            yp[0] = y;
            for (i = nw - 1; i > 0; i--)
                wp[i] = wp[i - 1];
            wp[0] = (double)u + q;
            printf("%.17g %.17g\n", y, (double)u);
            break;
        }
        case 'D':
            if (ndata < MAXDATA) {
                dr[ndata] = strtod(p, &p);
                dy[ndata] = strtod(p, &p);
                dua[ndata] = strtod(p, &p);
                ndata++;
            }
            break;
        case 'B': {
            long reps = strtol(p, &p, 10), k;
            double t0, t1, t2, sum = 0.0;
            @p@real acc = 0;
            if (ndata == 0 || reps < 1) {
                fprintf(stderr, "B needs stored samples (D) and reps >= 1\n");
                return 2;
            }
            @p@reset(&st);
            for (i = 0; i < ndata; i++) {
                @p@compute(&st, (@p@real)dr[i], (@p@real)dy[i]);
                g0[i] = st.du_uc0;
                g1[i] = st.du_uc1;
                gu[i] = st.u_prev;
                @p@update(&st, (@p@real)dua[i]);
            }
            t0 = now_ns();
            for (k = 0; k < reps; k++) {
                @p@reset(&st);
                for (i = 0; i < ndata; i++) {
                    acc += @p@compute(&st, (@p@real)dr[i], (@p@real)dy[i]);
                    @p@update(&st, (@p@real)dua[i]);
                }
            }
            t1 = now_ns();
            sum += (double)acc;
            acc = 0;
            for (k = 0; k < reps; k++)
                for (i = 0; i < ndata; i++)
                    acc += @p@governor(g0[i], g1[i], gu[i]);
            t2 = now_ns();
            sum += (double)acc;
            printf("%.6g %.6g %.17g\n", (t1 - t0) / ((double)reps * ndata), (t2 - t1) / ((double)reps * ndata),
                   sum);
            break;
        }
        case 'Z':
            printf("%lu\n", (unsigned long)sizeof(@p@state));
            break;
        default:
            break;
        }
        fflush(stdout);
    }
    return 0;
}
"""
