"""A trained policy as a deployable controller: one ONNX graph from the env's observation to its
action (docs/deploy.md).

    python -m agents.export --policy agents/pretrained/ppo_slip_published --onnx out.onnx
    python -m agents.export --policy P --onnx out.onnx --check 2000 --bench 20000

The graph is what :class:`agents.sb3_policy.SB3Policy` computes for one decision, with nothing
left outside: the :class:`~agents.policy_io.PolicyIO` features (the slip features), the
VecNormalize observation statistics ``clip((o - mean) / sqrt(var + eps), -clip_obs, clip_obs)``
(folded in as constants, in float64 as VecNormalize computes them), the network's deterministic
action (the Gaussian's mean for PPO / A2C, SAC's squashed mean, TD3's actor), SB3's clipping to
the action space and the PolicyIO action mapping (``rate`` or ``pressure``). Input
``observation``: float64 ``[batch, n_obs]``, the env's observation as it is; output ``action``:
float32 ``[batch, channels]``, the env's action. The model's metadata holds the PolicyIO record
(``policy_io``: env kwargs and action semantics), so :class:`OnnxPolicy` checks the env it is run
in as the SB3 policy does.

Not exportable (ConfigError): the PolicyIO speed observer and recurrent policies (a state across
decisions) and the valve mode's discrete actions.

Needs the optional extra ``export`` (``pip install -e ".[export]"``: onnx, onnxruntime); torch
exports the graph (its TorchScript-based exporter, ``dynamo=False``: it needs no further
package). docs/deploy.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np

from abs_gym.envs import observation as ob
from abs_gym.errors import ConfigError
from agents.policy_io import P_BAND, P_REF, PolicyIO

OPSET = 17
INPUT = "observation"
OUTPUT = "action"
#: the ECU period the inference time is compared with [s]
ECU_PERIOD = 2.0e-3


def _need(module: str):
    try:
        return __import__(module)
    except ImportError:
        raise ConfigError(
            f'agents.export needs {module!r}: pip install -e ".[export]" (onnx, onnxruntime)'
        ) from None


def controller_module(policy):
    """The torch module of ``policy`` (an :class:`~agents.sb3_policy.SB3Policy`): raw env
    observation (float64) -> env action (float32), deterministic (module docstring)."""
    import torch
    from gymnasium import spaces

    io: PolicyIO = policy.io
    if io.speed_observer:
        raise ConfigError(
            "the PolicyIO speed observer keeps a state across decisions: not exportable as one "
            "stateless graph"
        )
    if getattr(policy, "recurrent", False):
        raise ConfigError(
            "a recurrent policy (RecurrentPPO) keeps its LSTM state across decisions: not "
            "exportable as one stateless graph"
        )
    model = policy.model
    space = model.action_space
    if not isinstance(space, spaces.Box):
        raise ConfigError(f"only Box action spaces are exportable, not {space}")
    vn = policy.vecnorm
    norm = vn is not None and vn.norm_obs
    net = model.policy
    net.set_training_mode(False)
    low = torch.as_tensor(space.low, dtype=torch.float32)
    high = torch.as_tensor(space.high, dtype=torch.float32)
    squash = bool(getattr(net, "squash_output", False))
    n_ch = int(space.shape[0])

    class Controller(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.net = net
            if norm:
                self.register_buffer("mean", torch.as_tensor(vn.obs_rms.mean, dtype=torch.float64))
                std = np.sqrt(vn.obs_rms.var + vn.epsilon)
                self.register_buffer("std", torch.as_tensor(std, dtype=torch.float64))
            self.register_buffer("low", low)
            self.register_buffer("high", high)

        def forward(self, obs):
            o = obs
            if io.slip_features:
                omega = obs[:, ob.O_OMEGA : ob.O_OMEGA + 4] / ob.S_OMEGA
                v = torch.clamp(obs[:, ob.O_VEST : ob.O_VEST + 1] / ob.S_SPEED, min=1.0)
                slip = torch.clamp(omega * io.r_nominal / v - 1.0, -2.0, 2.0)
                o = torch.cat([obs, slip], dim=1)
            if norm:
                o = torch.clamp((o - self.mean) / self.std, -vn.clip_obs, vn.clip_obs)
            a = self.net._predict(o.float(), deterministic=True)
            if squash:
                a = self.low + 0.5 * (a + 1.0) * (self.high - self.low)
            else:
                a = torch.maximum(torch.minimum(a, self.high), self.low)
            a = a.double()
            if io.action == "rate":
                cmd = torch.clamp(io.rate_gain * a + io.rate_offset, -1.0, 1.0)
            else:  # "pressure": log-spaced target caliper pressure, proportional loop
                p = obs[:, ob.O_P : ob.O_P + n_ch] / ob.S_P
                if n_ch == 3:
                    rear = torch.minimum(obs[:, ob.O_P + 2], obs[:, ob.O_P + 3]) / ob.S_P
                    p = torch.cat([p[:, :2], rear[:, None]], dim=1)
                ratio = math.log(P_REF / io.p_mid)
                target = io.p_mid * torch.exp(ratio * torch.clamp(a, -1.0, 1.0))
                cmd = torch.clamp((target - p) / P_BAND, -1.0, 1.0)
            return cmd.float()

    return Controller().eval()


def export_onnx(policy, path: str | Path, opset: int = OPSET) -> Path:
    """Write ``policy`` (a path or an SB3Policy) as an ONNX controller to ``path``."""
    import torch

    onnx = _need("onnx")
    from agents.sb3_policy import load_sb3_policy

    pol = load_sb3_policy(policy) if isinstance(policy, (str, Path)) else policy
    if not hasattr(pol, "model"):
        raise ConfigError(f"{policy!r} is not a trained SB3 policy (nothing to export)")
    module = controller_module(pol)
    n_obs = int((pol.semantics or {}).get("observation_size", ob.obs_size(False)))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    dummy = torch.zeros((1, n_obs), dtype=torch.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(
            module,
            (dummy,),
            str(path),
            input_names=[INPUT],
            output_names=[OUTPUT],
            dynamic_axes={INPUT: {0: "batch"}, OUTPUT: {0: "batch"}},
            opset_version=opset,
            dynamo=False,
        )
    m = onnx.load(str(path))
    meta = {
        "policy_io": json.dumps(pol.io.to_dict()),
        "env_kwargs": json.dumps(pol.env_kwargs),
        "semantics": json.dumps(pol.semantics or {}),
        "source": str(getattr(pol, "name", "policy")),
    }
    for k, v in meta.items():
        entry = m.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.checker.check_model(m)
    onnx.save(m, str(path))
    return path


class OnnxPolicy:
    """An exported controller run with onnxruntime (one thread), as a policy of the single env
    (``reset(env)``, ``predict(obs)``; ``env_kwargs`` and ``semantics`` from the model's
    metadata, checked at ``reset(env)`` like :class:`~agents.sb3_policy.SB3Policy`)."""

    action_mode = "continuous"

    def __init__(self, path: str | Path, name: str | None = None, threads: int = 1):
        ort = _need("onnxruntime")
        path = Path(path)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(
            str(path), sess_options=opts, providers=["CPUExecutionProvider"]
        )
        meta = self.session.get_modelmeta().custom_metadata_map
        self.name = name or path.stem
        self.env_kwargs = json.loads(meta.get("env_kwargs", "{}"))
        self.semantics = json.loads(meta.get("semantics", "{}")) or None

    def reset(self, env=None) -> None:
        if env is not None and self.semantics is not None:
            from abs_gym.envs.core import semantics_differences

            u = getattr(env, "unwrapped", env)
            if hasattr(u, "action_semantics"):
                diff = semantics_differences(self.semantics, u.action_semantics())
                if diff:
                    raise ConfigError(
                        f"controller {self.name!r} was exported from a policy trained in an env "
                        f"whose action / observation meant something else: {'; '.join(diff)}"
                    )

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions ``[batch, channels]`` for observations ``[batch, n_obs]``."""
        o = np.ascontiguousarray(obs, dtype=np.float64)
        return self.session.run([OUTPUT], {INPUT: o})[0]

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        o = np.asarray(obs, dtype=np.float64)
        one = o.ndim == 1
        a = self.act(o[None] if one else o)
        return (a[0] if one else a), state


