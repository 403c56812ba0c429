"""Safe expressions: arithmetic works, nothing else is executed."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bangbang import InputError, parse_expression

NAMES = ["k", "m1", "m2"]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("-k/m1", -2.0),
        ("k/m2 + 1", 1.5),
        ("2**3 - (k*m1)", 6.0),
        ("sqrt(k) * cos(0)", math.sqrt(2)),
        ("exp(log(m2)) + pi - pi", 4.0),
        ("+k", 2.0),
        (3, 3.0),
        (0.25, 0.25),
    ],
)
def test_arithmetic(text, expected):
    assert parse_expression(text, NAMES).evaluate({"k": 2.0, "m1": 1.0, "m2": 4.0}) == (
        pytest.approx(expected)
    )


INJECTIONS = [
    ("__import__('os').system('echo hacked')", "only the functions"),
    ("k.__class__", "attribute access"),
    ("(lambda: 1)()", "only the functions"),
    ("lambda x: x", "lambda"),
    ("[c for c in ()]", "comprehensions"),
    ("k[0]", "subscripts"),
    ("open('/etc/passwd')", "only the functions"),
    ("sin(k, m1)", "exactly one argument"),
    ("sin(x=k)", "exactly one argument"),
    ("'abc'", "only numbers"),
    ("k if m1 else m2", "conditional"),
    ("k < m1", "comparisons"),
    ("k and m1", "boolean"),
    ("(y := 3)", "assignment"),
    ("k // m1", "operator FloorDiv"),
    ("k % m1", "operator Mod"),
    ("1j", "only numbers"),
    ("True", "only numbers"),
]


@pytest.mark.parametrize(("text", "match"), INJECTIONS, ids=[t for t, _ in INJECTIONS])
def test_everything_else_is_rejected(text, match):
    with pytest.raises(InputError, match=match):
        parse_expression(text, NAMES, where="A[0][1]")


@pytest.mark.parametrize(
    ("text", "match"),
    [("k +", "syntax error"), ("q * k", "unknown name `q`"), ("", "empty"), ("x" * 3000, "longer")],
)
def test_malformed(text, match):
    with pytest.raises(InputError, match=match):
        parse_expression(text, NAMES)


def test_evaluation_errors_are_input_errors():
    with pytest.raises(InputError, match="cannot be evaluated"):
        parse_expression("1/(k - 2)", NAMES).evaluate({"k": 2.0})
    with pytest.raises(InputError, match="cannot be evaluated"):
        parse_expression("10.0**10**10", NAMES).evaluate({})


def test_free_names_are_recorded():
    assert parse_expression("sin(k) * m1 + pi", NAMES).names == {"k", "m1"}


@given(st.floats(0.1, 10), st.floats(0.1, 10))
def test_sympy_form_agrees_with_numeric_evaluation(k, m1):
    import sympy

    expr = parse_expression("-k/m1 + sqrt(k)*exp(-m1) - 2**m1", NAMES)
    symbols = {name: sympy.Symbol(name) for name in NAMES}
    value = float(expr.to_sympy(symbols).subs({symbols["k"]: k, symbols["m1"]: m1}))
    assert value == pytest.approx(expr.evaluate({"k": k, "m1": m1}), rel=1e-12)


def test_a_bare_name_or_number_is_checked_like_any_expression():
    with pytest.raises(InputError, match="evaluates to inf"):
        parse_expression("k", NAMES).evaluate({"k": float("inf")})
    assert parse_expression("k", NAMES).evaluate({"k": 2}) == 2.0
    assert parse_expression("2.5", NAMES).evaluate({}) == 2.5
    with pytest.raises(InputError, match="beyond the range of floating point"):
        parse_expression("k", NAMES).evaluate({"k": 10**400})  # an int too large for a float
