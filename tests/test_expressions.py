"""The one expression language of scale factors (uqbrake/inputs/expressions.py), in specs and on the CLI."""

import math

import pytest

from uqbrake.inputs.expressions import (
    CONSTANTS,
    FUNCTIONS,
    MAX_LENGTH,
    constant_value,
    evaluate_expression,
    expression_names,
    parse_expression,
)

VALUES = {"W": 3.0, "Wref": 1.5}


@pytest.mark.parametrize(
    "text, value",
    [
        ("2", 2.0),
        ("0.5", 0.5),
        ("-3e2", -300.0),
        ("pi", math.pi),
        ("e", math.e),
        ("W", 3.0),
        ("W + Wref", 4.5),
        ("W - Wref", 1.5),
        ("W * Wref", 4.5),
        ("W / Wref", 2.0),
        ("W ** 2", 9.0),
        ("2 ** 3 ** 2", 512.0),  # right-associative
        ("-W", -3.0),
        ("+W", 3.0),
        ("-(W - 2*Wref) + 1", 1.0),
        ("(2*pi)**2", (2 * math.pi) ** 2),
        ("1/(2*pi)", 1 / (2 * math.pi)),
        ("sqrt(W * 3)", 3.0),
        ("exp(0)", 1.0),
        ("log(e)", 1.0),
        ("sin(pi/2)", 1.0),
        ("cos(0)", 1.0),
        ("(W / Wref)**2 - sqrt(4) + -1", 4.0 - 2.0 - 1.0),
    ],
)
def test_each_allowed_construct(text, value):
    assert evaluate_expression(parse_expression(text), VALUES) == value


def test_values_are_the_float_arithmetic_of_python():
    # the same bits as the Python expression in floats (what both former evaluators computed)
    W, Wref, f = 2 * math.pi, 1.0, 0.9
    for text, ref in [("(W / Wref)**2", (W / Wref) ** 2), ("Wref / W", Wref / W), ("f*(W/Wref)**2 - 1/(W + 1)",
                      f * (W / Wref) ** 2 - 1 / (W + 1)), ("-2**-1*f", -2.0 ** -1.0 * f),
                      ("sqrt(W)*exp(-f)", math.sqrt(W) * math.exp(-f))]:
        got = evaluate_expression(text, {"W": W, "Wref": Wref, "f": f})
        assert got.hex() == float(ref).hex(), text


def test_declared_names_shadow_the_constants():
    assert evaluate_expression("e * pi", {"e": 2.0}) == 2.0 * math.pi
    assert expression_names(parse_expression("sqrt(W) * pi + e")) == {"W", "pi", "e"}


@pytest.mark.parametrize(
    "text, words",
    [
        ("open('x')", ["open('x')", "Call"]),
        ("__import__('os')", ["Call"]),
        ("W.real", ["W.real", "Attribute"]),
        ("pi.real", ["Attribute"]),
        ("x[1]", ["x[1]", "Subscript"]),
        ("[1, 2]", ["List"]),
        ("lambda: 1", ["Lambda"]),
        ("W if W else 1", ["IfExp"]),
        ("W > 1", ["Compare"]),
        ("'a'", ["str constant"]),
        ("True", ["bool constant"]),
        ("1j", ["complex constant"]),
        ("W // 2", ["operator //"]),
        ("W % 2", ["operator %"]),
        ("sqrt(1, 2)", ["sqrt with 2 arguments"]),
        ("sqrt(x=1)", ["sqrt with 1 arguments"]),
        ("tan(1)", ["Call", "sqrt, exp, log, sin, cos"]),
        ("(lambda: 1)()", ["Call"]),
        ("1,2", ["Tuple"]),
        ("W = 1", ["not valid arithmetic"]),
        ("", ["non-empty"]),
    ],
)
def test_refused_constructs_name_what_was_found_and_what_is_allowed(text, words):
    with pytest.raises(ValueError) as info:
        parse_expression(text)
    msg = str(info.value)
    for w in words:
        assert w in msg, (w, msg)
    if text:
        assert "allowed: numbers, the constants pi and e" in msg and "sqrt, exp, log, sin, cos" in msg


def test_too_long_or_too_deep_is_refused():
    with pytest.raises(ValueError, match=f"at most {MAX_LENGTH}"):
        parse_expression("1+" * MAX_LENGTH + "1")
    with pytest.raises(ValueError, match="nested too deeply|not valid arithmetic"):
        parse_expression("(" * 300 + "1" + ")" * 300)


@pytest.mark.parametrize("text", ["1/0", "10**10**10", "(-1)**0.5", "sqrt(-1)", "log(0)", "exp(1000)", "1e308*10"])
def test_values_that_cannot_be_given_are_errors(text):
    with pytest.raises(ValueError, match="cannot be evaluated|finite"):
        constant_value(text)


def test_names_not_declared():
    with pytest.raises(KeyError, match="'g'"):
        evaluate_expression("g * 2", VALUES)
    with pytest.raises(ValueError, match=r"uses the name\(s\) \['W'\]; a constant expression takes no input names"):
        constant_value("2*W")


def test_constant_value_is_what_the_cli_scale_was():
    # the scales of the TU Berlin brake in the README
    assert constant_value("(2*pi)**2") == (2 * math.pi) ** 2
    assert constant_value("1/(2*pi)") == 1 / (2 * math.pi)
    assert constant_value("2*pi") == 2 * math.pi


def test_tables_are_read_only():
    with pytest.raises(TypeError):
        FUNCTIONS["eval"] = eval
    with pytest.raises(TypeError):
        CONSTANTS["tau"] = 2 * math.pi
