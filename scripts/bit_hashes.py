"""Hashes of results that must not change by one bit: a check for changes of compiled code.

Ten ``simulate()`` runs (straight dry stops with the Bosch ABS for the three tyre models, a wet
stop without ABS, a snow turn, the R13-H split-mu test, a class B road with tone-ring sensors,
wet stops of the modified string with the non-default sigma* closures "implicit" and "explicit",
whose scalar paths the other runs do not reach: every trace array and metric) and env rollouts (``abs_gym/AbsBraking-v3``, 4,000 steps of random
actions from seed 3, the plant mixture and the contact mass alone; 300 steps of an 8-row
``AbsBrakingVectorEnv``), each as a short SHA-256::

    NUMBA_CACHE_DIR=$(mktemp -d) python scripts/bit_hashes.py new.json [ORDER]
    PYTHONPATH=<export of the reference tree> NUMBA_CACHE_DIR=$(mktemp -d) \
        python scripts/bit_hashes.py ref.json [ORDER]
    python scripts/bit_hashes.py compare ref.json new.json ...

ORDER: ``sim_first`` (default) or ``env_first`` (the compile order of the process), or
``sim_only`` / ``env_only`` (one half: run on one cache directory after the other half, to
check kernels that load what another process saved). The reference tree is a ``git archive``
of ``abs_gym`` and ``configs`` of the revision to compare with, put first on ``PYTHONPATH``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys

import gymnasium as gym
import numpy as np

import abs_gym
from abs_gym.params.road import RoadProfile
from abs_gym.params.transient import default_transient


def h_result(r):
    h = hashlib.sha256()
    for k in sorted(r.traces):
        h.update(k.encode())
        h.update(np.ascontiguousarray(np.asarray(r.traces[k], dtype=np.float64)).tobytes())
    for k in sorted(r.metrics):
        h.update(k.encode())
        h.update(repr(r.metrics[k]).encode())
    return h.hexdigest()[:16]


def sim_hashes():
    out = {}
    for m in ("stretched_string", "modified_string", "contact_mass"):
        out[f"straight_dry_bosch_{m}"] = h_result(
            abs_gym.simulate("straight", m, "dry", controller="bosch")
        )
    out["straight_wet_noabs_cm"] = h_result(abs_gym.simulate("straight", "contact_mass", "wet"))
    out["turn_snow_bosch_ms"] = h_result(
        abs_gym.simulate("turn", "modified_string", "snow", controller="bosch")
    )
    r = abs_gym.simulate("split_mu", "contact_mass", controller="bosch")
    h = hashlib.sha256()
    for k in sorted(r.metrics):
        h.update(k.encode())
        h.update(repr(r.metrics[k]).encode())
    for k in sorted(r.runs):
        v = r.runs[k]
        h.update(k.encode())
        h.update((h_result(v) if hasattr(v, "traces") else repr(v)).encode())
    out["r13h_split_mu_cm"] = h.hexdigest()[:16]
    out["classB_tone_ring_ss"] = h_result(
        abs_gym.simulate(
            "straight",
            "stretched_string",
            "dry",
            controller="bosch",
            road=RoadProfile("B", seed=3),
            sensor="tone_ring",
            seed=5,
        )
    )
    for mode in ("implicit", "explicit"):
        out[f"straight_wet_bosch_ms_sigma_{mode}"] = h_result(
            abs_gym.simulate(
                "straight",
                "modified_string",
                "wet",
                controller="bosch",
                transient=dataclasses.replace(default_transient(), sigma_star=mode),
            )
        )
    return out


def env_hashes():
    out = {}
    for kw in ({}, {"tyre_model": "contact_mass"}):
        env = gym.make("abs_gym/AbsBraking-v3", **kw)
        h = hashlib.sha256()
        obs, _ = env.reset(seed=3)
        h.update(np.asarray(obs).tobytes())
        rng = np.random.default_rng(0)
        n_reset = 0
        for _ in range(4000):
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            obs, r, te, tr, _ = env.step(a)
            h.update(np.asarray(obs).tobytes())
            h.update(np.float64(r).tobytes())
            if te or tr:
                n_reset += 1
                obs, _ = env.reset()
                h.update(np.asarray(obs).tobytes())
        out["env_v3_" + (kw.get("tyre_model") or "mixture")] = h.hexdigest()[:16] + f"/{n_reset}"
    # a vector env of mixed plants
    from abs_gym.envs.vector import AbsBrakingVectorEnv

    venv = AbsBrakingVectorEnv(8)
    obs, _ = venv.reset(seed=11)
    h = hashlib.sha256(np.asarray(obs).tobytes())
    rng = np.random.default_rng(1)
    for _ in range(300):
        a = rng.uniform(-1, 1, venv.action_space.shape).astype(np.float32)
        obs, r, te, tr, _ = venv.step(a)
        for v in (obs, r, te, tr):
            h.update(np.asarray(v).tobytes())
    out["venv8"] = h.hexdigest()[:16]
    return out


def compare(ref_path: str, paths: list[str]) -> int:
    """Print OK or the differing items of each JSON file against ``ref_path``; the number of
    files that differ."""
    ref = json.load(open(ref_path))
    bad = 0
    for f in paths:
        d = json.load(open(f))
        diff = [k for k in d if k != "abs_gym" and d[k] != ref.get(k)]
        print(f, "OK" if not diff else f"DIFF {diff}")
        bad += bool(diff)
    return bad


if __name__ == "__main__":
    if sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3:]))
    order = sys.argv[2] if len(sys.argv) > 2 else "sim_first"
    res = {"abs_gym": abs_gym.__file__}
    if order == "env_only":
        res.update(env_hashes())
    elif order == "sim_only":
        res.update(sim_hashes())
    elif order == "env_first":
        res.update(env_hashes())
        res.update(sim_hashes())
    else:
        res.update(sim_hashes())
        res.update(env_hashes())
    with open(sys.argv[1], "w") as f:
        json.dump(res, f, indent=1, sort_keys=True)
    print(json.dumps(res, indent=1, sort_keys=True))
