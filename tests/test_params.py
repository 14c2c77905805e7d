"""Parameters: presets, errata fields, validation, replace, TOML round trip."""
from __future__ import annotations

import dataclasses
import math
from decimal import Decimal
from fractions import Fraction

import os
from pathlib import Path

import numpy as np
import pytest

import workbench as wb
from workbench.params import PARAM_ORDER, ParameterError, ServoParams


def test_presets_differ_exactly_in_the_errata_fields():
    diff = ServoParams.consistent().differences(ServoParams.paper())
    assert set(diff) == set(wb.ERRATA_FIELDS)


@pytest.mark.parametrize("name", ["Fdf", "beta", "Fsfmax"])
def test_table2_friction_is_printed_value_times_ten(name):
    # erratum rows of docs/model.md: the consistent friction values are the printed ones x10
    assert getattr(ServoParams.consistent(), name) == pytest.approx(
        10 * getattr(ServoParams.paper(), name), rel=1e-12)


def test_gas_constant_erratum():
    # The printed 8.31432e3 N m/(kg K) is the universal constant per kmol. Per kg of dry air
    # (M = 28.9647 kg/kmol) it is 287.05; the rounder 28.97 gives 287.00, within 0.02 %.
    assert ServoParams.paper().R == 8.31432e3
    assert ServoParams.consistent().R == pytest.approx(8314.32 / 28.9647, abs=0.01)
    assert ServoParams.consistent().R == pytest.approx(8314.32 / 28.97, rel=2e-4)


def test_every_field_documents_unit_and_source():
    doc = ServoParams.__doc__
    for f in dataclasses.fields(ServoParams):
        md = ServoParams.describe(f.name)
        assert md["unit"] and md["source"], f.name
        assert f.name in doc, f"{f.name} missing from the docstring"


def test_replace_makes_a_new_object_and_nothing_mutates():
    p = ServoParams.consistent()
    q = p.replace(mass=0.8)
    assert q.mass == 0.8 and p.mass == 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.mass = 1.0  # type: ignore[misc]


def test_replace_unknown_name_is_a_type_error():
    with pytest.raises(TypeError, match="unknown parameter name.*masss"):
        ServoParams.consistent().replace(masss=1.0)


def test_vector_follows_param_order():
    p = ServoParams.consistent()
    v = p.vector()
    assert v.dtype == np.float64 and v.shape == (len(PARAM_ORDER),)
    assert v[PARAM_ORDER.index("mass")] == p.mass


