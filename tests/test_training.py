"""train.py / agents.training: strict configs, CLI overrides, learner I/O, shaping, and (slow)
the training loop end to end: checkpoints, --resume, Ctrl-C, evaluation."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import train as train_cli
from abs_gym._paths import config_path
from abs_gym.errors import ConfigError
from agents.training import (
    PolicyIO,
    TrainConfig,
    build_hyperparams,
    load_policy_io,
    load_train_config,
    make_learner_vec_env,
    run_folder_of,
    teacher_actions,
)

ROOT = Path(__file__).resolve().parents[1]
FAST_ENV = dict(tyre_model="stretched_string", surface="dry", speed=10.0)

TINY_YAML = """
algo: ppo
total_timesteps: 2048
n_envs: 4
seed: 3
checkpoint_freq: 1024
env:
  tyre_model: stretched_string
  surface: dry
  manoeuvre: straight
  speed_range_kmh: [25, 35]
eval:
  freq: 1024
  episodes: 1
  surfaces: [dry]
  manoeuvres: [straight]
pretrain:
  method: oracle
  steps: 64
  iterations: 2
  epochs: 2
hyperparams:
  ppo:
    n_steps: 256
    batch_size: 256
    n_epochs: 2
    policy_kwargs:
      net_arch: [16, 16]
"""


# ---- configuration: fast --------------------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["default.yaml", "published.yaml", "published_v1.yaml", "dagger.yaml", "transfer.yaml"]
)
def test_shipped_configs_load_and_build(name):
    cfg = load_train_config(config_path("train", name))
    assert isinstance(cfg, TrainConfig)
    hp = build_hyperparams(cfg.algo, cfg.hyperparams)
    assert hp["policy"] == "MlpPolicy"
    for algo in ("sac", "td3"):  # every block of the file is valid for its algorithm
        c = load_train_config(config_path("train", name), algo=algo)
        build_hyperparams(algo, c.hyperparams)


def test_unknown_keys_name_the_closest(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("algo: ppo\ntotal_timestep: 10\n")
    with pytest.raises(ConfigError, match="total_timesteps"):
        load_train_config(p)
    p.write_text("env:\n  tyre_modle: random\n")
    with pytest.raises(ConfigError, match="tyre_model"):
        load_train_config(p)
    p.write_text("learner:\n  action: presure\n")
    with pytest.raises(ConfigError, match="pressure"):
        load_train_config(p)
    p.write_text("hyperparams:\n  ppo:\n    n_step: 64\n")
    with pytest.raises(ConfigError, match="n_steps"):
        build_hyperparams("ppo", load_train_config(p).hyperparams)
    p.write_text("hyperparams:\n  a2c: {}\n")
    with pytest.raises(ConfigError, match="a2c"):
        load_train_config(p)
    p.write_text("algo: sac\nenv:\n  action_mode: valve\n")
    with pytest.raises(ConfigError, match="continuous"):
        load_train_config(p)


def test_resolved_config_roundtrip(tmp_path):
    import yaml

    cfg = load_train_config(config_path("train", "default.yaml"), algo="sac", n_envs=5)
    p = tmp_path / "config.yaml"
    p.write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    assert load_train_config(p) == cfg


def test_cli_flags_override_yaml(tmp_path):
    argv = [
        "--algo",
        "sac",
        "--timesteps",
        "1234",
        "--n-envs",
        "3",
        "--seed",
        "7",
        "--train-tyre",
        "contact_mass",
        "--surface",
        "dry,snow",
        "--manoeuvre",
        "turn",
        "--out",
        str(tmp_path / "run"),
        "--device",
        "cpu",
    ]
    args, cfg, run_dir = train_cli.parse(argv)
    assert (cfg.algo, cfg.total_timesteps, cfg.n_envs, cfg.seed) == ("sac", 1234, 3, 7)
    assert cfg.env.tyre_model == "contact_mass"
    assert cfg.env.surface == "dry,snow"
    assert cfg.env.manoeuvre == "turn"
    assert run_dir == tmp_path / "run"
    assert args.device == "cpu"
    # the hyperparameter block follows the algorithm
    assert "buffer_size" in cfg.hyperparams
    # untouched values come from the YAML
    base = load_train_config(config_path("train", "default.yaml"))
    assert cfg.env.speed_range_kmh == base.env.speed_range_kmh
    with pytest.raises(SystemExit):
        train_cli.parse(["--algo", "a2c"])
    with pytest.raises(ConfigError, match="tyre_model"):
        _, cfg, _ = train_cli.parse(["--tyre-model", "contact_mas"])
        from abs_gym.envs.options import parse_tyre_models

        parse_tyre_models(cfg.env.tyre_model)


def test_default_is_from_scratch_and_pretrain_oracle_selects_dagger():
    """The default config: no oracle, no demonstrations, no privileged observation; the
    policy's env kwargs (action mode, decision period, slip scale) travel with the model."""
    _, cfg, _ = train_cli.parse([])
    assert cfg.pretrain.method == "none"
    assert cfg.env.action_mode == "slip_target"
    assert not cfg.env.extra.get("privileged", False)
    assert cfg.learner.action == "rate" and not cfg.learner.slip_features
    kw = cfg.env_kwargs()
    assert kw["shaping"] > 0 and kw["shaping_gamma"] == 1.0
    assert cfg.io.env["action_mode"] == "slip_target"
    assert cfg.io.env["decision_period"] == pytest.approx(0.01)
    assert "shaping" not in cfg.io.env and "reward_weights" not in cfg.io.env
    _, cfg, _ = train_cli.parse(["--pretrain", "oracle"])
    assert cfg.pretrain.method == "oracle" and cfg.pretrain.steps > 0
    assert cfg.env.action_mode == "pressure_rate"
    _, cfg, _ = train_cli.parse(
        ["--pretrain", "none", "--config", str(config_path("train", "dagger.yaml"))]
    )
    assert cfg.pretrain.method == "none"


