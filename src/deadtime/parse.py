"""Parse CSPS-style plant strings such as ``"2*exp(-5*s)/(s*(s+1))"``.

CSPS (the MATLAB tool of the thesis) describes a plant as a text expression in
the Laplace variable ``s`` with an optional dead time ``exp(-L*s)``.
:func:`parse_transfer_function` reads such a string into the coefficients and
the dead time of the plant (and :func:`deadtime.parse_plant` into a
:class:`~deadtime.DelayedTF`) with a real tokenizer and a recursive-descent parser; nothing is ever passed to
``eval``, ``exec`` or a computer-algebra system, so arbitrary text is safe.

Grammar (EBNF; whitespace is allowed between any two tokens)::

    plant    = expr , END ;
    expr     = term , { ( "+" | "-" ) , term } ;
    term     = unary , { ( "*" | "/" ) , unary } ;
    unary    = { "+" | "-" } , power ;
    power    = primary , [ ( "^" | "**" ) , exponent ] ;
    exponent = [ "+" | "-" ] , ( INTEGER | "(" , exponent , ")" ) ;
    primary  = NUMBER
             | "s"
             | "exp" , "(" , expr , ")"
             | "(" , expr , ")" ;
    NUMBER   = ( DIGITS , [ "." , [ DIGITS ] ] | "." , DIGITS ) ,
               [ ( "e" | "E" ) , [ "+" | "-" ] , DIGITS ] ;
    INTEGER  = DIGITS ;
    DIGITS   = digit , { digit } ;          (* ASCII 0-9 only *)

Semantics and restrictions:

* ``-s^2`` is ``-(s^2)`` and ``2^-1`` is ``0.5`` (as in MATLAB and Python).
  Chained powers ``a^b^c`` are rejected because MATLAB and Python disagree on
  their meaning; write ``(a^b)^c``.
* Exponents are integer literals with ``|n| <= 20``; negative powers are
  allowed (``s^-1 == 1/s``), and so are powers of delays
  (``exp(-s)^2 == exp(-2*s)``).
* The argument of ``exp`` must reduce to ``-L*s`` with a finite ``L >= 0``.
* Every intermediate value is a rational function of ``s`` times one delay
  ``exp(-L*s)``; products add delays, quotients subtract them, and a sum of
  two non-zero terms must have a single common delay.
* Implicit multiplication (``2s``, ``2exp(-s)``, ``(s+1)(s+2)``) is an error.
* Common powers of ``s`` are cancelled exactly; other common factors are
  cancelled when the roots of numerator and denominator agree to 1e-9
  (relative). The result must be proper, non-zero and have a delay ``>= 0``.

Every failure raises :class:`ValueError` (or :class:`TypeError` for a
non-string argument) with a message naming the offending token and its
position (a 0-based index into the string, as in Python).
"""

from __future__ import annotations

import re

import numpy as np

from .polynomials import cancel_common_roots, trim
from .validation import ParameterTypeError, check_integer

__all__ = ["parse_transfer_function", "MAX_LENGTH", "MAX_DEPTH", "MAX_EXPONENT"]

MAX_LENGTH = 2000
"""Longest accepted plant string (characters)."""

MAX_DEPTH = 100
"""Deepest accepted nesting of parentheses (including ``exp(``)."""

MAX_EXPONENT = 20
"""Largest accepted ``|n|`` in ``x^n``."""

_ROOT_RTOL = 1e-9  # relative distance below which a zero and a pole are cancelled
_CANCEL_RTOL = 1e-11  # residual below which a cancelled fraction counts as unchanged
_DELAY_RTOL = 1e-12  # relative difference below which two delays are equal

_ALLOWED = "only numbers, s, + - * / ^ ( ) and exp(-L*s) are allowed"

