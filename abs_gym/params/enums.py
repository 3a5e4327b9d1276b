"""Enumerations shared by every layer.

`TyreModel` selects one of the paper's three transient tyre models (section 4). The numba
kernels take its integer `code`; Python code passes the enum or its name. The codes are
defined once, by the kernels that branch on them (``abs_gym.physics.transient.MODEL_*``).
"""

from __future__ import annotations

from enum import Enum

from abs_gym.errors import ConfigError
from abs_gym.physics.transient import (
    MODEL_CONTACT_MASS,
    MODEL_MODIFIED_STRING,
    MODEL_STRETCHED_STRING,
)


class TyreModel(str, Enum):
    """Transient tyre model (paper section 4).

    ``STRETCHED_STRING``  eqs (7)-(12), load-dependent relaxation lengths.
    ``MODIFIED_STRING``   eqs (13)-(20), slip-dependent relaxation lengths sigma*.
    ``CONTACT_MASS``      eqs (24)-(35), contact-patch mass on carcass springs.
    """

    STRETCHED_STRING = "stretched_string"
    MODIFIED_STRING = "modified_string"
    CONTACT_MASS = "contact_mass"

    @property
    def code(self) -> int:
        """Integer passed to the numba kernels (``abs_gym.physics.transient.MODEL_*``)."""
        return _CODES[self]

    @classmethod
    def parse(cls, value: TyreModel | str | int) -> TyreModel:
        """Accept the enum, its name (any case) or its integer code; raise naming valid ones."""
        if isinstance(value, cls):
            return value
        if isinstance(value, int) and not isinstance(value, bool):
            for member, code in _CODES.items():
                if code == value:
                    return member
        if isinstance(value, str):
            key = value.strip().lower()
            for member in cls:
                if member.value == key:
                    return member
        valid = ", ".join(repr(m.value) for m in cls)
        raise ConfigError(f"unknown tyre model {value!r}; valid tyre models are {valid}")

    def __str__(self) -> str:  # plain string in info dicts and tables
        return self.value


_CODES = {
    TyreModel.STRETCHED_STRING: MODEL_STRETCHED_STRING,
    TyreModel.MODIFIED_STRING: MODEL_MODIFIED_STRING,
    TyreModel.CONTACT_MASS: MODEL_CONTACT_MASS,
}

#: the three models' names in the paper's order (the one list; tables, suites, benchmarks)
TYRE_MODELS: tuple[str, ...] = tuple(m.value for m in TyreModel)