def test_env_shaping_gamma_follows_the_algorithm(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text(
        "env:\n  action_mode: slip_target\n  extra: {shaping: 1.0}\nhyperparams:\n  ppo: {gamma: 0.9}\n"
    )
    assert load_train_config(p).env_kwargs()["shaping_gamma"] == 0.9


def test_resume_infers_run_folder_and_config(tmp_path):
    run = tmp_path / "r"
    ck = run / "checkpoints"
    ck.mkdir(parents=True)
    (ck / "model_1024_steps.zip").write_bytes(b"")
    assert run_folder_of(ck / "model_1024_steps.zip") == run
    (ck / "interrupted_5_steps").mkdir()
    assert run_folder_of(ck / "interrupted_5_steps") == run
    cfg = load_train_config(config_path("train", "default.yaml"), n_envs=2)
    import yaml

    (run / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    _, got, run_dir = train_cli.parse(["--resume", str(ck / "model_1024_steps.zip")])
    assert run_dir == run and got.n_envs == 2


# ---- learner I/O and shaping: fast --------------------------------------------------------


def test_policy_io_features_and_pressure_action():
    from abs_gym.envs import observation as ob

    io = PolicyIO(slip_features=True, action="pressure")
    obs = np.zeros((2, ob.N_OBS))
    v = 20.0
    obs[:, ob.O_VEST] = v * ob.S_SPEED
    omega = np.array([[v / 0.334] * 4, [0.9 * v / 0.334] * 4])
    obs[:, ob.O_OMEGA : ob.O_OMEGA + 4] = omega * ob.S_OMEGA
    f = io.observe(obs)
    assert f.shape == (2, ob.N_OBS + 4)
    np.testing.assert_allclose(f[0, -4:], 0.0, atol=1e-12)
    np.testing.assert_allclose(f[1, -4:], -0.1, atol=1e-12)
    np.testing.assert_array_equal(f[:, : ob.N_OBS], obs)
    # target pressure p_mid at a = 0: from 0 bar a full apply, at p_mid a hold
    a = np.zeros((2, 4))
    obs[1, ob.O_P : ob.O_P + 4] = io.p_mid * ob.S_P
    cmd = io.act(a, obs)
    np.testing.assert_allclose(cmd[0], 1.0)
    np.testing.assert_allclose(cmd[1], 0.0, atol=1e-6)
    rate = PolicyIO(slip_features=False, action="rate", rate_gain=2.0, rate_offset=0.5)
    np.testing.assert_allclose(rate.act(np.array([-1.0, -0.25, 0.0, 1.0]), obs[0]), [-1, 0, 0.5, 1])
    with pytest.raises(ConfigError, match="rate_offset"):
        PolicyIO(rate_offset=1.5)


def test_policy_io_saved_and_loaded(tmp_path):
    io = PolicyIO(slip_features=False, action="rate", rate_gain=2.0, rate_offset=0.9)
    (tmp_path / "policy_io.json").write_text(json.dumps(io.to_dict()))
    assert load_policy_io(tmp_path / "policy_io.json") == io
    assert load_policy_io(tmp_path / "missing.json") == PolicyIO(slip_features=False, action="rate")


def _learner_env(n=2, **kw):
    from stable_baselines3.common.vec_env import VecMonitor

    from abs_gym.envs.sb3 import make_sb3_vec_env

    base = make_sb3_vec_env(n, seed=0, **FAST_ENV)
    return base, make_learner_vec_env(VecMonitor(base), PolicyIO(), **kw)


def test_speed_potential_shaping_telescopes():
    """Shaped return = env return + shaping weight for an episode that ends at rest."""
    base, env = _learner_env(shaping=0.7)
    env.reset()
    ret = np.zeros(2)
    shaped = np.zeros(2)
    done_at = [None, None]
    a = np.full((2, 4), 0.3, dtype=np.float32)
    for _ in range(3000):
        env.step_async(a)
        obs, r, dones, infos = env.step_wait()
        shaped += np.where([d is None for d in done_at], r, 0.0)
        for i in np.nonzero(dones)[0]:
            if done_at[i] is None:
                done_at[i] = infos[i]
                ret[i] = infos[i]["episode_return"]
        if all(d is not None for d in done_at):
            break
    assert all(d is not None and d["stopped"] for d in done_at)
    np.testing.assert_allclose(shaped, ret + 0.7, atol=1e-4)


def test_teacher_labels_reproduce_the_oracle_command():
    """Inverting PolicyIO.act: the student's label gives the oracle's command."""
    from abs_gym.physics import state as S
    from agents.baselines import IdealSlipPolicy

    for io in (PolicyIO(action="pressure"), PolicyIO(action="rate", rate_gain=2, rate_offset=0.5)):
        from stable_baselines3.common.vec_env import VecMonitor

        from abs_gym.envs.sb3 import make_sb3_vec_env

        base = make_sb3_vec_env(3, seed=1, **FAST_ENV)
        env = make_learner_vec_env(VecMonitor(base), io)
        env.reset()
        core = base.core
        law = IdealSlipPolicy()
        for k in range(60):
            raw = env.raw_obs
            label = teacher_actions(core, io, raw)
            x = core.batch.X
            want = law.command(
                x[:, S.O_KAPPA : S.O_KAPPA + 4],
                core.kappa_peak,
                np.hypot(x[:, S.S_U], x[:, S.S_V])[:, None],
            )
            got = io.act(label, raw)
            if k > 5:  # pressure: a saturated command is reproduced as saturated
                np.testing.assert_allclose(got, want, atol=2e-3)
            env.step_async(label.astype(np.float32))
            env.step_wait()


# ---- the loop end to end: slow --------------------------------------------------------------


def _tiny_config(tmp_path) -> Path:
    p = tmp_path / "tiny.yaml"
    p.write_text(TINY_YAML)
    return p


@pytest.mark.slow
def test_train_checkpoint_resume_evaluate(tmp_path):
    from stable_baselines3 import PPO

    from agents.evaluate import benchmark_suite, evaluate_policy, load_sb3_policy

    cfg_file = _tiny_config(tmp_path)
    run = tmp_path / "run"
    rc = train_cli.main(
        ["--config", str(cfg_file), "--out", str(run), "--no-progress", "--timesteps", "2048"]
    )
    assert rc == 0
    for f in (
        "config.yaml",
        "final/model.zip",
        "final/vecnormalize.pkl",
        "final/policy_io.json",
        "best/model.zip",
        "best/vecnormalize.pkl",
        "pretrained/model.zip",
        "checkpoints/model_1024_steps.zip",
        "checkpoints/model_vecnormalize_1024_steps.pkl",
        "scores.md",
        "scores.csv",
        "scores.json",
        "eval_history.jsonl",
    ):
        assert (run / f).exists(), f
    assert list((run / "tb").rglob("events.out.tfevents*"))
    summary = json.loads((run / "summary.json").read_text())
    assert summary["num_timesteps"] == 2048 and summary["pretrain_env_steps"] == 2 * 64 * 4
    rows = json.loads((run / "scores.json").read_text())
    assert {r["policy"] for r in rows} == {"learned", "bosch", "ideal_slip"}

    # resume from the last checkpoint (saved during the 2nd rollout, after the 1st update):
    # counter, optimizer state and statistics continue
    ck = run / "checkpoints" / "model_2048_steps.zip"
    m0 = PPO.load(str(ck))
    assert m0.num_timesteps == 2048
    opt_state = m0.policy.optimizer.state_dict()["state"]
    assert opt_state, "the checkpoint holds the Adam moments"
    with open(run / "checkpoints" / "model_vecnormalize_2048_steps.pkl", "rb") as f:
        import pickle

        vn0 = pickle.load(f)
    rc = train_cli.main(["--resume", str(ck), "--timesteps", "3072", "--no-progress"])
    assert rc == 0
    m1 = PPO.load(str(run / "final" / "model.zip"))
    assert m1.num_timesteps == 3072
    steps0 = float(next(iter(opt_state.values()))["step"])
    steps1 = float(next(iter(m1.policy.optimizer.state_dict()["state"].values()))["step"])
    assert steps1 > steps0  # Adam continued from the checkpoint's moments and step count
    with open(run / "final" / "vecnormalize.pkl", "rb") as f:
        vn1 = pickle.load(f)
    assert vn1.obs_rms.count > vn0.obs_rms.count  # statistics continued, not restarted
    # the model evaluates through the public loader
    pol = load_sb3_policy(run / "final")
    out = evaluate_policy(pol, benchmark_suite(1, ["stretched_string"], ["dry"], ["straight"]))
    assert np.isfinite(out[0]["braking_distance_m"])


def test_background_evaluation_is_the_in_process_one(tmp_path, monkeypatch):
    """``eval.background``: the periodic evaluations and the final table's baselines run in a
    second process beside the training; the run (evaluation history, kept model, final table)
    is the one evaluated in process. (The final table cut to two cells, for time; the worker
    scores the second.)"""
    import dataclasses

    import agents.training as tr
    from agents.evaluate import benchmark_suite

    monkeypatch.setattr(
        tr,
        "_final_suite",
        lambda episodes: benchmark_suite(
            1, ["stretched_string", "contact_mass"], ["dry"], ["straight"]
        ),
    )
    base = load_train_config(_tiny_config(tmp_path), total_timesteps=2048)
    base = dataclasses.replace(
        base,
        pretrain=dataclasses.replace(base.pretrain, method="none"),
        env=dataclasses.replace(base.env, speed_range_kmh=(15.0, 20.0)),
        eval=dataclasses.replace(base.eval, speed_kmh=(15.0, 20.0)),
    )
    runs = {}
    for bg in (False, True):
        cfg = dataclasses.replace(base, eval=dataclasses.replace(base.eval, background=bg))
        run = tmp_path / f"run{bg}"
        tr.train(cfg, run, progress_bar=False, log=lambda s: None)
        hist = [json.loads(x) for x in (run / "eval_history.jsonl").read_text().splitlines()]
        runs[bg] = (
            hist,
            json.loads((run / "best" / "eval.json").read_text()),
            json.loads((run / "scores.json").read_text()),
        )
        assert not (run / "eval_snapshots").exists()
    assert [h["num_timesteps"] for h in runs[True][0]] == [0, 1024, 2048]
    assert [r["policy"] for r in runs[True][2]] == ["learned"] * 2 + ["bosch"] * 2 + [
        "ideal_slip"
    ] * 2
    assert runs[True] == runs[False]


@pytest.mark.slow
def test_ctrl_c_saves_a_checkpoint(tmp_path):
    cfg_file = _tiny_config(tmp_path)
    run = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "train.py"),
            "--config",
            str(cfg_file),
            "--out",
            str(run),
            "--timesteps",
            "10000000",
            "--no-progress",
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        t0 = time.time()
        while not (run / "checkpoints" / "model_1024_steps.zip").exists():
            assert proc.poll() is None, proc.stdout.read()
            assert time.time() - t0 < 300
            time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        # generous: a signal is handled when the interpreter regains control, and on a cold numba
        # cache the kernels compiling at that moment (~1 min idle, several under load) come first
        out, _ = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out
    saved = list((run / "checkpoints").glob("interrupted_*_steps"))
    assert len(saved) == 1, out
    assert (saved[0] / "model.zip").exists() and (saved[0] / "vecnormalize.pkl").exists()
    steps = int(saved[0].name.split("_")[1])
    assert steps >= 1024
    assert f"--resume {saved[0]}" in out


def test_speed_observer_tracks_the_true_speed():
    """Accelerometer + wheel-speed observer: within 0.1 m/s of the true speed above 5 m/s while
    all four wheels slip (where the env's fastest-wheel estimate is ~0.7 m/s low)."""
    import gymnasium as gym

    from agents.baselines import IdealSlipPolicy

    io = PolicyIO(speed_observer=True)
    # the first release's plant, on which the observer's bound was measured
    env = gym.make("abs_gym/AbsBraking-v0", tyre_model="contact_mass", surface="wet")
    obs, _ = env.reset(seed=0)
    pol = IdealSlipPolicy()
    pol.reset(env)
    v_hat = io.observer_init(obs)
    err_obs, err_env = [], []
    for _ in range(4000):
        a, _ = pol.predict(obs)
        obs, _, te, tr, _ = env.step(a)
        v_hat = io.observer_step(v_hat, obs)
        v = env.unwrapped.truth()["speed"]
        if v > 5.0:
            err_obs.append(abs(v_hat[0] - v))
            err_env.append(abs(obs[17] * 64.0 - v))
        if te or tr:
            break
    assert max(err_obs) < 0.1
    assert np.mean(err_env) > 0.3  # the reason for the observer
    f = io.observe(obs, v_hat)
    assert f.shape == (io.n_obs(obs.shape[0]),) and f[-1] == pytest.approx(v_hat[0] / 64.0)
    with pytest.raises(ValueError, match="v_hat"):
        io.observe(obs)


def test_learner_env_valve_mode_passes_discrete_actions():
    from stable_baselines3.common.vec_env import VecMonitor

    from abs_gym.envs.sb3 import make_sb3_vec_env

    base = make_sb3_vec_env(2, seed=0, action_mode="valve", **FAST_ENV)
    env = make_learner_vec_env(VecMonitor(base), PolicyIO(action="rate"))
    env.reset()
    env.step_async(np.array([[0, 0, 0, 0], [2, 2, 2, 2]]))
    env.step_wait()
    np.testing.assert_array_equal(base.core.CMD, [[-1, -1, -1, -1], [1, 1, 1, 1]])


# ---- the validation criterion that keeps best/ ----------------------------------------------


def _val_rows(dists, policy="learned"):
    cells = [("stretched_string", "dry", "straight"), ("stretched_string", "snow", "turn")]
    return [
        {
            "policy": policy,
            "tyre_model": t,
            "surface": s,
            "manoeuvre": m,
            "braking_distance_m": d,
            "friction_limit_ratio": 0.9,
            "max_lateral_deviation_m": 1.0,
        }
        for (t, s, m), d in zip(cells, dists, strict=True)
    ]


def test_validation_scores_total_and_worst_cell():
    from agents.scores import entry_score, validation_scores

    sc = validation_scores(_val_rows([20.0, 110.0]), _val_rows([25.0, 100.0], "bosch"))
    assert sc["distance_vs_bosch"] == pytest.approx(130.0 / 125.0)
    assert sc["worst_cell_vs_bosch"] == pytest.approx(1.1)
    assert sc["cells_vs_bosch"]["stretched_string/dry/straight"] == pytest.approx(0.8)
    with pytest.raises(ValueError, match="differ"):
        validation_scores(_val_rows([20.0, 110.0])[:1], _val_rows([25.0, 100.0], "bosch"))
    # entries written before the criterion existed rank by the total ratio
    assert entry_score({"distance_vs_bosch": 0.9}) == 0.9
    assert entry_score({"distance_vs_bosch": 0.9, "score": 1.2}) == 1.2


def test_eval_criterion_is_checked(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text(TINY_YAML.replace("  episodes: 1\n", "  episodes: 1\n  criterion: worst_cell\n"))
    assert load_train_config(p).eval.criterion == "worst_cell"
    assert load_train_config(config_path("train/published.yaml")).eval.criterion == "total"
    p.write_text(TINY_YAML.replace("  episodes: 1\n", "  episodes: 1\n  criterion: mean\n"))
    with pytest.raises(ConfigError, match="eval.criterion must be one of total, worst_cell"):
        load_train_config(p)


@pytest.mark.parametrize(
    "criterion, kept", [("total", [0, 1]), ("worst_cell", [0, 2])], ids=["total", "worst_cell"]
)
def test_eval_callback_keeps_best_by_criterion(tmp_path, monkeypatch, criterion, kept):
    """Three evaluations: the 2nd has the best total but fails the snow turn (1.04 x Bosch), the
    3rd is a little longer in total and no cell longer than Bosch: ``total`` keeps the 2nd,
    ``worst_cell`` the 3rd."""
    import dataclasses
    from types import SimpleNamespace

    import agents.callbacks as cb_mod

    bosch = _val_rows([25.0, 100.0], "bosch")
    learned = iter([_val_rows([25.0, 100.0]), _val_rows([18.0, 104.0]), _val_rows([24.0, 99.0])])
    saved = []
    monkeypatch.setattr(
        cb_mod,
        "evaluate_policy",
        lambda pol, suite, env_kwargs: bosch if pol == "bosch" else next(learned),
    )
    monkeypatch.setattr(cb_mod, "summarise", lambda rows: rows)
    monkeypatch.setattr(cb_mod, "SB3Policy", lambda *a, **k: "learned")
    monkeypatch.setattr(
        cb_mod, "save_model", lambda model, folder: saved.append(model.num_timesteps)
    )
    cfg = load_train_config(_tiny_config(tmp_path))
    cfg = dataclasses.replace(cfg, eval=dataclasses.replace(cfg.eval, criterion=criterion))
    (tmp_path / "run" / "best").mkdir(parents=True)
    cb = cb_mod.BoschEvalCallback(cfg, tmp_path / "run")
    model = SimpleNamespace(num_timesteps=0, logger=SimpleNamespace(record=lambda *a: None))
    model.get_env = lambda: None
    cb.init_callback(model)
    for n in (0, 1, 2):
        model.num_timesteps = cb.num_timesteps = n
        cb._evaluate()
    assert saved == kept
    hist = [
        json.loads(x) for x in (tmp_path / "run" / "eval_history.jsonl").read_text().splitlines()
    ]
    assert [h["criterion"] for h in hist] == [criterion] * 3
    assert hist[1]["worst_cell_vs_bosch"] == pytest.approx(1.04)
    assert (
        json.loads((tmp_path / "run" / "best" / "eval.json").read_text())["num_timesteps"]
        == kept[-1]
    )
    # a resumed callback continues from the best score of its criterion
    assert cb_mod.BoschEvalCallback(cfg, tmp_path / "run").best == pytest.approx(cb.best)
