"""Strict loading of YAML configs into frozen dataclasses.

Rules (the same for every config in the package):

* An unknown key is an error naming the closest valid key (``difflib``).
* A missing key without a default is an error naming it.
* Values are SI unless the key ends in a unit suffix, which is converted here, at the boundary:
  ``_bar`` (-> Pa), ``_kmh`` (-> m/s), ``_deg`` (-> rad), ``_ms`` (-> s). The dataclass field
  is the key without the suffix. Writing both ``x`` and ``x_bar`` is an error.
* Validation of values is the dataclass's own ``__post_init__``; its ``ValueError`` is re-raised
  as :class:`~abs_gym.errors.ConfigError` naming the file.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from abs_gym.errors import ConfigError
from abs_gym.units import BAR, KMH

T = TypeVar("T")

UNIT_SUFFIXES: dict[str, float] = {
    "_bar": BAR,
    "_kmh": KMH,
    "_deg": math.pi / 180.0,
    "_ms": 1.0e-3,
}


def closest(name: str, valid: typing.Iterable[str]) -> str | None:
    """The valid name closest to ``name`` (or None)."""
    m = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.0)
    return m[0] if m else None


def unknown_key_message(key: str, valid: typing.Iterable[str], where: str) -> str:
    valid = sorted(valid)
    guess = closest(key, valid)
    hint = f"; did you mean {guess!r}?" if guess else ""
    return f"{where}: unknown key {key!r}{hint} (valid keys: {', '.join(valid)})"


_YAML_CACHE: dict = {}  # (path, mtime_ns, size) -> parsed mapping (callers get deep copies)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; errors name the file.

    Parsed files are kept per process, keyed by path, modification time and size (a changed
    file is read again); every call returns its own deep copy."""
    path = Path(path)
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    except OSError:
        key = None
    if key is not None and key in _YAML_CACHE:
        return copy.deepcopy(_YAML_CACHE[key])
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read config {path}: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    if key is not None:
        if len(_YAML_CACHE) > 256:
            _YAML_CACHE.clear()
        _YAML_CACHE[key] = copy.deepcopy(data)
    return data


def _convert_units(mapping: Mapping[str, Any], field_names: set[str], where: str) -> dict:
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        if not isinstance(key, str):
            raise ConfigError(f"{where}: keys must be strings, got {key!r}")
        target, factor = key, None
        if key not in field_names:
            for suffix, f in UNIT_SUFFIXES.items():
                if key.endswith(suffix) and key[: -len(suffix)] in field_names:
                    target, factor = key[: -len(suffix)], f
                    break
        if target in out:
            raise ConfigError(f"{where}: {target!r} given twice (with and without unit suffix)")
        if factor is not None:
            if isinstance(value, (list, tuple)):
                value = [float(v) * factor for v in value]
            else:
                try:
                    value = float(value) * factor
                except (TypeError, ValueError) as exc:
                    raise ConfigError(f"{where}: {key!r} must be a number, got {value!r}") from exc
        out[target] = value
    return out


def from_mapping(cls: type[T], mapping: Mapping[str, Any] | None, where: str = "config") -> T:
    """Build the frozen dataclass ``cls`` from ``mapping`` strictly (see module docstring).

    Nested dataclass fields are built recursively from nested mappings.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    mapping = dict(mapping or {})
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    data = _convert_units(mapping, set(fields), where)
    for key in data:
        if key not in fields:
            raise ConfigError(unknown_key_message(key, fields, where))
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        hint = hints.get(name)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            if isinstance(value, hint):
                kwargs[name] = value
            elif isinstance(value, Mapping):
                kwargs[name] = from_mapping(hint, value, f"{where}.{name}")
            else:
                raise ConfigError(f"{where}: {name!r} must be a mapping")
        elif isinstance(value, list):
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    missing = [
        n
        for n, f in fields.items()
        if n not in kwargs
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING  # type: ignore[misc]
    ]
    if missing:
        raise ConfigError(f"{where}: missing required key(s) {', '.join(missing)}")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


_LOAD_CACHE: dict = {}  # (cls, path, mtime_ns, size, where) -> frozen dataclass instance


def load(cls: type[T], path: str | Path) -> T:
    """Load ``cls`` from a YAML file strictly.

    Frozen dataclasses are kept per process like the parsed YAML (keyed by class, path,
    modification time and size; a changed file is loaded again) and shared: they are
    immutable. ``Simulator.run`` loads the controller and surface files on every run, and
    building them (type hints, checks) cost ~1 ms per run (docs/performance.md)."""
    p = Path(path)
    frozen = dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen  # type: ignore[attr-defined]
    key = None
    if frozen:
        try:
            st = p.stat()
            key = (cls, str(p.resolve()), st.st_mtime_ns, st.st_size, str(path))
        except OSError:
            key = None
    if key is not None and key in _LOAD_CACHE:
        return _LOAD_CACHE[key]
    obj = from_mapping(cls, read_yaml(path), where=str(path))
    if key is not None:
        if len(_LOAD_CACHE) > 256:
            _LOAD_CACHE.clear()
        _LOAD_CACHE[key] = obj
    return obj


def resolve_params(
    value: Any, cls: type[T], default: typing.Callable[[], T], loader: typing.Callable, name: str
) -> T:
    """A parameter object from an argument that may be None (``default()``), an instance of
    ``cls`` (as is) or a file path (``loader(path)``); anything else is an error naming ``name``."""
    if value is None:
        return default()
    if isinstance(value, cls):
        return value
    if isinstance(value, (str, Path)):
        return loader(value)
    raise ConfigError(f"{name} must be a {cls.__name__} or a YAML path, got {type(value).__name__}")


def replace(obj: T, where: str = "override", **overrides: Any) -> T:
    """``dataclasses.replace`` with the same strictness (unknown key -> closest valid key)."""
    fields = {f.name for f in dataclasses.fields(obj) if f.init}  # type: ignore[arg-type]
    data = _convert_units(overrides, fields, where)
    for key in data:
        if key not in fields:
            raise ConfigError(unknown_key_message(key, fields, where))
    try:
        return dataclasses.replace(obj, **data)  # type: ignore[type-var]
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{where}: {exc}") from exc


# ---- validation helpers used by the dataclasses' __post_init__ --------------------------------


def require_positive(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(
                f"{type(obj).__name__}.{n} must be a finite positive number, got {v!r}"
            )


def require_nonnegative(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ConfigError(f"{type(obj).__name__}.{n} must be a finite number >= 0, got {v!r}")


def require_finite(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ConfigError(f"{type(obj).__name__}.{n} must be a finite number, got {v!r}")


def require_range(
    obj: Any, name: str, lo: float, hi: float, *, lo_open=False, hi_open=False
) -> None:
    v = getattr(obj, name)
    ok = isinstance(v, (int, float)) and math.isfinite(v)
    if ok:
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ConfigError(f"{type(obj).__name__}.{name} must be in {lb}{lo}, {hi}{rb}, got {v!r}")
