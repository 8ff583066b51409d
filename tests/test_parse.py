"""Tests for deadtime.parse.parse_plant (CSPS-style plant strings)."""

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import deadtime as dt
from deadtime import parse_plant
from deadtime.plants import DelayedTF

W = np.array([0.013, 0.37, 1.3, 4.1, 23.0])


def assert_same_response(P, Q, w=W, rtol=1e-10):
    """P(jw) == Q(jw) within ``rtol`` of a rounding-error scale.

    The scale is |P| plus the size of the terms that make up num(jw)/den(jw), so
    frequencies where num or den nearly cancel do not give false failures;
    frequencies at (or very near) a pole of P are skipped.
    """
    w = np.asarray(w, dtype=float)
    s = 1j * w
    num_abs = np.polyval(np.abs(P.num), w)
    den_abs = np.polyval(np.abs(P.den), w)
    den_val = np.abs(np.polyval(P.den, s))
    keep = den_val > 1e-6 * den_abs
    assert np.any(keep), "all test frequencies are at poles"
    a = P.freqresp(w[keep])
    b = Q.freqresp(w[keep])
    scale = np.abs(a) + num_abs[keep] / den_val[keep] * (1 + den_abs[keep] / den_val[keep])
    assert np.all(np.abs(a - b) <= rtol * scale), (P, Q, a, b)
    assert abs(P.delay - Q.delay) <= rtol * max(1.0, P.delay)


# --------------------------------------------------------------- examples
EXAMPLES = [
    ("1/(s+1)*exp(-2*s)", DelayedTF([1], [1, 1], 2)),
    ("2*exp(-5*s)/(s*(s+1)*(0.5*s+1)*(0.1*s+1))", DelayedTF([2], [0.05, 0.65, 1.6, 1, 0], 5)),
    ("1/s^2", DelayedTF([1], [1, 0, 0])),
    ("1/s**2", DelayedTF([1], [1, 0, 0])),
    ("exp(-0.4*s)/(s-1)", DelayedTF([1], [1, -1], 0.4)),
    ("(s+2)/((s+1)*(s+3))", DelayedTF([1, 2], [1, 4, 3])),
    ("-3*exp(-1.5*s)/(2*s+1)", DelayedTF([-3], [2, 1], 1.5)),
    ("1.5e-2/(s+1)", DelayedTF([0.015], [1, 1])),
    ("  1 /\t( s+ 1 )*exp( - 2 * s )\n", DelayedTF([1], [1, 1], 2)),
    ("exp(-s*2)/(s+1)", DelayedTF([1], [1, 1], 2)),
    ("exp(-(2*s))/(s+1)", DelayedTF([1], [1, 1], 2)),
    ("exp(-s/4)/(s+1)", DelayedTF([1], [1, 1], 0.25)),
    ("exp(-s)^2/(s+1)", DelayedTF([1], [1, 1], 2)),
    ("exp(-s)*exp(-0.5*s)/s", DelayedTF([1], [1, 0], 1.5)),
    ("exp(-3*s)/exp(-s)/s", DelayedTF([1], [1, 0], 2)),
    ("s^-1", DelayedTF([1], [1, 0])),
    ("s^(-2)*exp(-1*s)", DelayedTF([1], [1, 0, 0], 1)),
    ("(s+1)^2/(s^3+1)", DelayedTF([1, 1], [1, -1, 1])),  # s^3+1 = (s+1)(s^2-s+1)
    ("(s+1)^2/(s^3+2)", DelayedTF([1, 2, 1], [1, 0, 0, 2])),
    ("2^-1/s", DelayedTF([0.5], [1, 0])),
    ("5", DelayedTF([5], [1])),
    ("-2*exp(-3*s)", DelayedTF([-2], [1], 3)),
    ("1/(s+1) + 1/(s+2)", DelayedTF([2, 3], [1, 3, 2])),
    ("exp(-s)/(s+1) - exp(-s)/(s+2)", DelayedTF([1], [1, 3, 2], 1)),
    ("0*exp(-s) + 1/(s+1)", DelayedTF([1], [1, 1])),
    ("--1/(s+1)", DelayedTF([1], [1, 1])),
    ("1/(+s+1)", DelayedTF([1], [1, 1])),
    ("exp(0*s)/(s+1)", DelayedTF([1], [1, 1])),
    ("1./(.5*s+1E0)", DelayedTF([1], [0.5, 1])),
    # cancellation
    ("s/(s*(s+1))", DelayedTF([1], [1, 1])),
    ("(s+1)/((s+1)*(s+2))", DelayedTF([1], [1, 2])),
    ("(s^2+1)/((s^2+1)*(s+3))", DelayedTF([1], [1, 3])),
    ("exp(-0.3*s)/(exp(-0.1*s)*exp(-0.2*s)*(s+1))", DelayedTF([1], [1, 1])),
]


