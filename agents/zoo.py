"""Models trained with RL Baselines3 Zoo, scored on the benchmark like ``train.py``'s.

``python -m rl_zoo3.train --algo ppo --env abs_gym/AbsBraking-v3 --gym-packages abs_gym
--conf-file configs/train/zoo.yml`` writes ``logs/ppo/abs_gym-AbsBraking-v3_<n>/`` with the
final model ``abs_gym-AbsBraking-v3.zip``, the Zoo's ``best_model.zip`` and the folder
``abs_gym-AbsBraking-v3/`` (``vecnormalize.pkl``, ``args.yml``, ``config.yml``). The Zoo's
own evaluation is the mean episode reward; ``python -m agents.evaluate --policy <that folder>``
(or the path of one of its ``.zip``) scores the model per tyre model x surface x manoeuvre
against Bosch and the oracle, with the env options of the id it was trained on (the id's
registered defaults and the Zoo's ``--env-kwargs``) that fix the meaning of its action.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from abs_gym.errors import ConfigError
from agents.config import POLICY_ENV_KEYS
from agents.policy_io import PolicyIO
from agents.sb3_policy import SB3Policy, env_semantics, load_model, load_vecnormalize


class _ZooArgsLoader(yaml.SafeLoader):
    """Safe YAML loader for the Zoo's args.yml (an OrderedDict dump, no other Python tags)."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return {k: v for k, v in pairs}


_ZooArgsLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict
)


def zoo_run(path: str | Path) -> tuple[Path, Path] | None:
    """``(model zip, env folder)`` if ``path`` is a Zoo run folder (its final model) or a
    ``.zip`` in one; else None."""
    p = Path(path)
    folder = p.parent if p.suffix == ".zip" else p
    if not folder.is_dir():
        return None
    envs = [d for d in folder.iterdir() if d.is_dir() and (d / "args.yml").exists()]
    if len(envs) != 1:
        return None
    env_dir = envs[0]
    model = p if p.suffix == ".zip" else folder / f"{env_dir.name}.zip"
    return (model, env_dir) if model.exists() else None


def zoo_env_kwargs(env_dir: Path) -> tuple[str, dict[str, Any]]:
    """The env id of a Zoo run and the env options it trained with (the id's registered
    defaults updated by the Zoo's ``--env-kwargs``)."""
    import abs_gym  # noqa: F401 - registers the env ids
    from abs_gym.envs import ENV_IDS

    args = yaml.load((env_dir / "args.yml").read_text(), Loader=_ZooArgsLoader)
    env_id = args.get("env")
    if env_id not in ENV_IDS:
        raise ConfigError(f"{env_dir}: the Zoo trained on {env_id!r}, not an abs_gym env id")
    kw = dict(ENV_IDS[env_id])
    kw.update(args.get("env_kwargs") or {})
    return env_id, kw


def load_zoo_policy(path: str | Path, name: str | None = None) -> SB3Policy:
    """The model of a Zoo run (see the module docstring) as a policy of the single env."""
    found = zoo_run(path)
    if found is None:
        raise ConfigError(f"{path} is not an RL Zoo run folder (or a model .zip in one)")
    model_file, env_dir = found
    env_id, kw = zoo_env_kwargs(env_dir)
    from abs_gym.envs import ENV_ID, plant_version

    if plant_version(env_id) != plant_version(ENV_ID):
        raise ConfigError(
            f"{env_id}: the benchmark scores on the current plant ({ENV_ID}); a policy of "
            "another plant version is not comparable"
        )
    model = load_model(model_file)
    vecnorm = load_vecnormalize(env_dir / "vecnormalize.pkl")
    env = {k: v for k, v in kw.items() if k in POLICY_ENV_KEYS or k == "action_mode"}
    # the Zoo saves the id and its env kwargs: the action semantics follow from them
    io = PolicyIO(slip_features=False, action="rate", env=env, semantics=env_semantics(env))
    return SB3Policy(model, vecnorm, name=name or f"zoo_{model_file.stem}", io=io)