def load_onnx_policy(path: str | Path, name: str | None = None) -> OnnxPolicy:
    return OnnxPolicy(path, name=name)


# ---- checks and timing ---------------------------------------------------------------------


def sample_observations(policy, n: int, seed: int = 0) -> np.ndarray:
    """``n`` observations the policy meets: its own episodes in its env (random tyre model,
    surface, manoeuvre and speed; the actions of the policy itself)."""
    env = policy.make_env(
        tyre_model="random", surface="random", manoeuvre="random", speed=(50 / 3.6, 120 / 3.6)
    )
    out = []
    k = 0
    while len(out) < n:
        obs, _ = env.reset(seed=seed + k)
        policy.reset(env)
        k += 1
        while len(out) < n:
            out.append(obs)
            a, _ = policy.predict(obs)
            obs, _, te, tr, _ = env.step(a)
            if te or tr:
                break
    return np.asarray(out)


def compare(policy, onnx_policy: OnnxPolicy, obs: np.ndarray) -> float:
    """Largest |action difference| between the SB3 policy and the ONNX controller on ``obs``."""
    ref = np.stack([policy.predict(o)[0] for o in obs]).astype(np.float64)
    got = onnx_policy.act(obs).astype(np.float64)
    return float(np.max(np.abs(ref - got)))


