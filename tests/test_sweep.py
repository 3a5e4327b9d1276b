"""agents.sweep: strict sweep configs, the trial's train config, the seed aggregation, and (slow,
with the ``[ray]`` extra) a two-trial sweep on a local Ray and an interrupted-and-resumed one."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from abs_gym.errors import ConfigError
from agents.sweep import (
    SweepConfig,
    load_sweep_config,
    seed_table,
    set_dotted,
    train_config_file,
    trial_train_data,
    validate,
    variant_of,
)
from agents.training import load_train_config

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = sorted((ROOT / "configs" / "sweep").glob("*.yaml"))
HAS_RAY = importlib.util.find_spec("ray") is not None and importlib.util.find_spec("optuna")
needs_ray = pytest.mark.skipif(
    not HAS_RAY, reason='Ray Tune / Optuna not installed (pip install -e ".[ray]")'
)


def _sweep(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "sweep.yaml"
    f.write_text(text)
    return f


# ---- configuration (no Ray needed) ----------------------------------------------------------


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_shipped_sweeps_load_and_validate(path, tmp_path):
    from abs_gym.params.loading import read_yaml

    sweep = load_sweep_config(path)
    if "recurrent_ppo" in sweep.grid.get("algo", ()):
        pytest.importorskip("sb3_contrib", reason='recurrent_ppo: pip install -e ".[contrib]"')

    validate(sweep, read_yaml(train_config_file(sweep, path)), tmp_path / "v")
    assert sweep.n_trials >= len(sweep.seeds)


def test_seeds_sweep_is_the_published_config_on_three_seeds(tmp_path):
    from abs_gym.params.loading import read_yaml

    sweep = load_sweep_config(ROOT / "configs" / "sweep" / "seeds.yaml")
    assert list(sweep.seeds) == [0, 1, 2] and sweep.n_trials == 3
    base = read_yaml(train_config_file(sweep))
    published = load_train_config(ROOT / "configs" / "train" / "published.yaml")
    for s in sweep.seeds:
        data = trial_train_data(base, sweep, {"seed": s})
        f = tmp_path / f"s{s}.yaml"
        import yaml

        f.write_text(yaml.safe_dump(data))
        cfg = load_train_config(f)
        assert cfg.seed == s
        # the only change: the env batch serial (one core per trial; bit-identical to prange)
        assert cfg.env.extra["parallel"] is False
        assert cfg.hyperparams == published.hyperparams
        assert cfg.total_timesteps == published.total_timesteps
        assert cfg.eval.seed not in sweep.seeds  # validation seeds distinct from training seeds


def test_unknown_sweep_key_names_the_closest(tmp_path):
    f = _sweep(tmp_path, "name: x\nseed: [0, 1]\n")
    with pytest.raises(ConfigError, match="did you mean 'seeds'"):
        load_sweep_config(f)


def test_misspelt_train_key_fails_before_launch(tmp_path):
    from abs_gym.params.loading import read_yaml

    f = _sweep(tmp_path, "name: x\noverrides: {total_timestep: 10}\n")
    sweep = load_sweep_config(f)
    with pytest.raises(ConfigError, match="total_timesteps"):
        validate(sweep, read_yaml(train_config_file(sweep)), tmp_path / "v")
    f = _sweep(tmp_path, "name: x\ngrid: {hyperparams.ppo.learning_rat: [1.0e-4]}\n")
    sweep = load_sweep_config(f)
    with pytest.raises(ConfigError, match="learning_rate"):
        validate(sweep, read_yaml(train_config_file(sweep)), tmp_path / "v")


@pytest.mark.parametrize(
    "text, match",
    [
        ("name: x\nseeds: [0, 0]\n", "distinct"),
        ("name: x\nseeds: []\n", "distinct"),
        ("name: a/b\n", "folder name"),
        ("name: x\ngrid: {seed: [1, 2]}\n", "seeds"),
        ("name: x\ngrid: {hyperparams.ppo.gamma: []}\n", "non-empty"),
        ("name: x\nresources_per_trial: {cpus: 1}\n", "did you mean 'cpu'"),
        (
            "name: x\ngrid: {hyperparams.ppo.gamma: [0.9]}\n"
            "search: {space: {hyperparams.ppo.n_epochs: {choice: [5]}}}\n",
            "cannot be combined",
        ),
        ("name: x\nsearch: {space: {a: {normal: [0, 1]}}}\n", "did you mean"),
        ("name: x\nsearch: {space: {a: {loguniform: [0, 1]}}}\n", "lo > 0"),
        ("name: x\nsearch: {space: {a: {uniform: [2, 1]}}}\n", "lo < hi"),
        ("name: x\nsearch: {metric: reward, space: {a: {choice: [1]}}}\n", "search.metric"),
        ("name: x\nsearch: {space: {}}\n", "empty"),
        ("name: x\ntrain_sets: [{env.surface: dry}]\n", "name"),
    ],
)
def test_bad_sweep_configs_are_rejected(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_sweep_config(_sweep(tmp_path, text))


def test_trial_train_data_applies_overrides_in_order():
    sweep = SweepConfig(
        name="x",
        overrides={"total_timesteps": 100, "env.surface": "wet"},
        seeds=(4, 5),
        train_sets=({"name": "cm", "env.tyre_model": "contact_mass", "env.surface": "snow"},),
    )
    base = {"algo": "ppo", "env": {"surface": "dry"}, "hyperparams": {"ppo": {"gamma": 0.9}}}
    d = trial_train_data(base, sweep, {"seed": 5, "train_set": "cm", "hyperparams.ppo.gamma": 0.97})
    assert d["seed"] == 5 and d["total_timesteps"] == 100
    assert d["env"] == {
        "surface": "snow",
        "tyre_model": "contact_mass",
    }  # train set after overrides
    assert d["hyperparams"]["ppo"]["gamma"] == 0.97
    assert base["env"] == {"surface": "dry"}  # the base is not modified
    # a search repeat: the Repeater's trial index picks the seed
    assert trial_train_data(base, sweep, {"__trial_index__": 1})["seed"] == 5


def test_set_dotted_refuses_to_descend_into_a_value():
    d = {"a": 1}
    with pytest.raises(ConfigError, match="not a mapping"):
        set_dotted(d, "a.b", 2)
    set_dotted(d, "c.d", [1])
    assert d == {"a": 1, "c": {"d": [1]}}


def _rows(policy, dist, lat=0.0):
    rows = []
    for (tm, s, m), v in dist.items():
        rows.append(
            {
                "policy": policy,
                "tyre_model": tm,
                "surface": s,
                "manoeuvre": m,
                "braking_distance_m": v,
                "max_lateral_deviation_m": lat,
            }
        )
    return rows


def test_seed_table_mean_and_sample_sd_per_cell():
    cells = [
        ("contact_mass", "dry", "straight"),
        ("contact_mass", "dry", "turn"),
        ("stretched_string", "snow", "straight"),
    ]
    bosch = {c: 30.0 for c in cells}
    oracle = {c: 28.0 for c in cells}
    learned = [[27.0, 31.0, 29.5], [28.0, 32.0, 29.0], [29.0, 33.0, 30.5]]  # per seed
    runs = []
    for seed_vals in learned:
        rows = _rows("learned", dict(zip(cells, seed_vals, strict=True)), lat=0.2)
        rows += _rows("bosch", bosch, lat=0.5) + _rows("ideal_slip", oracle)
        runs.append(rows)
    tab = seed_table(runs)
    by = {(c["tyre_model"], c["surface"], c["manoeuvre"]): c for c in tab["cells"]}
    for j, c in enumerate(cells):
        vals = np.array([s[j] for s in learned])
        assert by[c]["learned_mean_m"] == pytest.approx(vals.mean())
        assert by[c]["learned_sd_m"] == pytest.approx(vals.std(ddof=1))
        assert by[c]["ratio"] == pytest.approx(vals.mean() / 30.0)
    assert by[cells[0]]["gap_closed"] == pytest.approx((30 - 28) / (30 - 28))
    assert tab["cells_le_bosch"] == 2  # 28.0 and 29.67 <= 30, 32.0 not
    assert tab["per_run_cells_le_bosch"] == [2, 2, 1]
    assert tab["turn_lat_ok"] == 1
    # straight cells first, then turn; the table marks the cell longer than Bosch
    assert [c["manoeuvre"] for c in tab["cells"]] == ["straight", "straight", "turn"]
    assert "(!)" in tab["markdown"]


def test_variant_label_ignores_the_seed():
    assert variant_of({"seed": 1}) == "base"
    assert variant_of({"seed": 1, "hyperparams.ppo.gamma": 0.9, "train_set": "cm"}) == (
        "hyperparams.ppo.gamma=0.9, train_set=cm"
    )


def test_sweep_without_ray_names_the_extra(tmp_path, monkeypatch):
    import builtins

    from agents import sweep as sw

    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("no ray")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    f = _sweep(tmp_path, "name: x\n")
    assert sw.main(["--config", str(f), "--out", str(tmp_path / "o")]) == 2


# ---- on a local Ray (slow) ------------------------------------------------------------------

TINY = """
name: tiny
train_config: train/default.yaml
overrides:
  total_timesteps: {total}
  n_envs: 4
  checkpoint_freq: {freq}
  eval.freq: {freq}
  eval.surfaces: [dry]
  eval.manoeuvres: [straight]
  env.extra.parallel: false
  hyperparams.ppo.n_steps: 256
  hyperparams.ppo.batch_size: 256
  hyperparams.ppo.n_epochs: 2