_TOKEN_RE = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<number>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*)
  | (?P<op>\*\*|[-+*/^()])
    """,
    re.VERBOSE,
)


class _Token:
    __slots__ = ("kind", "text", "pos")

    def __init__(self, kind, text, pos):
        self.kind = kind  # "number", "name", "op", "bad" (a stray character) or "end"
        self.text = text
        self.pos = pos

    def describe(self):
        if self.kind == "end":
            return f"end of input at position {self.pos}"
        label = {"number": "number", "name": "name", "op": "operator"}.get(self.kind, "character")
        if self.text in ("(", ")"):
            label = "parenthesis"
        return f"{label} {self.text!r} at position {self.pos}"


def _tokenize(text):
    tokens = []
    pos = 0
    n = len(text)
    while pos < n:
        m = _TOKEN_RE.match(text, pos)
        if m is None:
            # reported when the parser reaches it, so that errors come in text order
            tokens.append(_Token("bad", text[pos], pos))
            break
        kind = m.lastgroup
        if kind != "ws":
            tokens.append(_Token(kind, m.group(), pos))
        pos = m.end()
    else:
        tokens.append(_Token("end", "", n))
    return tokens


def _bad_character(t):
    ch = t.text
    hint = ""
    if ch == ".":
        hint = " (attribute access is not allowed)"
    elif ch in "[]{}":
        hint = " (use round parentheses)"
    elif ch == ",":
        hint = " (functions of several arguments are not allowed)"
    return ValueError(f"unexpected character {ch!r} at position {t.pos}{hint}; {_ALLOWED}")


# ---------------------------------------------------------------- polynomials
def _polymul(a, b):
    """Product of two coefficient arrays; ``np.polymul`` for 1-D arrays is exactly
    ``np.convolve``, which is called directly because it is ~20x faster."""
    return np.convolve(a, b)


def _is_zero(p):
    return p.size == 1 and p[0] == 0


def _deg(p):
    return p.size - 1


def _strip_common_s(num, den):
    """Cancel the common power of ``s`` (trailing zero coefficients) exactly."""
    if _is_zero(num) or _is_zero(den):
        return num, den
    kn = num.size - 1 - np.flatnonzero(num)[-1]
    kd = den.size - 1 - np.flatnonzero(den)[-1]
    k = min(kn, kd)
    if k:
        num, den = num[:-k], den[:-k]
    return num, den


def _cancel_roots(num, den):
    """Cancel the common roots of ``num`` and ``den`` (descending powers of ``s``) that agree to
    ``_ROOT_RTOL``, keeping the fraction the same function (:func:`deadtime.polynomials.cancel_common_roots`)."""
    return cancel_common_roots(num, den, descending=True, rtol=_ROOT_RTOL, check_rtol=_CANCEL_RTOL)


# ---------------------------------------------------------------- values
class _Value:
    """``num(s)/den(s) * exp(-delay*s)`` during parsing."""

    __slots__ = ("num", "den", "delay")

    def __init__(self, num, den, delay=0.0):
        self.num = num
        self.den = den
        self.delay = delay

    @property
    def is_zero(self):
        return _is_zero(self.num)


def _combine_delays(a, b):
    """``a + b`` with rounding noise around zero snapped to exactly 0."""
    c = a + b
    if abs(c) <= _DELAY_RTOL * max(abs(a), abs(b)):
        return 0.0
    return c


class _Parser:
    def __init__(self, text, max_degree):
        self.text = text
        self.tokens = _tokenize(text)
        self.i = 0
        self.depth = 0
        self.max_degree = max_degree

    # -- token helpers
    @property
    def tok(self):
        return self.tokens[self.i]

    def _advance(self):
        t = self.tokens[self.i]
        self.i += 1
        return t

    def _at(self, *texts):
        t = self.tok
        return t.kind == "op" and t.text in texts

    def _enter(self, tok):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ValueError(
                f"expression nested too deeply at position {tok.pos} "
                f"(more than {MAX_DEPTH} levels of parentheses)")

    def _leave(self):
        self.depth -= 1

    def _expect_close(self, open_tok):
        if self._at(")"):
            self._advance()
            return
        t = self.tok
        if t.kind == "end":
            raise ValueError(f"unbalanced parentheses: '(' at position {open_tok.pos} is never closed")
        if t.kind in ("number", "name") or (t.kind == "op" and t.text in ("(", "^", "**")):
            raise self._after_operand(t)
        raise self._unexpected(t, expected="')'")

    def _unexpected(self, t, expected=None):
        if t.kind == "bad":
            return _bad_character(t)
        if t.kind == "name" and t.text not in ("s", "exp"):
            return ValueError(f"unexpected name {t.text!r} at position {t.pos}; {_ALLOWED}")
        msg = f"unexpected {t.describe()}"
        if expected:
            msg += f", expected {expected}"
        return ValueError(msg + f"; {_ALLOWED}")

    # -- checks on values
    def _check(self, v, tok):
        where = f" at position {tok.pos}" if tok is not None else ""
        for p in (v.num, v.den):
            if _deg(p) > self.max_degree:
                raise ValueError(
                    f"polynomial degree {_deg(p)} exceeds max_degree={self.max_degree}{where}")
            if not np.all(np.isfinite(p)):
                raise ValueError(f"numeric overflow: a coefficient is not finite{where}")
        if not np.isfinite(v.delay):
            raise ValueError(f"numeric overflow: the delay is not finite{where}")
        if v.is_zero:  # canonical zero: 0/1, no delay
            v.den = np.ones(1)
            v.delay = 0.0
        elif v.num.size == v.den.size and np.array_equal(v.num * v.den[0], v.den * v.num[0]):
            v.num = np.array([v.num[0] / v.den[0]])  # exactly proportional, e.g. (s+1)/(s+1)
            v.den = np.ones(1)
        return v

    def _precheck_degree(self, deg, tok):
        if deg > self.max_degree:
            raise ValueError(
                f"polynomial degree {deg} exceeds max_degree={self.max_degree} "
                f"at position {tok.pos}")

    # -- arithmetic
    def _add(self, a, b, op):
        if b.is_zero:
            return a
        if a.is_zero:
            return b
        if abs(a.delay - b.delay) > _DELAY_RTOL * max(1.0, abs(a.delay), abs(b.delay)):
            raise ValueError(
                f"operator {op.text!r} at position {op.pos} adds terms with delays "
                f"{a.delay:g} and {b.delay:g}: sums of terms with different delays are "
                f"not a rational function times one delay")
        if a.den.shape == b.den.shape and np.array_equal(a.den, b.den):
            num = np.polyadd(a.num, b.num)
            den = a.den
        else:
            self._precheck_degree(_deg(a.den) + _deg(b.den), op)
            self._precheck_degree(max(_deg(a.num) + _deg(b.den), _deg(b.num) + _deg(a.den)), op)
            num = np.polyadd(_polymul(a.num, b.den), _polymul(b.num, a.den))
            den = _polymul(a.den, b.den)
        num, den = _strip_common_s(trim(num, descending=True), trim(den, descending=True))
        return self._check(_Value(num, den, a.delay), op)

    def _mul(self, a, b, op):
        if a.is_zero or b.is_zero:
            return _Value(np.zeros(1), np.ones(1), 0.0)
        self._precheck_degree(_deg(a.num) + _deg(b.num), op)
        self._precheck_degree(_deg(a.den) + _deg(b.den), op)
        num = trim(_polymul(a.num, b.num), descending=True)
        den = trim(_polymul(a.den, b.den), descending=True)
        num, den = _strip_common_s(num, den)
        return self._check(_Value(num, den, _combine_delays(a.delay, b.delay)), op)

    def _div(self, a, b, op):
        if b.is_zero:
            raise ValueError(f"division by zero at position {op.pos} (the divisor is identically 0)")
        recip = _Value(b.den, b.num, -b.delay)
        return self._mul(a, recip, op)

    def _pow(self, base, n, op):
        if n == 0:
            if base.is_zero:
                raise ValueError(f"0^0 is undefined (position {op.pos})")
            return _Value(np.ones(1), np.ones(1), 0.0)
        if base.is_zero:
            if n < 0:
                raise ValueError(f"division by zero at position {op.pos} (0 to a negative power)")
            return base
        num, den = (base.num, base.den) if n > 0 else (base.den, base.num)
        k = abs(n)
        self._precheck_degree(_deg(num) * k, op)
        self._precheck_degree(_deg(den) * k, op)
        pn, pd = np.ones(1), np.ones(1)
        for _ in range(k):
            pn = _polymul(pn, num)
            pd = _polymul(pd, den)
        return self._check(_Value(trim(pn, descending=True), trim(pd, descending=True), base.delay * n), op)

    # -- grammar
    def parse(self):
        if self.tok.kind == "end":
            raise ValueError("empty plant string")
        v = self.expr()
        t = self.tok
        if t.kind != "end":
            raise self._after_operand(t)
        return v

    def _after_operand(self, t):
        """Error for a token that follows a complete operand (a missing operator)."""
        prev = self.tokens[self.i - 1]
        if t.kind == "bad":
            return _bad_character(t)
        if t.kind == "op" and t.text == ")":
            return ValueError(f"unbalanced parentheses: unexpected ')' at position {t.pos}")
        if t.kind in ("number", "name") or (t.kind == "op" and t.text == "("):
            if t.kind == "name" and t.text not in ("s", "exp"):
                return self._unexpected(t)
            if prev.kind == "number" and t.kind == "name":
                fix = f"write {prev.text}*{t.text}"
            else:
                fix = f"insert '*' before {t.text!r}"
            return ValueError(
                f"missing operator before {t.describe()}: implicit multiplication is not "
                f"allowed, {fix}")
        if t.kind == "op" and t.text in ("^", "**"):
            return ValueError(
                f"chained power {t.text!r} at position {t.pos}: a^b^c is ambiguous, "
                f"use parentheses such as (a^b)^c")
        return self._unexpected(t)

    def expr(self):
        v = self.term()
        while self._at("+", "-"):
            op = self._advance()
            rhs = self.term()
            if op.text == "-":
                rhs = _Value(-rhs.num, rhs.den, rhs.delay)
            v = self._add(v, rhs, op)
        return v

    def term(self):
        v = self.unary()
        while self._at("*", "/"):
            op = self._advance()
            rhs = self.unary()
            v = self._mul(v, rhs, op) if op.text == "*" else self._div(v, rhs, op)
        return v

    def unary(self):
        negative = False
        while self._at("+", "-"):  # iterative: long sign runs must not recurse
            if self._advance().text == "-":
                negative = not negative
        v = self.power()
        if negative:
            v = _Value(-v.num, v.den, v.delay)
        return v

    def power(self):
        base = self.primary()
        if self._at("^", "**"):
            op = self._advance()
            n = self.exponent()
            if abs(n) > MAX_EXPONENT:
                raise ValueError(
                    f"exponent {n} after {op.text!r} at position {op.pos} is too large "
                    f"(|n| <= {MAX_EXPONENT})")
            base = self._pow(base, n, op)
        return base

    def exponent(self):
        sign = 1
        if self._at("+", "-"):
            if self._advance().text == "-":
                sign = -1
        t = self.tok
        if t.kind == "number":
            self._advance()
            if not t.text.isdigit():
                raise ValueError(
                    f"exponent {t.text!r} at position {t.pos} is not an integer literal; "
                    f"only integer powers such as s^2 or s^-1 give a rational transfer function")
            return sign * int(t.text)
        if self._at("("):
            open_tok = self._advance()
            self._enter(open_tok)
            n = self.exponent()
            self._expect_close(open_tok)
            self._leave()
            return sign * n
        if t.kind == "end":
            raise ValueError(f"unexpected end of input at position {t.pos}: missing exponent")
        raise ValueError(
            f"exponent must be an integer literal such as 2 or -1, got {t.describe()} "
            f"(expressions like s^s or s^(1+1) are not allowed)")

    def primary(self):
        t = self.tok
        if t.kind == "number":
            self._advance()
            x = float(t.text)
            if not np.isfinite(x):
                raise ValueError(f"number {t.text!r} at position {t.pos} is not finite")
            return _Value(trim(np.array([x]), descending=True), np.ones(1), 0.0)
        if t.kind == "name":
            if t.text == "s":
                self._advance()
                return _Value(np.array([1.0, 0.0]), np.ones(1), 0.0)
            if t.text == "exp":
                self._advance()
                if not self._at("("):
                    raise ValueError(
                        f"expected '(' after 'exp' at position {t.pos}, got {self.tok.describe()}")
                open_tok = self._advance()
                self._enter(open_tok)
                arg = self.expr()
                self._expect_close(open_tok)
                self._leave()
                return self._exp(arg, t)
            raise self._unexpected(t)
        if self._at("("):
            open_tok = self._advance()
            self._enter(open_tok)
            v = self.expr()
            self._expect_close(open_tok)
            self._leave()
            return v
        if t.kind == "end":
            prev = self.tokens[self.i - 1] if self.i else None
            after = f" after {prev.text!r}" if prev is not None else ""
            raise ValueError(f"unexpected end of input at position {t.pos}{after}: an operand is missing")
        raise self._unexpected(t)

    def _exp(self, arg, t):
        def bad(detail):
            return ValueError(
                f"exp() must be of the form exp(-L*s) with L >= 0; the exp at position "
                f"{t.pos} {detail}")

        if arg.is_zero:
            return _Value(np.ones(1), np.ones(1), 0.0)
        if arg.delay != 0:
            raise bad("contains a delay, and exp() inside exp() is not allowed")
        num, den = _cancel_roots(*_strip_common_s(arg.num, arg.den))
        if den.size != 1:
            raise bad("has an argument that is a fraction in s, not a multiple of s")
        if num.size != 2 or num[1] != 0:
            raise bad("has an argument that is not a multiple of s "
                      "(no constant term or powers of s are allowed)")
        L = -num[0] / den[0]
        if not np.isfinite(L):
            raise bad("has a non-finite L")
        if L < 0:
            raise bad(f"has L = {L:g} < 0, a negative delay that would anticipate the input")
        return _Value(np.ones(1), np.ones(1), float(L))


def parse_transfer_function(text, *, max_degree=30):
    """Parse a CSPS-style plant string into ``(num, den, delay)``.

    The coefficients are in descending powers of ``s`` (python-control's
    convention) with a monic denominator and common factors cancelled;
    ``delay`` is the dead time ``L >= 0``. :func:`deadtime.parse_plant` wraps
    the result in a :class:`~deadtime.DelayedTF`.

    Parameters
    ----------
    text, max_degree : str, int
        As in :func:`deadtime.parse_plant`.

    Returns
    -------
    (ndarray, ndarray, float)

    Examples
    --------
    >>> num, den, delay = parse_transfer_function("-3*exp(-1.5*s)/(2*s+1)")
    >>> num.tolist(), den.tolist(), delay
    ([-1.5], [1.0, 0.5], 1.5)
    """
    if not isinstance(text, str):
        raise ParameterTypeError(f"plant must be a string, got {type(text).__name__}")
    check_integer("max_degree", max_degree, low=0)
    if len(text) > MAX_LENGTH:
        raise ValueError(f"plant string too long ({len(text)} characters, at most {MAX_LENGTH})")
    with np.errstate(all="ignore"):
        try:
            v = _Parser(text, max_degree).parse()
        except RecursionError:  # pragma: no cover - depth limit should prevent this
            raise ValueError("expression nested too deeply") from None
        if v.is_zero:
            raise ValueError("the plant is identically zero")
        if v.delay < 0:
            raise ValueError(
                f"negative delay: the plant would anticipate its input "
                f"(total delay {v.delay:g}, e.g. from dividing by exp(-L*s))")
        num, den = _strip_common_s(v.num, v.den)
        num, den = _cancel_roots(num, den)
        if num.size > den.size:
            raise ValueError(
                f"the plant is improper (numerator degree {num.size - 1} > denominator "
                f"degree {den.size - 1}); a physical plant must be proper")
        lead = den[0]
        num, den = num / lead, den / lead
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise ValueError("numeric overflow while normalising the denominator")
        if not np.any(num):
            raise ValueError("the plant is numerically zero (numerator underflowed)")
        return num, den, float(v.delay) + 0.0
