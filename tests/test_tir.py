"""`.tir` reader: good, partial, malformed, unit-converted, MF 5.2 / MF 6.1 files; TyreParams."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abs_gym._paths import config_path
from abs_gym.errors import ConfigError, TirFormatError
from abs_gym.params.tir import REQUIRED, SPECIAL_DEFAULTS, default_tyre, parse_tir, read_tir
from abs_gym.params.tyre import TyreParams
from abs_gym.physics import tyre_layout as L
from abs_gym.tyre.steady import relaxation_lengths, steady_state

MINIMAL = """\
[MODEL]
PROPERTY_FILE_FORMAT = 'PAC2002'
[DIMENSION]
UNLOADED_RADIUS = 0.344
[VERTICAL]
FNOMIN = 4850
VERTICAL_STIFFNESS = 2.1e5
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.6411
PDX1 = 1.1739
PKX1 = 22.303
[LATERAL_COEFFICIENTS]
PCY1 = 1.3507
PDY1 = 1.0489
PKY1 = -21.92
PKY2 = 2.0012
"""


def write(tmp_path, text, name="t.tir"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---- good files ------------------------------------------------------------------------------


def test_sample_file(sample_tir):
    tp = read_tir(sample_tir)
    assert tp.format == "PAC2002"
    assert tp.fnomin == 4850.0 and tp.r0 == 0.344 and tp.longvl == 16.6
    assert tp.coefficients["PKY1"] == -21.92 and tp.coefficients["PEX4"] == -3.7604e-005
    assert tp.vertical_stiffness == 2.1e5
    assert tp.strings["TYRESIDE"] == "LEFT" and tp.tyreside == "LEFT"
    assert tp.strings["CONTACT_MODEL"] == "3D_ENVELOPING"
    header, rows = tp.tables["SHAPE"]
    assert header == ("radial", "width") and rows[-1] == (0.9, 1.0) and len(rows) == 4
    assert tp.has_relaxation_coefficients
    assert tp.extra["USE_MODE"] == 14.0 and tp.unknown_keys == ()
    # every coefficient the file gives is in `given`; the rest are defaults
    tf = parse_tir(sample_tir)
    assert {k for k in tf.entries if k in L.COEFFICIENTS} == set(tp.given)
    assert tp.coefficients["LONGITUDINAL_STIFFNESS"] == SPECIAL_DEFAULTS["LONGITUDINAL_STIFFNESS"]


def test_default_tyre_file_is_ours_and_equal(sample_tir):
    path = config_path("tyre", "pac2002_235_60R16.tir")
    text = path.read_text()
    assert "MSC" not in text and "Copyright" not in text
    assert "Chrono" in text and "CommonRoad" in text
    a, b = parse_tir(path), parse_tir(sample_tir)
    assert {k: e.value for k, e in a.entries.items()} == {k: e.value for k, e in b.entries.items()}
    assert a.tables == b.tables
    assert {k: e.value for k, e in a.units.items()} == {k: e.value for k, e in b.units.items()}
    d = default_tyre()
    assert d is default_tyre()  # cached, immutable
    assert dict(d.coefficients) == dict(read_tir(sample_tir).coefficients)


def test_syntax_variants(tmp_path):
    text = (
        "$ comment line\n! another comment\n\n"
        "[model]   $ section comment\n"
        'property_file_format = "PAC2002"  ! trailing bang comment\n'
        "TyreSide = LEFT\n"
        "[Dimension]\n"
        "Unloaded_Radius=0.344$no space\n"
        "[VERTICAL]\n"
        "FNOMIN = 4.85D+03\n"
        "VERTICAL_STIFFNESS = 2.1E+005 $ stiffness\n"
        "[lateral_coefficients]\n"
        "pcx1 = 1.6411\nPDX1 = 1.1739\nPKX1 = 22.303\nPCY1 = 1.3507\nPDY1 = 1.0489\n"
        "PKY1 = -21.92\nPKY2 = 2.0012\nPKY1 = -21.92\n"  # repeated with the same value: fine
    )
    tp = read_tir(write(tmp_path, text))
    assert tp.fnomin == 4850.0
    assert tp.coefficients["PCX1"] == 1.6411
    assert tp.strings["PROPERTY_FILE_FORMAT"] == "PAC2002" and tp.tyreside == "LEFT"
    assert tp.get("unloaded_radius") == 0.344


def test_case_insensitive_same_result(tmp_path):
    a = read_tir(write(tmp_path, MINIMAL, "a.tir"))
    low = re.sub(r"^(\w+)", lambda m: m.group(1).lower(), MINIMAL, flags=re.M)
    low = low.replace("[DIMENSION]", "[dimension]")
    b = read_tir(write(tmp_path, low, "b.tir"))
    assert dict(a.coefficients) == dict(b.coefficients)


def test_partial_file_gets_neutral_defaults(tmp_path):
    tp = read_tir(write(tmp_path, MINIMAL))
    c = tp.coefficients
    assert set(tp.given) == set(REQUIRED)
    for n in L.COEFFICIENTS:
        if n in tp.given:
            continue
        if n in SPECIAL_DEFAULTS:
            assert c[n] == SPECIAL_DEFAULTS[n]
        elif n.startswith("L") and n not in ("LONGVL",):
            assert c[n] == 1.0, n
        else:
            assert c[n] == 0.0, n
    assert c["PKY4"] == 2.0
    assert not tp.has_relaxation_coefficients
    # without PTX/PTY: sigma = slip stiffness / carcass stiffness (eqs 15, 18)
    sk, sa = relaxation_lengths(tp, 4850.0)
    assert float(sk) == pytest.approx(4850 * 22.303 / 3e5, rel=1e-9)
    fx, fy, mz = steady_state(tp, [0.0, 2000.0, 9000.0], np.linspace(-1, 1, 3)[:, None], 0.1)
    assert np.all(np.isfinite(fx) & np.isfinite(fy) & np.isfinite(mz))
    # no combined-slip terms: Gxa = 1, so Fx does not depend on alpha
    a = steady_state(tp, 4000.0, -0.1, 0.0)[0]
    b = steady_state(tp, 4000.0, -0.1, 0.2)[0]
    assert float(a) == pytest.approx(float(b), rel=1e-12)


@pytest.mark.parametrize("key", REQUIRED)
def test_missing_required_is_named(tmp_path, key):
    text = "\n".join(l for l in MINIMAL.splitlines() if not l.startswith(key + " "))
    with pytest.raises(TirFormatError, match=rf"missing required coefficient\(s\) {key}"):
        read_tir(write(tmp_path, text))


def test_unknown_keys_kept(tmp_path):
    text = MINIMAL + "[MY_SECTION]\nFOO_BAR = 3.5\nLABEL = 'hello'\n"
    tp = read_tir(write(tmp_path, text))
    assert tp.extra["FOO_BAR"] == 3.5 and tp.get("foo_bar") == 3.5 and tp["FOO_BAR"] == 3.5
    assert tp.strings["LABEL"] == "hello"
    assert "FOO_BAR" in tp.unknown_keys
    with pytest.raises(KeyError, match="FOO_BAR"):
        tp.get("FOO_BAZ")
    assert tp.get("FOO_BAZ", None) is None


def test_units_converted_to_si(tmp_path):
    si = read_tir(write(tmp_path, MINIMAL + _RANGES_SI, "si.tir"))
    text = (
        "[UNITS]\nLENGTH = 'mm'\nFORCE = 'kN'\nANGLE = 'deg'\nMASS = 'gram'\nTIME = 'ms'\n"
        "[MODEL]\nPROPERTY_FILE_FORMAT = 'PAC2002'\nLONGVL = 16.6\n"  # 16.6 mm/ms = 16.6 m/s
        "[DIMENSION]\nUNLOADED_RADIUS = 344\nWIDTH = 235\n"
        "[VERTICAL]\nFNOMIN = 4.85\nVERTICAL_STIFFNESS = 0.21\n"  # kN/mm
        "VERTICAL_DAMPING = 5e-2\n"  # kN ms / mm: 5e-2 * 1e3 * 1e-3 / 1e-3 = 50 N s/m
        "[OPERATING_CONDITIONS]\nINFLPRES = 2.2e-4\n"  # kN/mm^2 = 2.2e5 Pa
        "[STRUCTURAL]\nMBELT = 5400\n"
        "[LONGITUDINAL_COEFFICIENTS]\nPCX1 = 1.6411\nPDX1 = 1.1739\nPKX1 = 22.303\n"
        "[LATERAL_COEFFICIENTS]\nPCY1 = 1.3507\nPDY1 = 1.0489\nPKY1 = -21.92\nPKY2 = 2.0012\n"
        "[SLIP_ANGLE_RANGE]\nALPMIN = -90\nALPMAX = 90\n"
        "[VERTICAL_FORCE_RANGE]\nFZMIN = 0.225\nFZMAX = 10.125\n"
    )
    tp = read_tir(write(tmp_path, text, "mm.tir"))
    c = tp.coefficients
    assert c["UNLOADED_RADIUS"] == pytest.approx(0.344)
    assert c["WIDTH"] == pytest.approx(0.235)
    assert c["FNOMIN"] == pytest.approx(4850.0)
    assert c["VERTICAL_STIFFNESS"] == pytest.approx(2.1e5)
    assert c["VERTICAL_DAMPING"] == pytest.approx(50.0)
    assert c["LONGVL"] == pytest.approx(16.6)
    assert c["INFLPRES"] == pytest.approx(2.2e5) and c["NOMPRES"] == pytest.approx(2.2e5)
    assert c["MBELT"] == pytest.approx(5.4)
    assert c["ALPMAX"] == pytest.approx(math.pi / 2)
    assert c["FZMAX"] == pytest.approx(10125.0)
    assert c["PKY1"] == -21.92  # dimensionless: not converted
    args = (np.array([500.0, 4850.0, 9000.0])[:, None], np.linspace(-1, 1, 5), 0.05)
    for a, b in zip(steady_state(tp, *args), steady_state(si, *args), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)


_RANGES_SI = (
    "[SLIP_ANGLE_RANGE]\nALPMIN = -1.5707963267948966\nALPMAX = 1.5707963267948966\n"
    "[VERTICAL_FORCE_RANGE]\nFZMIN = 225\nFZMAX = 10125\n"
)


def test_inch_and_lbf(tmp_path):
    text = MINIMAL.replace("[MODEL]", "[UNITS]\nLENGTH = 'inch'\nFORCE = 'lbf'\n[MODEL]")
    tp = read_tir(write(tmp_path, text))
    assert tp.r0 == pytest.approx(0.344 * 0.0254)
    assert tp.fnomin == pytest.approx(4850 * 4.4482216152605)
    assert tp.vertical_stiffness == pytest.approx(2.1e5 * 4.4482216152605 / 0.0254)


# ---- formats ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("model", "fmt"),
    [
        ("PROPERTY_FILE_FORMAT = 'PAC2002'", "PAC2002"),
        ("PROPERTY_FILE_FORMAT = 'MF_05'", "MF52"),
        ("PROPERTY_FILE_FORMAT = 'mf_52'", "MF52"),
        ("PROPERTY_FILE_FORMAT = 'MF_61'", "MF61"),
        ("FITTYP = 5", "MF52"),
        ("FITTYP = 6", "MF52"),
        ("FITTYP = 61", "MF61"),
        ("PROPERTY_FILE_FORMAT = 'USER'\nFITTYP = 61", "MF61"),
        ("PROPERTY_FILE_FORMAT = 'PAC2002'\nFITTYP = 6", "PAC2002"),  # as MFeval's copy
    ],
)
def test_formats(tmp_path, model, fmt):
    text = MINIMAL.replace("PROPERTY_FILE_FORMAT = 'PAC2002'", model)
    tp = read_tir(write(tmp_path, text))
    assert tp.format == fmt
    assert tp.pack()[L.I_FORMAT] == (1.0 if fmt == "MF61" else 0.0)


def test_mf61_file(tmp_path):
    text = MINIMAL.replace("PROPERTY_FILE_FORMAT = 'PAC2002'", "FITTYP = 61") + (
        "[OPERATING_CONDITIONS]\nINFLPRES = 2.5e5\nNOMPRES = 2.0e5\n"
        "[LATERAL_COEFFICIENTS2]\nPTY1 = 2.0\nPTY2 = 2.0\nPTX1 = 2.0\nPKY4 = 1.8\nPPX1 = -0.2\n"
    )
    tp = read_tir(write(tmp_path, text))
    assert tp.is_mf61 and tp.coefficients["PKY4"] == 1.8
    assert not tp.has_relaxation_coefficients  # MF 6.1: eqs (15), (18) even with PTX/PTY
    p = tp.pack()
    assert p[L.I_DPI] == pytest.approx(0.25)
    sk, _ = relaxation_lengths(tp, 4850.0)
    assert float(sk) == pytest.approx(4850 * 22.303 * (1 - 0.2 * 0.25) / 3e5, rel=1e-9)


# ---- malformed files -------------------------------------------------------------------------

_BAD = [
    ("no_value", "[VERTICAL]\nFNOMIN = \n", 2, "FNOMIN has no value"),
    ("no_value_comment", "[VERTICAL]\nFNOMIN =   $ nominal\n", 2, "FNOMIN has no value"),
    ("not_a_number", "[VERTICAL]\nFNOMIN = 48x0\n", 2, "not a number"),
    ("nan", "[VERTICAL]\nFNOMIN = nan\n", 2, "not a number"),
    ("outside_section", "FNOMIN = 4850\n[VERTICAL]\n", 1, "outside any"),
    ("unterminated_quote", "[MODEL]\nPROPERTY_FILE_FORMAT = 'PAC2002\n", 2, "unterminated quote"),
    ("text_after_quote", "[MODEL]\nTYRESIDE = 'LEFT' x\n", 2, "after the quoted value"),
    ("bad_header", "[MODEL\nFITTYP = 6\n", 1, "malformed section header"),
    ("no_equals", "[MODEL]\nFITTYP 6\n", 2, "expected KEY = VALUE"),
    ("bad_key", "[MODEL]\n2FAST = 6\n", 2, "invalid key"),
    ("bad_table_row", "[SHAPE]\n{radial width}\n 1.0 0.0\n 1.0 abc\n", 4, "table row"),
    ("table_header", "[SHAPE]\n{radial width\n", 2, "closing"),
    ("duplicate", "[VERTICAL]\nFNOMIN = 4850\n[X]\nFNOMIN = 4000\n", 4, "given twice"),
    ("string_for_number", "[VERTICAL]\nFNOMIN = 'big'\n", 2, "must be a number"),
    ("unknown_format", "[MODEL]\nPROPERTY_FILE_FORMAT = 'PAC2006'\n", 2, "unsupported format"),
    ("unknown_fittyp", "[MODEL]\nFITTYP = 62\n", 2, "FITTYP"),
    ("inconsistent", "[MODEL]\nPROPERTY_FILE_FORMAT = 'MF_52'\nFITTYP = 61\n", 3, "inconsistent"),
    ("unknown_unit", "[UNITS]\nLENGTH = 'furlong'\n", 2, "unknown LENGTH unit"),
    ("negative_fnomin", "[VERTICAL]\nFNOMIN = -4850\n", 2, "FNOMIN must be > 0"),
]


@pytest.mark.parametrize(("case", "snippet", "line", "msg"), _BAD, ids=[b[0] for b in _BAD])
def test_malformed_file_names_file_line_problem(tmp_path, case, snippet, line, msg):
    # the snippet first (its line numbers are as written), then the rest of a valid file
    rest = MINIMAL
    for key in re.findall(r"^\s*(\w+)\s*=", snippet, flags=re.M):
        rest = "\n".join(
            l for l in rest.splitlines() if not l.upper().startswith(key.upper() + " ")
        )
    if "PROPERTY_FILE_FORMAT" in snippet or "FITTYP" in snippet:
        rest = rest.replace("PROPERTY_FILE_FORMAT = 'PAC2002'", "")
    path = write(tmp_path, snippet + rest, f"{case}.tir")
    with pytest.raises(TirFormatError) as ei:
        read_tir(path)
    text = str(ei.value)
    assert text.startswith(f"{path}:{line}:"), text
    assert msg in text, text


def test_no_format_is_an_error(tmp_path):
    text = MINIMAL.replace("PROPERTY_FILE_FORMAT = 'PAC2002'", "")
    with pytest.raises(TirFormatError, match="neither PROPERTY_FILE_FORMAT nor FITTYP"):
        read_tir(write(tmp_path, text))


def test_missing_file():
    with pytest.raises(TirFormatError, match="cannot read"):
        read_tir("/nonexistent/dir/x.tir")


# ---- TyreParams ------------------------------------------------------------------------------


def test_tyre_params_frozen_and_read_only(sample_tir):
    tp = read_tir(sample_tir)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tp.format = "MF61"  # type: ignore[misc]
    with pytest.raises(TypeError):
        tp.coefficients["PCX1"] = 2.0  # type: ignore[index]
    p = tp.pack()
    assert p.dtype == np.float64 and p.flags.c_contiguous and p.shape == (L.N_PACKED,)
    assert p[L.I_PCX1] == 1.6411 and p[L.I_FZ0P] == 4850.0 and p[L.I_HAS_PT] == 1.0
    p[L.I_PCX1] = 0.0
    assert tp.pack()[L.I_PCX1] == 1.6411  # a fresh copy each time


def test_with_overrides_strict(sample_tir):
    tp = read_tir(sample_tir)
    t2 = tp.with_overrides(pdx1=1.0, LMUY=0.5)
    assert t2.coefficients["PDX1"] == 1.0 and t2.coefficients["LMUY"] == 0.5
    assert tp.coefficients["PDX1"] == 1.1739
    assert float(steady_state(t2, 4850.0, -0.15, 0.0)[0]) > float(
        steady_state(tp, 4850.0, -0.15, 0.0)[0]
    )
    with pytest.raises(ConfigError, match="PDX1"):
        tp.with_overrides(PDX11=1.0)
    with pytest.raises(ConfigError, match="finite"):
        tp.with_overrides(PDX1=float("nan"))
    with pytest.raises(ConfigError, match="FNOMIN"):
        tp.with_overrides(FNOMIN=0.0)


def test_tyre_params_validation(sample_tir):
    tp = read_tir(sample_tir)
    coeffs = dict(tp.coefficients)
    with pytest.raises(ConfigError, match="format"):
        TyreParams(name="x", source=None, format="MF62", coefficients=coeffs)
    del coeffs["PCX1"]
    with pytest.raises(ConfigError, match="PCX1"):
        TyreParams(name="x", source=None, format="PAC2002", coefficients=coeffs)


def test_tno_style_mf61_file(tmp_path):
    """MF 6.1 layout of TNO MF-Tyre files: 'USER' + FITTYP 61, [INERTIA] MASS beside [UNITS] MASS."""
    text = (
        "[MDI_HEADER]\nFILE_TYPE ='tir'\nFILE_VERSION = 3.0\nFILE_FORMAT ='ASCII'\n"
        "$------------------------------------------------------------units\n"
        "[UNITS]\nLENGTH ='meter'\nFORCE ='newton'\nANGLE ='radians'\nMASS ='kg'\nTIME ='second'\n"
        "[MODEL]\nFITTYP = 61 $Magic Formula Version number\nTYRESIDE = 'LEFT'\n"
        "LONGVL = 16.7\nVXLOW = 1\nPROPERTY_FILE_FORMAT ='USER'\nFUNCTION_NAME = TYR1200\n"
        "USER_SUB_ID = 815\nN_TIRE_STATES = 5\n"
        "[OPERATING_CONDITIONS]\nINFLPRES = 220000\nNOMPRES = 220000\n"
        "[INERTIA]\nMASS = 9.3\nIXX = 0.391\n"
        "[DIMENSION]\nUNLOADED_RADIUS = 0.3135\nWIDTH = 0.205\n"
        "[VERTICAL]\nFNOMIN = 4000\nVERTICAL_STIFFNESS = 209651\n"
        "[STRUCTURAL]\nLONGITUDINAL_STIFFNESS = 358066\nLATERAL_STIFFNESS = 102673\n"
        "[LONGITUDINAL_COEFFICIENTS]\nPCX1 = 1.579\nPDX1 = 1.0422\nPKX1 = 21.687\nPPX1 = -0.3485\n"
        "[LATERAL_COEFFICIENTS]\nPCY1 = 1.338\nPDY1 = 0.8785\nPKY1 = -15.324\nPKY2 = 1.715\n"
        "PKY4 = 2.0\nPKY6 = -0.92\n"
        "[TURNSLIP_COEFFICIENTS]\nPDXP1 = 0.4\n"
    )
    tp = read_tir(write(tmp_path, text))
    assert tp.format == "MF61"
    assert tp.strings["MASS"] == "kg" and tp.extra["MASS"] == 9.3 and tp.get("mass") == 9.3
    assert tp.strings["FUNCTION_NAME"] == "TYR1200"
    assert {"IXX", "PDXP1", "MASS"} <= set(tp.unknown_keys)
    assert tp.longitudinal_stiffness == 358066 and tp.lateral_stiffness == 102673
    sk, sa = relaxation_lengths(tp, 4000.0)
    assert float(sk) == pytest.approx(4000 * 21.687 / 358066, rel=1e-9)
    fx, fy, mz = steady_state(tp, 4000.0, np.linspace(-1, 1, 11), 0.05, 0.03)
    assert np.all(np.isfinite(fx) & np.isfinite(fy) & np.isfinite(mz))


@settings(max_examples=300, deadline=None)
@given(
    edits=st.lists(
        st.tuples(
            st.integers(0, len(MINIMAL) - 1),
            st.sampled_from(["replace", "delete", "insert"]),
            st.sampled_from(list("[]{}=$!'\" abcXYZ_019.-+eE\t\n")),
        ),
        min_size=1,
        max_size=4,
    )
)
def test_fuzz_only_tir_format_errors(tmp_path_factory, edits):
    """A valid file with random character edits: a valid TyreParams or a TirFormatError naming the
    file, never another exception."""
    s = list(MINIMAL)
    for pos, op, ch in edits:
        pos = min(pos, len(s) - 1)
        if op == "replace":
            s[pos] = ch
        elif op == "delete":
            del s[pos]
        else:
            s.insert(pos, ch)
    path = tmp_path_factory.mktemp("fuzz") / "f.tir"
    path.write_text("".join(s))
    try:
        tp = read_tir(path)
    except TirFormatError as exc:
        assert str(path) in str(exc)
    else:
        assert isinstance(tp, TyreParams) and np.all(np.isfinite(tp.pack()))
