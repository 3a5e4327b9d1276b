"""Tyre parameters: the contents of a `.tir` property file as a frozen dataclass.

Built by :func:`abs_gym.params.tir.read_tir`; :func:`abs_gym.params.tir.default_tyre` loads the package's default
tyre ``configs/tyre/pac2002_235_60R16.tir``. All coefficients are SI (the reader converts
``[UNITS]``), with the documented neutral value where the file does not give one (see
:mod:`abs_gym.params.tir`). ``pack()`` gives the float64 vector the numba kernels read (layout:
:mod:`abs_gym.physics.tyre_layout`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from abs_gym.params.loading import unknown_key_message
from abs_gym.physics import tyre_layout as L

FORMATS = ("PAC2002", "MF52", "MF61")
"""Supported `.tir` formats: PAC2002, MF 5.2 (FITTYP 5/6, same equations), MF 6.1 (FITTYP 61)."""

DEFAULT_TIR = "pac2002_235_60R16.tir"

_MISSING = object()


@dataclasses.dataclass(frozen=True)
class TyreParams:
    """A Magic Formula tyre (PAC2002 / MF 5.2 / MF 6.1), SI units.

    Fields
    ------
    name : str             a label (the file stem for files)
    source : str | None    the file it was read from
    format : str           ``"PAC2002"``, ``"MF52"`` or ``"MF61"``
    coefficients : Mapping[str, float]   every name of ``tyre_layout.COEFFICIENTS``, SI, read-only
    given : frozenset[str]  the coefficients the file (or an override) gave; the others are neutral
                           defaults
    strings : Mapping[str, str]   string entries (PROPERTY_FILE_FORMAT, TYRESIDE, units, ...)
    extra : Mapping[str, float]   numeric entries the model does not use (unknown keys, FITTYP,
                           USE_MODE, ...), as written (no unit conversion)
    tables : Mapping[str, tuple]  table sections such as ``[SHAPE]``: section -> (header, rows)
    """

    name: str
    source: str | None
    format: str
    coefficients: Mapping[str, float]
    given: frozenset = frozenset()
    strings: Mapping[str, str] = dataclasses.field(default_factory=dict)
    extra: Mapping[str, float] = dataclasses.field(default_factory=dict)
    tables: Mapping[str, tuple] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise ConfigError(f"TyreParams.format must be one of {FORMATS}, got {self.format!r}")
        coeffs = dict(self.coefficients)
        missing = [n for n in L.COEFFICIENTS if n not in coeffs]
        if missing:
            raise ConfigError(f"TyreParams.coefficients lacks {', '.join(missing)}")
        for k in coeffs:
            if k not in L.COEFFICIENTS:
                raise ConfigError(unknown_key_message(k, L.COEFFICIENTS, "TyreParams.coefficients"))
        for k, v in coeffs.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(
                    f"TyreParams.coefficients[{k!r}] must be a finite number, got {v!r}"
                )
            coeffs[k] = float(v)
        for k in ("FNOMIN", "UNLOADED_RADIUS", "VERTICAL_STIFFNESS", "LFZO"):
            if not coeffs[k] > 0.0:
                raise ConfigError(f"TyreParams {k} must be > 0, got {coeffs[k]!r}")
        object.__setattr__(self, "coefficients", MappingProxyType(coeffs))
        object.__setattr__(self, "given", frozenset(self.given))
        object.__setattr__(self, "strings", MappingProxyType(dict(self.strings)))
        object.__setattr__(self, "extra", MappingProxyType(dict(self.extra)))
        object.__setattr__(self, "tables", MappingProxyType(dict(self.tables)))

    def __reduce__(self):
        # read-only mapping proxies do not pickle: rebuild from plain dicts (envs are pickled)
        return (
            self.__class__,
            (
                self.name,
                self.source,
                self.format,
                dict(self.coefficients),
                self.given,
                dict(self.strings),
                dict(self.extra),
                dict(self.tables),
            ),
        )

    # ---- access ------------------------------------------------------------------------------

    def get(self, name: str, default: Any = _MISSING) -> Any:
        """An entry by name (case-insensitive): coefficient, extra (unknown) number, or string."""
        key = name.upper()
        for m in (self.coefficients, self.extra, self.strings):
            if key in m:
                return m[key]
        if default is not _MISSING:
            return default
        valid = list(self.coefficients) + list(self.extra) + list(self.strings)
        from abs_gym.params.loading import closest

        raise KeyError(f"{self.name}: no entry {name!r}; did you mean {closest(key, valid)!r}?")

    def __getitem__(self, name: str) -> Any:
        return self.get(name)

    @property
    def unknown_keys(self) -> tuple[str, ...]:
        """Numeric entries the model does not know (kept in ``extra``), minus file metadata."""
        meta = {"FILE_VERSION", "FITTYP", "USE_MODE", "N_TIRE_STATES", "USER_SUB_ID"}
        return tuple(k for k in self.extra if k not in meta)

    @property
    def is_mf61(self) -> bool:
        return self.format == "MF61"

    @property
    def fnomin(self) -> float:
        """Nominal load FNOMIN [N]."""
        return self.coefficients["FNOMIN"]

    @property
    def r0(self) -> float:
        """Unloaded radius UNLOADED_RADIUS [m]."""
        return self.coefficients["UNLOADED_RADIUS"]

    @property
    def width(self) -> float:
        """Nominal section width WIDTH [m] (0 if the file has none)."""
        return self.coefficients["WIDTH"]

    @property
    def longvl(self) -> float:
        """Measurement speed LONGVL [m/s] (0 if the file has none)."""
        return self.coefficients["LONGVL"]

    @property
    def vertical_stiffness(self) -> float:
        """VERTICAL_STIFFNESS [N/m] as written (MF 6.1 pressure effect: see mf_vertical_stiffness)."""
        return self.coefficients["VERTICAL_STIFFNESS"]

    @property
    def vertical_damping(self) -> float:
        return self.coefficients["VERTICAL_DAMPING"]

    @property
    def longitudinal_stiffness(self) -> float:
        """Carcass LONGITUDINAL_STIFFNESS [N/m] as written (MFeval's 3e5 when the file has none;
        MF 6.1 load and pressure terms: ``abs_gym.tyre.carcass_stiffness``)."""
        return self.coefficients["LONGITUDINAL_STIFFNESS"]

    @property
    def lateral_stiffness(self) -> float:
        """Carcass LATERAL_STIFFNESS [N/m] as written (MFeval's 1e5 when the file has none;
        MF 6.1 load and pressure terms: ``abs_gym.tyre.carcass_stiffness``)."""
        return self.coefficients["LATERAL_STIFFNESS"]

    @property
    def inflation_pressure(self) -> float:
        """INFLPRES [Pa] (= NOMPRES when the file gives only that; 0 if neither)."""
        return self.coefficients["INFLPRES"]

    @property
    def has_relaxation_coefficients(self) -> bool:
        """True if eqs (9)-(10) apply: a non-MF 6.1 file giving PTX1, PTY1 and PTY2."""
        return self.format != "MF61" and {"PTX1", "PTY1", "PTY2"} <= self.given

    @property
    def tyreside(self) -> str:
        return self.strings.get("TYRESIDE", "LEFT")

    # ---- packing -----------------------------------------------------------------------------

    def pack(self) -> np.ndarray:
        """Contiguous float64 vector for the kernels (layout: ``abs_gym.physics.tyre_layout``)."""
        c = self.coefficients
        p = np.zeros(L.N_PACKED, dtype=np.float64)
        for i, n in enumerate(L.COEFFICIENTS):
            p[i] = c[n]
        p[L.I_FORMAT] = L.FORMAT_CODES[self.format]
        p[L.I_HAS_PT] = 1.0 if self.has_relaxation_coefficients else 0.0
        p[L.I_FZ0P] = c["FNOMIN"] * c["LFZO"]
        nom = c["NOMPRES"]
        p[L.I_DPI] = (c["INFLPRES"] - nom) / nom if nom > 0.0 else 0.0
        return p

    def with_overrides(self, **coeffs: float) -> TyreParams:
        """A copy with some coefficients replaced (names case-insensitive, SI values).

        Strict: an unknown name is a ConfigError naming the closest coefficient; values must be
        finite numbers. Overridden names count as given by the file.
        """
        new = dict(self.coefficients)
        given = set(self.given)
        for k, v in coeffs.items():
            key = k.upper()
            if key not in new:
                raise ConfigError(unknown_key_message(k, L.COEFFICIENTS, f"{self.name} overrides"))
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{self.name} overrides: {k} must be a finite number, got {v!r}")
            new[key] = float(v)
            given.add(key)
        return dataclasses.replace(self, coefficients=new, given=frozenset(given))