def time_per_decision(fn, obs: np.ndarray, repeat: int) -> np.ndarray:
    """Wall times [s] of ``fn(one observation)`` over ``repeat`` calls (after 200 warm-up)."""
    one = [o[None] for o in obs]
    for i in range(200):
        fn(one[i % len(one)])
    t = np.empty(repeat)
    pc = time.perf_counter
    for i in range(repeat):
        o = one[i % len(one)]
        t0 = pc()
        fn(o)
        t[i] = pc() - t0
    return t


def _describe(name: str, t: np.ndarray) -> str:
    us = t * 1e6
    return (
        f"{name}: median {np.median(us):.1f} us, mean {us.mean():.1f} us, "
        f"p99 {np.percentile(us, 99):.1f} us, max {us.max():.1f} us per decision; "
        f"median = {np.median(t) / ECU_PERIOD:.4f} x the 2 ms ECU period; "
        f"{int((t > ECU_PERIOD).sum())} of {t.size} decisions longer than it"
    )


def _cpu_name() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else platform.processor()."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m agents.export", description=__doc__.split("\n")[0])
    ap.add_argument("--policy", required=True, help="a trained SB3 policy (folder or model.zip)")
    ap.add_argument("--onnx", required=True, help="the ONNX file to write")
    ap.add_argument("--opset", type=int, default=OPSET)
    ap.add_argument(
        "--check", type=int, default=0, metavar="N",
        help="compare the ONNX actions with the SB3 policy's on N observations of its episodes",
    )  # fmt: skip
    ap.add_argument(
        "--bench", type=int, default=0, metavar="N",
        help="time N single-observation decisions (onnxruntime, 1 thread; SB3 predict beside it)",
    )  # fmt: skip
    return ap


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    from agents.sb3_policy import load_sb3_policy

    pol = load_sb3_policy(a.policy)
    path = export_onnx(pol, a.onnx, opset=a.opset)
    print(f"wrote {path} ({path.stat().st_size} bytes); input {INPUT!r} float64, output {OUTPUT!r}")
    oxp = OnnxPolicy(path)
    if a.check or a.bench:
        obs = sample_observations(pol, max(a.check, min(a.bench, 2000), 1))
    if a.check:
        print(f"largest |action difference| ONNX vs SB3 on {a.check} observations: "
              f"{compare(pol, oxp, obs[: a.check]):.3g}")  # fmt: skip
    if a.bench:
        import torch

        torch.set_num_threads(1)
        print(f"machine: {platform.machine()} {_cpu_name()}, {os.cpu_count()} logical CPUs, "
              f"{platform.python_implementation()} {platform.python_version()}; "
              f"onnxruntime 1 thread, torch {torch.__version__} 1 thread")  # fmt: skip
        print(_describe("onnxruntime", time_per_decision(oxp.act, obs, a.bench)))
        sb3 = time_per_decision(lambda o: pol.predict(o[0]), obs, a.bench)
        print(_describe("SB3Policy.predict (the evaluation's path)", sb3))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
