"""Reader of `.tir` tyre property files (PAC2002, MF 5.2, MF 6.1) into :class:`TyreParams`.

Syntax accepted (the MSC Adams / TNO MF-Tyre property-file format):

* ``[SECTION]`` headers (``[UNITS] [MODEL] [DIMENSION] [VERTICAL] [LONGITUDINAL_COEFFICIENTS]``...),
  ``KEY = value`` lines inside a section, keys case-insensitive (stored upper-case);
* values: numbers (``2.1e+005``, Fortran ``1.0D+05``) or quoted strings (``'PAC2002'``, ``"x"``);
  unquoted words only for the string keys :data:`STRING_KEYS`;
* ``$`` and ``!`` comment lines (also ``![SECTION]``), trailing ``$``/``!`` comments, blank lines;
* table sections (``[SHAPE]`` with a ``{radial width}`` header and rows of numbers): kept raw as
  ``TyreParams.tables[section] = (header, rows)``, not interpreted.

Malformed input raises :class:`~abs_gym.errors.TirFormatError` with ``file:line: problem``: a key with
no value, a value that is not a (finite) number, an unterminated quote, text after a quoted value,
a line outside any section, a bad section header or table row, a key given twice with different
values, an unknown or inconsistent format, an unknown unit, an invalid required value.

Format: ``PROPERTY_FILE_FORMAT = 'PAC2002'`` -> ``"PAC2002"``; ``'MF_05'``/``'MF_52'`` or
``FITTYP = 5``/``6`` -> ``"MF52"`` (PAC2002 and MF 5.2 use the same equations here);
``'MF_61'`` or ``FITTYP = 61`` -> ``"MF61"``. ``PROPERTY_FILE_FORMAT = 'USER'`` (TNO files) defers
to FITTYP. Anything else (e.g. FITTYP 62, 'PAC2006') is rejected as unsupported.

``[UNITS]`` (LENGTH, FORCE, ANGLE, MASS, TIME; see :data:`UNIT_FACTORS`) is converted to SI for the
dimensional entries of :data:`DIMENSIONS` (radii, widths, stiffnesses, damping, loads, speeds,
pressures, angle ranges, belt mass). The Magic Formula p/q/r coefficients and scaling factors are
dimensionless and are not converted; nor are entries the model does not know (kept as written in
``TyreParams.extra``).

Required coefficients (:data:`REQUIRED`; a file lacking one is rejected, naming it): FNOMIN,
UNLOADED_RADIUS, VERTICAL_STIFFNESS (needed for the effective radius and by the vehicle), and the
basic shape/peak/stiffness family PCX1, PDX1, PKX1, PCY1, PDY1, PKY1, PKY2 (PKY2 divides the load in
Kya). Every other coefficient of ``tyre_layout.COEFFICIENTS`` is optional and defaults to the
neutral value of the PAC2002 / MF 6.1 documentation: scaling factors L* = 1, all others 0, with the
exceptions of :data:`SPECIAL_DEFAULTS`:

* ``PKY4 = 2`` (MF 6.1 only: sin(PKY4 atan(..)); 2 reproduces the MF 5.2 form and is MFeval's
  default; 0 would make the cornering stiffness vanish);
* ``LONGITUDINAL_STIFFNESS = 3e5``, ``LATERAL_STIFFNESS = 1e5`` N/m: MFeval's defaults (the ``Cx``,
  ``Cy`` columns of the reference data), used for MF 6.1 relaxation lengths and the contact mass;
  their MF 6.1 load and pressure terms PCFX1..3, PCFY1..3 ([STRUCTURAL]) default to the neutral 0
  (see ``mf_carcass_stiffness``);
* ``INFLPRES``/``NOMPRES``: a missing one equals the other (dpi = 0, the nominal pressure);
* validity ranges (KPUMIN/MAX, ALPMIN/MAX, CAMMIN/MAX, FZMIN/MAX, PRESMIN/MAX) default to 0 = "no
  limit" (a range is applied only when its max > its min).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from pathlib import Path

from abs_gym.errors import ConfigError, TirFormatError
from abs_gym.params.tyre import DEFAULT_TIR, TyreParams
from abs_gym.physics import tyre_layout as L

REQUIRED: tuple[str, ...] = (
    "FNOMIN",
    "UNLOADED_RADIUS",
    "VERTICAL_STIFFNESS",
    "PCX1",
    "PDX1",
    "PKX1",
    "PCY1",
    "PDY1",
    "PKY1",
    "PKY2",
)

SPECIAL_DEFAULTS: dict[str, float] = {
    "PKY4": 2.0,
    "LONGITUDINAL_STIFFNESS": 3.0e5,
    "LATERAL_STIFFNESS": 1.0e5,
}

STRING_KEYS = frozenset(
    {
        "FILE_TYPE",
        "FILE_FORMAT",
        "PROPERTY_FILE_FORMAT",
        "TYRESIDE",
        "FUNCTION_NAME",
        "CONTACT_MODEL",
        "LENGTH",
        "FORCE",
        "ANGLE",
        "MASS",
        "TIME",
    }
)
"""Keys whose value may be an unquoted word."""

UNIT_FACTORS: dict[str, dict[str, float]] = {
    "LENGTH": {
        "meter": 1.0,
        "meters": 1.0,
        "metre": 1.0,
        "m": 1.0,
        "millimeter": 1e-3,
        "millimetre": 1e-3,
        "mm": 1e-3,
        "centimeter": 1e-2,
        "centimetre": 1e-2,
        "cm": 1e-2,
        "kilometer": 1e3,
        "km": 1e3,
        "inch": 0.0254,
        "in": 0.0254,
        "foot": 0.3048,
        "feet": 0.3048,
        "ft": 0.3048,
    },
    "FORCE": {
        "newton": 1.0,
        "n": 1.0,
        "kilonewton": 1e3,
        "kn": 1e3,
        "pound_force": 4.4482216152605,
        "pound-force": 4.4482216152605,
        "lbf": 4.4482216152605,
        "kilogram_force": 9.80665,
        "kgf": 9.80665,
    },
    "ANGLE": {
        "radians": 1.0,
        "radian": 1.0,
        "rad": 1.0,
        "degrees": math.pi / 180.0,
        "degree": math.pi / 180.0,
        "deg": math.pi / 180.0,
    },
    "MASS": {
        "kg": 1.0,
        "kilogram": 1.0,
        "gram": 1e-3,
        "g": 1e-3,
        "tonne": 1e3,
        "pound_mass": 0.45359237,
        "lbm": 0.45359237,
        "slug": 14.59390294,
    },
    "TIME": {
        "second": 1.0,
        "seconds": 1.0,
        "sec": 1.0,
        "s": 1.0,
        "millisecond": 1e-3,
        "ms": 1e-3,
        "minute": 60.0,
        "min": 60.0,
        "hour": 3600.0,
    },
}

# exponents of (LENGTH, FORCE, ANGLE, MASS, TIME)
_LEN, _FORCE, _STIFF, _DAMP, _SPEED, _PRESS, _ANGLE, _MASS = (
    (1, 0, 0, 0, 0),
    (0, 1, 0, 0, 0),
    (-1, 1, 0, 0, 0),
    (-1, 1, 0, 0, 1),
    (1, 0, 0, 0, -1),
    (-2, 1, 0, 0, 0),
    (0, 0, 1, 0, 0),
    (0, 0, 0, 1, 0),
)
DIMENSIONS: dict[str, tuple[int, int, int, int, int]] = {
    "UNLOADED_RADIUS": _LEN,
    "WIDTH": _LEN,
    "RIM_RADIUS": _LEN,
    "RIM_WIDTH": _LEN,
    "FNOMIN": _FORCE,
    "FZMIN": _FORCE,
    "FZMAX": _FORCE,
    "VERTICAL_STIFFNESS": _STIFF,
    "LONGITUDINAL_STIFFNESS": _STIFF,
    "LATERAL_STIFFNESS": _STIFF,
    "VERTICAL_DAMPING": _DAMP,
    "LONGVL": _SPEED,
    "VXLOW": _SPEED,
    "INFLPRES": _PRESS,
    "NOMPRES": _PRESS,
    "PRESMIN": _PRESS,
    "PRESMAX": _PRESS,
    "ALPMIN": _ANGLE,
    "ALPMAX": _ANGLE,
    "CAMMIN": _ANGLE,
    "CAMMAX": _ANGLE,
    "MBELT": _MASS,
}
"""Dimension (exponents of LENGTH, FORCE, ANGLE, MASS, TIME) of the entries converted to SI."""

_FORMATS_BY_NAME = {
    "PAC2002": "PAC2002",
    "MF_05": "MF52",
    "MF_52": "MF52",
    "MF52": "MF52",
    "MF_5.2": "MF52",
    "MF_61": "MF61",
    "MF61": "MF61",
    "MF_6.1": "MF61",
}
_FITTYP = {5: "MF52", 6: "MF52", 61: "MF61"}

_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_SECTION_RE = re.compile(r"^\[\s*([A-Za-z0-9_ ]+?)\s*\]\s*(?:[$!].*)?$")


@dataclasses.dataclass(frozen=True)
class TirEntry:
    """One ``KEY = value`` line: value (float or str), its section and 1-based line number."""

    key: str
    value: float | str
    section: str
    line: int
    quoted: bool = False


@dataclasses.dataclass(frozen=True)
class TirFile:
    """The syntax of a `.tir` file: entries by upper-case key, raw table sections."""

    path: str
    entries: dict[str, TirEntry]
    tables: dict[str, tuple[tuple[str, ...], tuple[tuple[float, ...], ...]]]
    sections: tuple[str, ...]
    units: dict[str, TirEntry] = dataclasses.field(default_factory=dict)
    """The ``[UNITS]`` entries, kept apart: MF 6.1 files also have a numeric ``MASS`` in
    ``[INERTIA]``."""


def _number(text: str) -> float | None:
    t = text.strip()
    if re.fullmatch(r"[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?", t) is None:
        return None
    return float(t.replace("d", "e").replace("D", "e"))


def _strip_comment(text: str) -> str:
    cut = len(text)
    for ch in "$!":
        i = text.find(ch)
        if i >= 0:
            cut = min(cut, i)
    return text[:cut]


def parse_tir(path: str | Path) -> TirFile:
    """Parse the syntax of a `.tir` file (no units, format or defaults: see :func:`read_tir`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise TirFormatError(f"cannot read tyre property file {path}: {exc}") from exc

    def err(lineno: int, msg: str) -> TirFormatError:
        return TirFormatError(f"{path}:{lineno}: {msg}")

    entries: dict[str, TirEntry] = {}
    units: dict[str, TirEntry] = {}
    tables: dict[str, tuple[tuple[str, ...], list[tuple[float, ...]]]] = {}
    sections: list[str] = []
    section: str | None = None
    table_mode = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s[0] in "$!":
            continue
        if s.startswith("["):
            m = _SECTION_RE.match(s)
            if m is None:
                raise err(lineno, f"malformed section header {s!r} (expected [NAME])")
            section = m.group(1).upper().replace(" ", "_")
            sections.append(section)
            table_mode = False
            continue
        if s.startswith("{"):
            if section is None:
                raise err(lineno, f"table header {s!r} outside any [SECTION]")
            body = _strip_comment(s).strip()
            if not body.endswith("}"):
                raise err(lineno, f"table header {s!r} lacks its closing '}}'")
            tables[section] = (tuple(body[1:-1].split()), [])
            table_mode = True
            continue
        if "=" not in s:
            if table_mode and section is not None:
                row = _table_row(s, section, functools.partial(err, lineno))
                if row:
                    tables[section][1].append(tuple(row))
                continue
            raise err(lineno, f"expected KEY = VALUE, got {s!r}")
        key_text, rest = s.split("=", 1)
        key = key_text.strip()
        if not _KEY_RE.match(key):
            raise err(lineno, f"invalid key {key!r}")
        key = key.upper()
        if section is None:
            raise err(lineno, f"{key} = ... is outside any [SECTION]")
        value, quoted = _parse_value(key, rest.strip(), functools.partial(err, lineno))
        if section == "UNITS":
            if key in units and units[key].value != value:
                raise err(lineno, f"[UNITS] {key} given twice (line {units[key].line} and here)")
            units.setdefault(key, TirEntry(key, value, section, lineno, quoted))
            continue
        old = entries.get(key)
        if old is not None and old.value != value:
            raise err(
                lineno,
                f"{key} given twice with different values ({old.value!r} on line {old.line}, "
                f"{value!r} here)",
            )
        if old is None:
            entries[key] = TirEntry(key, value, section, lineno, quoted)
    return TirFile(
        path=str(path),
        entries=entries,
        tables={k: (h, tuple(rows)) for k, (h, rows) in tables.items()},
        sections=tuple(sections),
        units=units,
    )


def _table_row(s: str, section: str, fail) -> tuple[float, ...]:
    """The numbers of one table row of ``[section]`` (``fail(msg)``: the error to raise)."""
    row = []
    for c in _strip_comment(s).split():
        v = _number(c)
        if v is None or not math.isfinite(v):
            raise fail(f"table row in [{section}]: {c!r} is not a number")
        row.append(v)
    return tuple(row)


def _parse_value(key: str, rest: str, fail) -> tuple[float | str, bool]:
    """(value, quoted) of ``KEY = rest``: a quoted string, a finite number or, for the keys of
    :data:`STRING_KEYS`, a bare word (``fail(msg)``: the error to raise)."""
    if rest[:1] in ("'", '"'):
        q = rest[0]
        end = rest.find(q, 1)
        if end < 0:
            raise fail(f"unterminated quote in the value of {key}")
        after = rest[end + 1 :].strip()
        if after and after[0] not in "$!":
            raise fail(f"unexpected text {after!r} after the quoted value of {key}")
        return rest[1:end], True
    vtext = _strip_comment(rest).strip()
    if not vtext:
        raise fail(f"{key} has no value")
    num = _number(vtext)
    if num is None:
        if key in STRING_KEYS and re.fullmatch(r"[A-Za-z0-9_.\-]+", vtext):
            return vtext, False
        raise fail(f"value of {key} is not a number: {vtext!r}")
    if not math.isfinite(num):
        raise fail(f"value of {key} is not a finite number: {vtext!r}")
    return num, False


def _detect_format(tf: TirFile) -> str:
    def err(entry: TirEntry | None, msg: str) -> TirFormatError:
        where = f"{tf.path}:{entry.line}" if entry is not None else tf.path
        return TirFormatError(f"{where}: {msg}")

    pff = tf.entries.get("PROPERTY_FILE_FORMAT")
    fit = tf.entries.get("FITTYP")
    by_name = None
    if pff is not None:
        name = str(pff.value).strip().upper()
        if name != "USER":
            by_name = _FORMATS_BY_NAME.get(name)
            if by_name is None:
                raise err(
                    pff,
                    f"unknown or unsupported format PROPERTY_FILE_FORMAT = {pff.value!r} "
                    f"(supported: PAC2002, MF_05, MF_52, MF_61, or USER with FITTYP 5, 6, 61)",
                )
    by_fit = None
    if fit is not None:
        v = fit.value
        if isinstance(v, str) or v != int(v) or int(v) not in _FITTYP:
            raise err(fit, f"unknown or unsupported FITTYP = {v!r} (supported: 5, 6 = MF 5.2; 61)")
        by_fit = _FITTYP[int(v)]
    if by_name is None and by_fit is None:
        raise err(pff, "unknown format: the file gives neither PROPERTY_FILE_FORMAT nor FITTYP")
    if by_name is not None and by_fit is not None:
        code = {"PAC2002": 0, "MF52": 0, "MF61": 1}
        if code[by_name] != code[by_fit]:
            raise err(
                fit,
                f"inconsistent format: PROPERTY_FILE_FORMAT = {pff.value!r} but FITTYP = "
                f"{fit.value:g}",
            )
        return by_name
    return by_name or by_fit  # type: ignore[return-value]


def _unit_factors(tf: TirFile) -> dict[str, float]:
    out = {}
    for dim, table in UNIT_FACTORS.items():
        e = tf.units.get(dim)
        if e is None:
            out[dim] = 1.0
            continue
        u = str(e.value).strip().lower()
        if u not in table:
            raise TirFormatError(
                f"{tf.path}:{e.line}: unknown {dim} unit {e.value!r} (known: {', '.join(table)})"
            )
        out[dim] = table[u]
    return out


def read_tir(path: str | Path, name: str | None = None) -> TyreParams:
    """Read a `.tir` file into :class:`TyreParams` (SI units, neutral defaults; module docstring)."""
    tf = parse_tir(path)
    fmt = _detect_format(tf)
    units = _unit_factors(tf)
    order = ("LENGTH", "FORCE", "ANGLE", "MASS", "TIME")

    coeffs: dict[str, float] = {}
    given: set[str] = set()
    strings: dict[str, str] = {}
    extra: dict[str, float] = {}
    known = set(L.COEFFICIENTS)
    for key, e in tf.units.items():
        strings[key] = str(e.value)
    for key, e in tf.entries.items():
        if isinstance(e.value, str):
            if key in known:
                raise TirFormatError(
                    f"{tf.path}:{e.line}: value of {key} must be a number, got {e.value!r}"
                )
            strings[key] = e.value
            continue
        if key not in known:
            extra[key] = e.value
            continue
        v = e.value
        dims = DIMENSIONS.get(key)
        if dims is not None:
            for d, ex in zip(order, dims, strict=True):
                if ex:
                    v *= units[d] ** ex
        coeffs[key] = v
        given.add(key)

    missing = [k for k in REQUIRED if k not in coeffs]
    if missing:
        raise TirFormatError(f"{tf.path}: missing required coefficient(s) {', '.join(missing)}")
    for k in ("FNOMIN", "UNLOADED_RADIUS", "VERTICAL_STIFFNESS", "PKY2"):
        if not coeffs[k] > 0.0:
            e = tf.entries[k]
            raise TirFormatError(f"{tf.path}:{e.line}: {k} must be > 0, got {e.value!r}")
    if "LFZO" in coeffs and not coeffs["LFZO"] > 0.0:
        e = tf.entries["LFZO"]
        raise TirFormatError(f"{tf.path}:{e.line}: LFZO must be > 0, got {e.value!r}")

    # pressures: a missing one equals the other (dpi = 0)
    if "INFLPRES" in coeffs and "NOMPRES" not in coeffs:
        coeffs["NOMPRES"] = coeffs["INFLPRES"]
    if "NOMPRES" in coeffs and "INFLPRES" not in coeffs:
        coeffs["INFLPRES"] = coeffs["NOMPRES"]
    for n in L.COEFFICIENTS:
        if n not in coeffs:
            coeffs[n] = SPECIAL_DEFAULTS.get(
                n, 1.0 if n.startswith("L") and _is_scaling(n) else 0.0
            )
    try:
        return TyreParams(
            name=name or Path(path).stem,
            source=str(path),
            format=fmt,
            coefficients=coeffs,
            given=frozenset(given),
            strings=strings,
            extra=extra,
            tables=dict(tf.tables),
        )
    except ConfigError as exc:
        raise TirFormatError(f"{tf.path}: {exc}") from exc


_NOT_SCALING = {"LONGVL", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS"}


def _is_scaling(name: str) -> bool:
    """Scaling factors are the L* names of the [SCALING_COEFFICIENTS] section."""
    return name.startswith("L") and name not in _NOT_SCALING


@functools.lru_cache(maxsize=1)
def default_tyre() -> TyreParams:
    """The package's default tyre: ``configs/tyre/pac2002_235_60R16.tir`` (PAC2002 sample values)."""
    from abs_gym._paths import config_path

    return read_tir(config_path("tyre", DEFAULT_TIR))
