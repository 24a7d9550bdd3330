"""The one NAME=VALUE parser of --set and --param, and the number lists."""

import pytest

from bedscan.cli._common import parse_numbers, parse_params, parse_set, parse_value
from compare import BedscanError


@pytest.mark.parametrize("text, value", [
    ("3", 3), ("-5", -5), ("0.25", 0.25), ("1e3", 1000.0), ("true", True), ("false", False),
    ("True", "True"), ('"digipac"', "digipac"), ("digipac", "digipac"), (" x ", "x"),
    ("[1, 2]", [1, 2]), ("{a = 1}", {"a": 1}),
])
def test_values_are_toml_literals_or_text(text, value):
    got = parse_value(text)
    assert got == value and type(got) is type(value)


def test_set_and_param_read_a_value_alike():
    for text in ("True", "true", "3", '"x"', "x"):
        (_, set_value), = parse_set([f"a.b={text}"])
        assert parse_params([f"a.b={text}"]) == {"a.b": [set_value]}


def test_param_lists():
    assert parse_params(["pour.batch_size=10,-5", "motion.rebound_probability=0.2, 0.3,"]) == {
        "pour.batch_size": [10, -5], "motion.rebound_probability": [0.2, 0.3]}
    assert parse_params(["run.algorithm=digipac,digicgp"]) == {"run.algorithm": ["digipac", "digicgp"]}
    assert parse_params(["tubes=[1, 2],[3]"]) == {"tubes": [[1, 2], [3]]}


@pytest.mark.parametrize("call, item, message", [
    (parse_set, "novalue", "--set 'novalue': expected NAME=VALUE"),
    (parse_set, "=3", "--set '=3': expected NAME=VALUE"),
    (parse_params, "a.b", "--param 'a.b': expected NAME=V1,V2,..."),
])
def test_malformed_items_name_the_option(call, item, message):
    with pytest.raises(BedscanError) as err:
        call([item])
    assert str(err.value) == message


def test_param_given_twice_and_numbers():
    with pytest.raises(BedscanError, match="--param a: given twice"):
        parse_params(["a=1", "a=2"])
    assert parse_numbers("8, 12,16", "--resolutions") == [8.0, 12.0, 16.0]
    with pytest.raises(BedscanError, match="--resolutions '8,x': expected comma-separated numbers"):
        parse_numbers("8,x", "--resolutions")
