"""abs_gym: learning anti-lock brake controllers on a 14-DOF vehicle with transient tyres.

Public API (see README.md and docs/architecture.md):

* ``abs_gym.simulate(scenario, tyre_model, surface, controller=None, **overrides) -> Result``
* ``abs_gym.tyre``: ``read_tir``, ``steady_state``, ``relaxation_lengths``, ``run_rig`` ...
* the Gymnasium ids ``abs_gym/AbsBraking-v3`` (+ ``AbsBrakingStraight-v3``,
  ``AbsBrakingTurn-v3``: the learnable task as defaults; the ``-v2`` ids the same plant with
  the env class's defaults, the ``-v1`` and ``-v0`` ids older plants), registered on import.
"""

from abs_gym import _compile_notice
from abs_gym.errors import AbsGymError, ConfigError, SimulationError, TirFormatError
from abs_gym.params.enums import TyreModel

__version__ = "0.1.0"

_compile_notice.install()  # one line on stderr when this process compiles the kernels


def simulate(scenario, tyre_model, surface=None, controller=None, **overrides):
    """Run one of the paper's manoeuvres or a UN R13-H test (see
    :func:`abs_gym.sim.api.simulate`)."""
    from abs_gym.sim.api import simulate as _simulate

    return _simulate(scenario, tyre_model, surface, controller=controller, **overrides)


def __getattr__(name):
    if name == "Result":
        from abs_gym.sim.simulator import Result

        return Result
    raise AttributeError(f"module 'abs_gym' has no attribute {name!r}")


from abs_gym import envs as _envs  # noqa: E402, F401  (registers the env ids)

__all__ = [
    "AbsGymError",
    "ConfigError",
    "Result",
    "SimulationError",
    "TirFormatError",
    "TyreModel",
    "__version__",
    "simulate",
]
