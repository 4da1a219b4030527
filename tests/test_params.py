"""Experiment parameters: parsing, validation, precedence."""

import contextlib
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dockfit.errors import InputError, ParameterError
from dockfit.params import PARAM_KEYS, Params, load_params_toml, parse_params_mapping


def write(tmp_path, text, name="p.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_load_valid(tmp_path):
    p = load_params_toml(write(tmp_path, "m_c = 23\nm_t = 15.1\np = 0.002\n"))
    assert p.m_c == 23.0 and p.m_t == 15.1 and p.p == 0.002 and p.k_c is None


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("m_cc = 23\n", "unknown key"),
        ("m_c = 'heavy'\n", "not a number"),
        ("m_c = true\n", "not a boolean"),
        ("m_c = 0\n", "must be positive"),
        ("m_t = -15\n", "must be positive"),
        ("p = -0.001\n", "must not be negative"),
        ("m_c = [1, 2]\n", "must be a number"),
        ("m_c = 23\nm_c = 24\n", "not valid TOML"),
        ("m_c = \n", "not valid TOML"),
        ("b_i_frac = 95\n", "fraction"),
        ("m_c = nan\n", "finite"),
        ("b_i = 10\nb_i_frac = 0.05\n", "not both"),
    ],
)
def test_bad_files(tmp_path, text, fragment):
    with pytest.raises(ParameterError, match=fragment):
        load_params_toml(write(tmp_path, text))


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_params_toml(tmp_path / "nope.toml")
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ParameterError, match="UTF-8"):
        load_params_toml(f)
    with pytest.raises(InputError, match="folder"):
        load_params_toml(tmp_path)


def test_decimal_strings_from_metadata():
    p, _ = parse_params_mapping({"m_c": "23.0", "k_cp": " 130 "}, "metadata")
    assert p.m_c == 23.0 and p.k_cp == 130.0
    with pytest.raises(ParameterError, match="metadata"):
        parse_params_mapping({"m_c": "23 kg"}, "metadata")


def test_precedence_and_require():
    base = Params(m_c=23.0, m_t=15.1)
    merged = base.merged({"m_c": 19.2, "m_t": None})
    assert merged.m_c == 19.2 and merged.m_t == 15.1
    with pytest.raises(ParameterError, match="--m-pt"):
        merged.require("m_pt", what="the simulation")
    with pytest.raises(ParameterError, match="unknown"):
        base.merged({"mass": 1.0})


@given(st.dictionaries(st.sampled_from(PARAM_KEYS), st.floats(allow_nan=True, allow_infinity=True)))
def test_property_parse_never_escapes(mapping):
    """Any mapping of known keys either parses to finite valid values or raises ParameterError."""
    try:
        p, _ = parse_params_mapping(mapping, "x")
    except ParameterError:
        return
    for v in p.known().values():
        assert math.isfinite(v)


@given(st.text(max_size=200))
def test_property_toml_text_never_escapes(tmp_path_factory, text):
    f = tmp_path_factory.mktemp("t") / "p.toml"
    f.write_text(text, encoding="utf-8")
    with contextlib.suppress(ParameterError, InputError):
        load_params_toml(f)


def test_b_i_and_b_i_frac_later_source_wins():
    base = Params(b_i_frac=0.05)
    assert base.merged({"b_i": 12.0}).b_i_frac is None
    assert Params(b_i=12.0).merged({"b_i_frac": 0.02}).b_i is None


def test_p_eq13_is_a_length_and_falls_back_to_p() -> None:
    assert Params(p=0.001).eq13_pretension == 0.001
    assert Params(p=0.001, p_eq13=0.002).eq13_pretension == 0.002
    assert Params().eq13_pretension is None
    prm, _ = parse_params_mapping({"p": "0.0008", "p_eq13": 0.002}, "x.toml")
    assert prm.p_eq13 == 0.002
    with pytest.raises(ParameterError, match="p_eq13"):
        parse_params_mapping({"p_eq13": -0.001}, "x.toml")