@pytest.mark.parametrize("text, expected", EXAMPLES)
def test_examples(text, expected):
    P = parse_plant(text)
    assert isinstance(P, DelayedTF)
    assert P.den[0] == pytest.approx(1.0)
    assert P.delay == pytest.approx(expected.delay, rel=1e-12, abs=1e-15)
    assert P.num.size == expected.num.size, P
    assert P.den.size == expected.den.size, P
    np.testing.assert_allclose(P.num, expected.num, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(P.den, expected.den, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(P.freqresp(W), expected.freqresp(W), rtol=1e-10)


def test_thesis_example_equals_hand_built():
    P = parse_plant("2*exp(-5*s)/(s*(s+1)*(0.5*s+1)*(0.1*s+1))")
    assert P == DelayedTF([2], [0.05, 0.65, 1.6, 1, 0], 5)
    assert P.delay == 5.0


def test_powers_of_s_spellings_agree():
    assert parse_plant("1/s^2") == parse_plant("1/s**2") == parse_plant("s^-2") == parse_plant("1/(s*s)")


def test_improper_plant():
    with pytest.raises(ValueError, match="improper"):
        parse_plant("s^2")
    with pytest.raises(ValueError, match="improper"):
        parse_plant("(s+1)^2/(s+1)")


def test_cancellation_is_not_forced_when_unsure():
    # a double root is computed with ~1e-8 error: no numerical cancellation,
    # but the result is still the right plant
    P = parse_plant("(s+1)^2/(s+1)^3")
    assert_same_response(P, DelayedTF([1], [1, 1]))


def test_cancellation_of_many_factors_stays_accurate():
    n = "*".join(f"(s+{k})" for k in range(1, 16))
    P = parse_plant(f"({n})/({n}*(s+99))")
    assert_same_response(P, DelayedTF([1], [1, 99]), w=[0.01, 0.3, 1, 10, 100, 1e3], rtol=1e-10)
    # exactly proportional numerator and denominator cancel as they are built
    assert parse_plant("*".join(["(s+1)/(s+1)"] * 50) + "/(s+2)") == DelayedTF([1], [1, 2])


def test_str_round_trip_of_examples():
    for text, _ in EXAMPLES:
        P = parse_plant(text)
        assert parse_plant(str(P)) == P


def test_max_degree():
    assert parse_plant("1/(s+1)^20").order == 20
    with pytest.raises(ValueError, match="max_degree"):
        parse_plant("1/(s+1)^20", max_degree=10)
    with pytest.raises(ValueError, match="max_degree"):
        parse_plant("1/((s+1)^16*(s+2)^16)")


def test_non_string_input():
    for bad in (None, 1.0, b"1/(s+1)", ["1/(s+1)"], DelayedTF([1], [1, 1])):
        with pytest.raises(TypeError):
            parse_plant(bad)


# --------------------------------------------------------------- errors
BAD = [
    ("x", "unexpected name 'x' at position 0"),
    ("1/(s+x)", "unexpected name 'x' at position 5"),
    ("sin(s)/(s+1)", "sin"),
    ("__import__('os')", "__import__"),
    ("s.real", "position 1"),
    ("1/(s+1).__class__", "'.'"),
    ("[1]/(s+1)", r"'\['"),
    ("1/(s+1), 2", "','"),
    ("a = 1/(s+1)", "'a'"),
    ("'1/(s+1)'", "position 0"),
    ('"1/(s+1)"', "position 0"),
    ("", "empty"),
    ("   ", "empty"),
    ("1/(s+1)*", "end of input"),
    ("1/(s+1)+", "end of input"),
    ("*1/(s+1)", "unexpected"),
    ("1//(s+1)", "unexpected"),
    ("(1/(s+1)", "unbalanced"),
    ("1/(s+1))", "unbalanced"),
    ("()", "unexpected"),
    ("1/0", "division by zero"),
    ("1/(s-s)", "division by zero"),
    ("1/(0*exp(-s))", "division by zero"),
    ("0^-1", "division by zero"),
    ("0", "zero"),
    ("s-s", "zero"),
    ("exp(-s)/(s+1) - exp(-s)/(s+1)", "zero"),
    ("exp(2*s)/(s+1)", r"exp\(\) must be of the form exp\(-L\*s\) with L >= 0"),
    ("exp(-s^2)", r"exp\(\) must be of the form"),
    ("exp(-s-1)", r"exp\(\) must be of the form"),
    ("exp(-1)/(s+1)", r"exp\(\) must be of the form"),
    ("exp(-1/s)/(s+1)", r"exp\(\) must be of the form"),
    ("exp(-s*exp(-s))/(s+1)", r"exp\(\) must be of the form"),
    ("exp/(s+1)", "expected '\\('"),
    ("exp()", "unexpected"),
    ("exp(-s, 2)", "','"),
    ("1/exp(-s)", "negative delay: the plant would anticipate its input"),
    ("exp(-s)^-1/(s+1)", "negative delay"),
    ("exp(-s)/(s+1) + 1/(s+2)", "sums of terms with different delays are not a rational function times one delay"),
    ("1 + exp(-s)", "different delays"),
    ("s^2", "improper"),
    ("(s+1)/1", "improper"),
    ("1/s^-1", "improper"),
    ("(s+1)^100", "too large"),
    ("1/s^21", "too large"),
    ("((s+1)^20)^20/(s+1)", "max_degree"),
    ("1/(s+1)^31", "too large|max_degree"),
    ("1/((s+1)^20*(s+2)^20)", "max_degree"),
    ("1e999/(s+1)", "not finite"),
    ("1/(1e200*s^2+1e200*s+1)^2", "not finite"),
    ("exp(-1e308*s)^20/s", "not finite"),
    ("1/s^0.5", "not an integer"),
    ("1/s^1.0", "not an integer"),
    ("1/s^s", "integer literal"),
    ("1/s^(1+1)", "unexpected|integer"),
    ("1/s^2^3", "ambiguous"),
    ("1/s^", "exponent"),
    ("0^0", "undefined"),
    ("2s/(s+1)^2", r"write 2\*s"),
    ("exp(-2s)/(s+1)", r"write 2\*s"),
    ("1/(s+1)(s+2)", "implicit multiplication"),
    ("2exp(-s)/(s+1)", "implicit multiplication"),
    ("1/(s s)", "implicit multiplication"),
    ("1.2.3/(s+1)", "implicit multiplication"),
    ("1/(S+1)", "'S'"),
    ("1/(s+1) * e", "'e'"),
    ("1 ^/ s", "integer literal"),
    ("1/(s+1) * * 2", "unexpected"),
    ("(" * 500 + "s" + ")" * 500, "nested too deeply"),
    ("(" * 101 + "1" + ")" * 101 + "/s", "nested too deeply"),
    ("1/(s+1)" + " " * 5000, "too long"),
    ("+".join(["1/(s+1)"] * 400), "too long"),
    ("1/(s+1)\x00", "unexpected character"),
    ("1/(s+1)\u00b2", "unexpected character"),
    ("1/(s+\u0663)", "unexpected character"),  # a non-ASCII digit
]


@pytest.mark.parametrize("text, match", BAD)
def test_bad_strings_raise_value_error(text, match):
    with pytest.raises(ValueError, match=match):
        parse_plant(text)


def test_long_sign_runs_do_not_recurse():
    assert parse_plant("-" * 1999 + "1") == DelayedTF([-1], [1])
    assert parse_plant("+-" * 998 + "1/s") == DelayedTF([1], [1, 0])  # 998 minus signs


def test_error_message_names_token_and_position():
    with pytest.raises(ValueError) as exc:
        parse_plant("1/(x+1)")
    msg = str(exc.value)
    assert "'x'" in msg and "position 3" in msg
    assert "only numbers, s, + - * / ^ ( ) and exp(-L*s) are allowed" in msg


def test_huge_expressions_are_fast():
    texts = [
        "((s+1)^20)^20/(s+1)",
        "(((s+1)^20)^20)^20",
        "*".join(["(s+1)"] * 300),
        "+".join(["1/(s+%d)" % k for k in range(1, 200)]),
        "1/(" + "+".join(["s^20"] * 190) + ")",
        "(" * 100 + "1/(s+1)" + ")" * 100,
        "-" * 1990 + "1",
        "exp(-s)^20^20",
        "*".join(["(s+1)/(s+1)"] * 200),
        "(" + "*".join(f"(s+{k})" for k in range(1, 16)) + ")/(" + "*".join(f"(s+{k})" for k in range(1, 17)) + ")",
        "(" + "*".join(f"(s^2+{k}*s+{k})" for k in range(1, 16)) + ")/(" + "*".join(f"(s^2+{k}*s+{k})" for k in range(1, 16)) + ")",
    ]
    for text in texts:
        _, elapsed = timed_parse(text[:2000])
        assert elapsed < 0.5, text[:40]


# --------------------------------------------------------------- properties
coef = st.one_of(st.just(0.0), st.floats(min_value=1e-3, max_value=10), st.floats(min_value=-10, max_value=-1e-3))
lead_coef = st.one_of(st.floats(min_value=0.05, max_value=10), st.floats(min_value=-10, max_value=-0.05))
delay = st.integers(min_value=0, max_value=10_000).map(lambda k: k / 1000)


@st.composite
def proper_plants(draw):
    nd = draw(st.integers(min_value=0, max_value=4))
    nn = draw(st.integers(min_value=0, max_value=nd))
    den = [draw(lead_coef)] + [draw(coef) for _ in range(nd)]
    num = [draw(coef) for _ in range(nn + 1)]
    assume(any(c != 0 for c in num))
    return DelayedTF(num, den, draw(delay))


@settings(max_examples=200, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(proper_plants())
def test_round_trip_str(P):
    Q = parse_plant(str(P))
    assert_same_response(P, Q, rtol=1e-8)


positive = st.integers(min_value=1, max_value=100_000).map(lambda k: k / 1000)  # 0.001 .. 100
gain = st.one_of(positive, positive.map(lambda x: -x))


@st.composite
def factored(draw):
    """A factored plant string and the DelayedTF it denotes."""
    K = draw(gain)
    L = draw(delay)
    poles = draw(st.lists(positive, min_size=1, max_size=4))
    zeros = draw(st.lists(positive, min_size=0, max_size=len(poles)))
    integrator = draw(st.booleans())
    den_factors = [f"({a}*s+1)" for a in poles] + (["s"] if integrator else [])
    num_factors = [f"({b}*s+1)" for b in zeros]
    den = "*".join(den_factors)
    exp_form = draw(st.sampled_from(["exp(-{L}*s)", "exp(-s*{L})", "exp(-({L}*s))", "exp( - {L} * s )"]))
    expo = exp_form.format(L=L)
    layout = draw(st.integers(min_value=0, max_value=2))
    numtxt = "*".join([str(K)] + num_factors)
    if layout == 0:
        text = f"{numtxt}*{expo}/({den})"
    elif layout == 1:
        text = f"{expo}*{numtxt}/({den})"
    else:
        text = f"({numtxt})/({den})*{expo}"
    num_poly = np.array([K])
    for b in zeros:
        num_poly = np.polymul(num_poly, [b, 1.0])
    den_poly = np.array([1.0])
    for a in poles:
        den_poly = np.polymul(den_poly, [a, 1.0])
    if integrator:
        den_poly = np.polymul(den_poly, [1.0, 0.0])
    return text, DelayedTF(num_poly, den_poly, L)


@settings(max_examples=200, deadline=None, database=None)
@given(factored())
def test_factored_strings(case):
    text, expected = case
    P = parse_plant(text)
    assert P.delay == pytest.approx(expected.delay, rel=1e-12, abs=1e-15)
    assert_same_response(expected, P, rtol=1e-8)


ALPHABET = "s s s exp() ()+-*/^**.0123456789eE sinxyz_[],=' \"\t\n{}!@#$%&|<>~`?:;\\"


def timed_parse(text):
    """parse_plant(text) -> (DelayedTF or None for ValueError, seconds).

    A slow call is timed again (up to 3 times, keeping the fastest) so that a
    scheduler hiccup on a loaded CI machine does not fail the timing checks;
    any exception other than ValueError propagates and fails the test.
    """
    best, result = np.inf, None
    for _ in range(3):
        t0 = time.perf_counter()
        try:
            result = parse_plant(text)
        except ValueError:
            result = None
        best = min(best, time.perf_counter() - t0)
        if best < 0.05:
            break
    return result, best


@settings(max_examples=500, deadline=None, database=None)
@given(st.text(alphabet=ALPHABET, max_size=60))
def test_arbitrary_text_returns_or_raises_value_error(text):
    result, elapsed = timed_parse(text)
    assert elapsed < 0.5
    if result is not None:
        assert isinstance(result, DelayedTF)
        assert result.delay >= 0
        assert result.num.size <= result.den.size
        assert np.all(np.isfinite(result.num)) and np.all(np.isfinite(result.den))


GRAMMAR_TOKENS = ["s", "exp(", "(", ")", "+", "-", "*", "/", "^", "**", "1", "2", "0.5", "1e3", "3", " "]


@settings(max_examples=500, deadline=None, database=None)
@given(st.lists(st.sampled_from(GRAMMAR_TOKENS), max_size=40))
def test_token_soup_returns_or_raises_value_error(tokens):
    text = "".join(tokens)
    result, elapsed = timed_parse(text)
    assert elapsed < 0.5
    if result is None:
        return
    assert isinstance(result, DelayedTF)
    # whatever parsed must print and parse back to the same plant
    again = parse_plant(str(result))
    assert_same_response(result, again, rtol=1e-8)


def test_repeated_common_factors_are_cancelled():
    assert parse_plant("(s+1)^2/((s+1)^2*(s+2))") == parse_plant("1/(s+2)")
    assert parse_plant("(s-1)^2/((s-1)^2*(s+2))") == parse_plant("1/(s+2)")   # no hidden unstable pole left
    assert parse_plant("(s+1)^4/(s+1)^5") == parse_plant("1/(s+1)")
    assert dt.fsp_tuning("(s+1)^2*exp(-2*s)/((s+1)^2*(3*s+1))", 2.0).model.T == pytest.approx(3.0)