BAD = [
    (dict(A=0.0), r"A must be > 0 m\^2, got 0.0"),
    (dict(A=-1e-4), r"A must be > 0 m\^2, got -0.0001"),
    (dict(mass=0.0), r"mass must be > 0 kg, got 0.0"),
    (dict(mass=-1.0), r"mass must be > 0 kg, got -1.0"),
    (dict(Va0=0.0), r"Va0 must be > 0 m\^3"),
    (dict(Vb0=-1e-6), r"Vb0 must be > 0 m\^3"),
    (dict(gap=0.0), r"gap must be > 0 m"),
    (dict(gap=-1e-6), r"gap must be > 0 m"),
    (dict(Ps=101325.0), r"Ps must be above the atmosphere"),
    (dict(Ps=9e4), r"Ps must be above the atmosphere"),
    (dict(x_max=2e-3), r"x_max must be < L0"),
    (dict(x_max=3e-3), r"x_max must be < L0"),
    (dict(C=0.0), r"C must be > 0"),
    (dict(C=1.2), r"C must be <= 1"),
    (dict(C=-0.5), r"C must be > 0"),
    (dict(mass=math.nan), r"mass must be finite, got nan"),
    (dict(A=math.inf), r"A must be finite, got inf"),
    (dict(Pe=-math.inf), r"Pe must be finite"),
    (dict(kappa=1.0), r"kappa must be >= 1.01"),
    (dict(kappa=1.0 + 2.2e-16), r"kappa must be >= 1.01"),
    (dict(Dv=0.0), r"Dv must be > 0 m/s"),
    (dict(Fdf=40.0), r"Fdf must be <= Fsfmax"),
    (dict(Fsfmax=-1.0), r"Fsfmax must be >= 0 N"),
    (dict(T=0.0), r"T must be > 0 K"),
    (dict(mu=-1e-5), r"mu must be > 0 Pa s"),
    (dict(stroke=0.0), r"stroke must be > 0 m"),
    (dict(d_s=5e-6), r"gap must be < d_s"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("changes,match", BAD, ids=[next(iter(c)) + "=" + str(next(iter(c.values())))
                                                   for c, _ in BAD])
def test_bad_values_are_value_errors_naming_field_and_value(changes, match):
    with pytest.raises(ParameterError, match=match):
        ServoParams.consistent().replace(**changes)
    assert issubclass(ParameterError, ValueError)


@pytest.mark.bad_input
@pytest.mark.parametrize("value", ["293", None, True, [1.0], 1 + 2j, np.bool_(True), b"293",
                                   np.str_("293"), np.complex64(1), np.array([293.0]),
                                   np.array(293.0), {"T": 293.0}, Decimal("293")],
                         ids=lambda v: f"{type(v).__name__}")
def test_wrong_types_are_type_errors(value):
    with pytest.raises(TypeError, match=r"T must be a real number \[K\], got "):
        ServoParams(T=value)


@pytest.mark.parametrize("value,stored", [(np.float32(0.5), 0.5), (np.float64(0.5), 0.5),
                                          (np.int64(2), 2.0), (np.int32(1), 1.0),
                                          (np.uint8(3), 3.0), (np.float16(0.25), 0.25),
                                          (Fraction(1, 2), 0.5), (1, 1.0)],
                         ids=lambda v: type(v).__name__)
def test_numpy_scalars_are_numbers_stored_as_python_floats(value, stored):
    p = ServoParams(mass=value)
    assert p.mass == stored and type(p.mass) is float
    q = ServoParams.consistent().replace(mass=value)
    assert q == p and type(q.mass) is float
    assert ServoParams(mass=np.float32(0.1)).mass == float(np.float32(0.1))


@pytest.mark.bad_input
def test_huge_int_is_out_of_range_not_an_overflow():
    with pytest.raises(ParameterError, match="mass must be finite"):
        ServoParams(mass=10 ** 400)


def test_unknown_keyword_in_constructor_is_a_type_error():
    with pytest.raises(TypeError):
        ServoParams(masss=1.0)  # type: ignore[call-arg]


@pytest.mark.parametrize("name", ["consistent", "paper"])
def test_toml_round_trip(tmp_path, name):
    p = ServoParams.preset(name).replace(mass=0.731, C=0.6125)
    path = tmp_path / "p.toml"
    p.save(path)
    q = ServoParams.load(path)
    assert q == p
    assert "[friction]" in path.read_text() and "[kg]" in path.read_text()


def test_partial_toml_takes_the_rest_from_the_named_preset():
    q = ServoParams.from_toml('preset = "paper"\n[cylinder]\nmass = 1.5\n')
    assert q == ServoParams.paper().replace(mass=1.5)


@pytest.mark.bad_input
@pytest.mark.parametrize("text,exc,match", [
    ("mass = ", ParameterError, "invalid TOML"),
    ("[cylinder]\nmass = -2.0\n", ParameterError, "mass must be > 0 kg, got -2.0"),
    ("[cylinder]\nmasss = 2.0\n", TypeError, "unknown parameter name"),
    ('mass = "heavy"\n', TypeError, "mass must be a real number"),
    ('preset = "nope"\n', ParameterError, "preset must be one of"),
])
def test_bad_toml(text, exc, match):
    with pytest.raises(exc, match=match):
        ServoParams.from_toml(text)


def test_load_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        ServoParams.load(tmp_path / "missing.toml")


def test_save_does_not_leave_partial_files(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("old")
    ServoParams.consistent().save(path)
    assert [f.name for f in tmp_path.iterdir()] == ["p.toml"]


def test_coerce():
    assert ServoParams.coerce(None) == ServoParams.consistent()
    p = ServoParams.paper()
    assert ServoParams.coerce(p) is p
    with pytest.raises(TypeError, match="params must be a ServoParams, got dict"):
        ServoParams.coerce({"mass": 1.0})


# ------------------------------------------------------------------ TOML layout
LAYOUT = [
    # a field in another group's table: the message names the table and the right one
    ("[gas]\nmass = 0.8\n", ParameterError, r"^\[gas\] mass: mass belongs in table \[cylinder\]$"),
    ("[valve]\nPs = 7e5\n", ParameterError, r"\[valve\] Ps: Ps belongs in table \[gas\]"),
    ("[friction]\nC = 0.5\n", ParameterError, r"\[friction\] C: C belongs in table \[valve\]"),
    ("[cylinder]\nFdf = 1.0\n", ParameterError, r"Fdf belongs in table \[friction\]"),
    # a field in two tables, or at the top level and in its table: not "the last wins"
    ("[cylinder]\nmass = 1.0\n[friction]\nmass = 2.0\n", ParameterError,
     r"\[friction\] mass: mass belongs in table \[cylinder\]"),
    ("mass = 1.0\n[cylinder]\nmass = 2.0\n", ParameterError,
     r"mass is given twice: at the top level and in \[cylinder\] \(give it once"),
    ("C = 0.5\n[valve]\nC = 0.6\n", ParameterError, "C is given twice"),
    # misspelt or unknown tables
    ("[cylindre]\nmass = 1.0\n", ParameterError,
     r"unknown table \[cylindre\] \(did you mean 'cylinder'\?\): the tables are \[gas\], "
     r"\[valve\], \[cylinder\], \[friction\]"),
    ("[Gas]\nR = 287.0\n", ParameterError, r"unknown table \[Gas\] \(did you mean 'gas'\?\)"),
    ("[params]\nmass = 1.0\n", ParameterError, r"unknown table \[params\]"),
    ("[cylinder.extra]\nx = 1\n", ParameterError, r"unknown table \[cylinder.extra\]"),
    ("[[cylinder]]\nmass = 1.0\n", ParameterError, "cylinder must be a table"),
    # a value where a table belongs, a table where a value belongs
    ("cylinder = 3\n", ParameterError, r"cylinder must be a table \(\[cylinder\] with its "
                                        r"fields\), got int 3"),
    ('gas = "air"\n', ParameterError, "gas must be a table"),
    ("[cylinder]\nmass = {value = 1.0}\n", TypeError,
     r"\[cylinder\] mass must be a real number \[kg\], got a table"),
    ("[cylinder]\ngas = 1.0\n", ParameterError,
     r"\[cylinder\] gas: \[gas\] is a table of its own, not part of \[cylinder\]"),
    ("[cylinder]\nstroke = [0.2]\n", TypeError, r"\[cylinder\] stroke must be a real number "
                                                  r"\[m\], got an array"),
    ("mass = {a = 1}\n", TypeError, "mass must be a real number"),
    ('[cylinder]\npreset = "paper"\n', ParameterError,
     r"\[cylinder\] preset: preset goes at the top level"),
    # unknown names (TypeError, as for replace()), with a suggestion
    ("[cylinder]\nmasss = 1.0\n", TypeError,
     r"unknown parameter name 'masss' in table \[cylinder\] \(did you mean 'mass'\?\)"),
    ("foo = 1.0\n", TypeError, "unknown parameter name 'foo'"),
    # values
    ("[cylinder]\nmass = true\n", TypeError, r"\[cylinder\] mass must be a real number \[kg\], "
                                              r"got bool True"),
    ("[cylinder]\nmass = 1979-05-27\n", TypeError, "mass must be a real number"),
    ("[cylinder]\nmass = nan\n", ParameterError, r"\[cylinder\] mass must be finite"),
    ("[cylinder]\nmass = -inf\n", ParameterError, "mass must be finite"),
    ("[cylinder]\nmass = 0\n", ParameterError, r"\[cylinder\] mass must be > 0 kg, got 0.0"),
    ("[valve]\nC = 1.5\n", ParameterError, r"\[valve\] C must be <= 1, got 1.5"),
    ("[gas]\nPs = 9e4\n", ParameterError, "Ps must be above the atmosphere"),
    ("preset = 3\n", ParameterError, r"preset must be one of \['consistent', 'paper'\], got int 3"),
    ('preset = "Paper"\n', ParameterError, "preset must be one of"),
    ("mass = 1.0\nmass = 2.0\n", ParameterError, "invalid TOML"),
    ("[cylinder]\nmass = 1.0\n[cylinder]\nA = 1e-4\n", ParameterError, "invalid TOML"),
]


@pytest.mark.bad_input
@pytest.mark.parametrize("text,exc,match", LAYOUT, ids=[t.replace("\n", "|")[:40] for t, _, _ in LAYOUT])
def test_toml_layout_errors_name_the_table_and_field(text, exc, match):
    with pytest.raises(exc, match=match) as info:
        ServoParams.from_toml(text)
    assert "\n" not in str(info.value)


def test_toml_fields_in_their_tables_and_at_the_top_level():
    p = ServoParams.from_toml("mass = 0.8\n[gas]\nPs = 7e5\n[valve]\nC = 0.5\n")
    assert (p.mass, p.Ps, p.C) == (0.8, 7e5, 0.5)
    assert ServoParams.from_toml("") == ServoParams.consistent()
    assert ServoParams.from_toml(ServoParams.paper().to_toml()) == ServoParams.paper()


@pytest.mark.bad_input
@pytest.mark.parametrize("text,exc,match", [
    (None, TypeError, r"text must be TOML text \(str, or UTF-8 bytes\), got None"),
    (3, TypeError, "text must be TOML text .* got int 3"),
    (Path("p.toml"), TypeError, "text must be TOML text .* got PosixPath|got WindowsPath"),
    (["mass = 1"], TypeError, "text must be TOML text"),
    (b"\xff\xfe[cylinder]", ParameterError, r"TOML bytes are not UTF-8 text \(invalid start byte "
                                          r"at byte 0\)"),
])
def test_from_toml_argument_types(text, exc, match):
    with pytest.raises(exc, match=match):
        ServoParams.from_toml(text)


def test_from_toml_bytes_are_utf8():
    assert ServoParams.from_toml(b"[cylinder]\nmass = 0.7\n").mass == 0.7
    assert ServoParams.from_toml(bytearray(b"mass = 0.7")).mass == 0.7


@pytest.mark.bad_input
def test_from_toml_base_type_and_conflict():
    with pytest.raises(TypeError, match="base must be a ServoParams or None, got dict"):
        ServoParams.from_toml("", base={})
    with pytest.raises(ParameterError, match="preset = 'paper' in the TOML and a base given"):
        ServoParams.from_toml('preset = "paper"\n', base=ServoParams.consistent())


@pytest.mark.bad_input
@pytest.mark.parametrize("content,match", [
    (b"[cylinder]\nmass = 0.8 # \xe9\n", r"parameter file .*p.toml is not UTF-8 text \(invalid "
                                         r"continuation byte on line 2, byte 24 of the file\)"),
    (b"\xff\xfe[\x00c\x00", "is not UTF-8 text"),
    (b"[gas]\nmass = 0.8\n", r"p.toml: \[gas\] mass: mass belongs in table \[cylinder\]"),
    (b"mass = = 1\n", r"p.toml: invalid TOML"),
])
def test_load_errors_name_the_file(tmp_path, content, match):
    path = tmp_path / "p.toml"
    path.write_bytes(content)
    with pytest.raises(ParameterError, match=match):
        ServoParams.load(path)


def test_load_accepts_a_byte_order_mark(tmp_path):
    path = tmp_path / "p.toml"
    path.write_bytes(b"\xef\xbb\xbf[cylinder]\nmass = 0.9\n")
    assert ServoParams.load(path).mass == 0.9


@pytest.mark.bad_input
@pytest.mark.parametrize("what", ["folder", "devnull", "none", "int"])
def test_load_refuses_folders_devices_and_non_paths(tmp_path, what):
    if what == "folder":
        with pytest.raises(ParameterError, match="is a folder, not a TOML file"):
            ServoParams.load(tmp_path)
    elif what == "devnull":
        with pytest.raises(ParameterError, match="is not a regular file"):
            ServoParams.load(os.devnull)
    else:
        with pytest.raises(TypeError, match="path must be a file path"):
            ServoParams.load(None if what == "none" else 3)


@pytest.mark.bad_input
@pytest.mark.parametrize("call, exc, match", [
    (lambda: wb.ServoParams().replace(C=1.5), ParameterError, r"^C must be <= 1, got 1\.5$"),
    (lambda: wb.ServoParams().replace(kappa=0.5), ParameterError,
     r"^kappa must be >= 1\.01, got 0\.5$"),
    (lambda: wb.ServoParams().replace(C="big"), TypeError,
     r"^C must be a real number \(dimensionless\), got str 'big'$"),
    (lambda: wb.ServoParams().replace(mass=-1.0), ParameterError,
     r"^mass must be > 0 kg, got -1\.0$"),
])
def test_a_dimensionless_bound_reads_without_a_dangling_unit(call, exc, match):
    """'C must be <= 1 -' read as if the bound were followed by a minus sign."""
    with pytest.raises(exc, match=match):
        call()