seeds: {seeds}
resources_per_trial: {{cpu: 1}}
"""
#: one Optuna suggestion (Ray Tune's OptunaSearch) run once per seed (Tune's Repeater)
SEARCH = """search:
  num_samples: 1
  space: {hyperparams.ppo.n_epochs: {choice: [2]}, hyperparams.ppo.learning_rate: {loguniform: [1.0e-4, 1.0e-3]}}
"""


def _cmd(cfg: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "agents.sweep",
        "--config",
        str(cfg),
        "--out",
        str(out),
        "--num-cpus",
        "2",
        *extra,
    ]


@pytest.mark.slow
@needs_ray
def test_two_trial_sweep_on_local_ray(tmp_path):
    """Two seeds of one Optuna suggestion: 2 trials, one variant, its seed table."""
    cfg = _sweep(tmp_path, TINY.format(total=1024, freq=1024, seeds="[0, 1]") + SEARCH)
    out = tmp_path / "out"
    r = subprocess.run(_cmd(cfg, out), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    exp = out / "tiny"
    summary = json.loads((exp / "summary.json").read_text())
    (label,) = summary["variants"]
    assert label.startswith("hyperparams.ppo.learning_rate=") and "n_epochs=2" in label
    variant = summary["variants"][label]
    assert variant["seeds"] == [0, 1] and variant["n_runs"] == 2
    assert len(variant["cells"]) == 18
    assert (exp / "summary.png").stat().st_size > 1000
    trials = sorted(p for p in exp.iterdir() if p.is_dir() and "_seed" in p.name)
    assert len(trials) == 2
    for t in trials:
        # each trial: its own run folder with the run's checkpoints and final score table
        assert (t / "run" / "scores.json").exists()
        assert (t / "run" / "final" / "model.zip").exists()
        assert sorted(t.glob("checkpoint_*"))  # the Tune checkpoints
        res = json.loads((t / "run" / "trial_result.json").read_text())
        assert res["timesteps"] == 1024 and res["test_cells"] == 18 and not res["resumed"]
        assert t.name.split("_seed")[1].startswith(str(res["seed"]))
        assert res["cpu_s"] > 0 and res["maxrss_mb"] > 0
    # the table's seed mean is the mean of the two runs' own score tables
    rows = [json.loads((t / "run" / "scores.json").read_text()) for t in trials]
    d = [
        np.mean(
            [
                r["braking_distance_m"]
                for r in rs
                if (r["policy"], r["tyre_model"], r["surface"], r["manoeuvre"])
                == ("learned", "contact_mass", "wet", "turn")
            ]
        )
        for rs in rows
    ]
    cell = next(
        c
        for c in variant["cells"]
        if (c["tyre_model"], c["surface"], c["manoeuvre"]) == ("contact_mass", "wet", "turn")
    )
    assert cell["learned_mean_m"] == pytest.approx(np.mean(d))
    # the same command again refuses to overwrite; --aggregate-only re-reads it
    r2 = subprocess.run(_cmd(cfg, out), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r2.returncode == 2 and "--resume" in r2.stderr


@pytest.mark.slow
@needs_ray
def test_interrupted_sweep_resumes_from_its_checkpoint(tmp_path):
    # 8 checkpoints of 4096 decisions (a few seconds each); Ctrl-C after the first report
    cfg = _sweep(tmp_path, TINY.format(total=32768, freq=4096, seeds="[7]"))
    out = tmp_path / "out"
    exp = out / "tiny"
    p = subprocess.Popen(
        _cmd(cfg, out),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )

    def reported():
        # the checkpoint on disk *and* its result processed by the driver (a row in the trial's
        # progress.csv): only then does the experiment state that Ctrl-C saves hold the
        # checkpoint (on a loaded machine the directory appears well before that)
        rows = [f.read_text().count("\n") for f in exp.glob("*_seed7/progress.csv")]
        return list(exp.glob("*_seed7/checkpoint_000000")) and rows and rows[0] >= 2

    try:
        deadline = time.time() + 300
        while time.time() < deadline and not reported():
            assert p.poll() is None, p.stdout.read()[-3000:]
            time.sleep(0.2)
        assert reported(), "no checkpoint reported"
        os.kill(p.pid, signal.SIGINT)  # Ctrl-C: Tune saves the experiment state and stops
        p.wait(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    (trial,) = exp.glob("*_seed7")
    assert not (trial / "run" / "trial_result.json").exists(), "finished before the interrupt"
    r = subprocess.run(
        _cmd(cfg, out, "--resume"), cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = json.loads((trial / "run" / "trial_result.json").read_text())
    assert res["resumed"] and res["timesteps"] == 32768
    hist = [json.loads(x) for x in (trial / "run" / "eval_history.jsonl").read_text().splitlines()]
    steps = [h["num_timesteps"] for h in hist]
    assert steps == sorted(set(steps)), "the resumed run repeated evaluations"
    assert steps[-1] == 32768 and len(steps) == 9  # 0, 4096, ..., 32768
    summary = json.loads((exp / "summary.json").read_text())
    assert next(iter(summary["variants"].values()))["seeds"] == [7]


def test_best_evaluation_follows_the_runs_criterion():
    """The trial reports the evaluation the run keeps in best/: the lowest ``score`` (the
    run's eval.criterion; old entries without one rank by the total ratio), the first of ties."""
    from agents.sweep_trial import _best

    hist = [
        {"num_timesteps": 0, "distance_vs_bosch": 1.0},
        {"num_timesteps": 1, "distance_vs_bosch": 0.93, "score": 1.04},
        {"num_timesteps": 2, "distance_vs_bosch": 0.95, "score": 0.99},
        {"num_timesteps": 3, "distance_vs_bosch": 0.94, "score": 0.99},
    ]
    assert _best(hist)["num_timesteps"] == 2
    assert _best(hist[:2])["num_timesteps"] == 0
