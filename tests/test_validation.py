"""``eval.plants`` (agents.validation): the validation episodes on the default plant (the
default, as before the option) or spread over the config's training plants and roads, with the
Bosch reference on the very same episodes; the run files record each episode's plant and road."""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import pytest

from abs_gym.errors import ConfigError
from agents.cases import benchmark_suite
from agents.config import load_train_config
from agents.evaluate import evaluate_policy, make_eval_env, resolve_policy, run_episode
from agents.validation import train_plants, validation_suite

#: the first robust recipe (validation on the default plant), its variant with the validation on
#: the train plants, and the robust recipe (that variant, the checkpoint kept by the goals)
ROBUST_V1 = "configs/train/robust_v1.yaml"
VALPLANTS = "configs/train/robust_valplants.yaml"
ROBUST_V2 = "configs/train/robust_v2.yaml"
ROBUST_V3 = "configs/train/robust_v3.yaml"
ROBUST = "configs/train/robust.yaml"

#: a small config: two plants (the default, a smaller tyre with tone rings), flat and A roads
SMALL_YAML = """
algo: ppo
total_timesteps: 2048
n_envs: 4
env:
  action_mode: slip_target
  tyre_model: stretched_string
  surface: dry
  manoeuvre: straight
  speed_range_kmh: [15, 20]
  plants:
    - {}
    - {tyre: tyre/pac2002_185_65R15.tir, sensor: tone_ring}
  extra:
    decision_period: 0.01
    road: [flat, A]
eval:
  freq: 1024
  episodes: 2
  surfaces: [dry]
  manoeuvres: [straight]
  speed_kmh: [15, 20]
  plants: PLANTS
"""


def _small(tmp_path, plants="train", extra=""):
    p = tmp_path / "small.yaml"
    p.write_text(SMALL_YAML.replace("PLANTS", plants) + extra)
    return load_train_config(p)


def test_off_is_the_default_plant_suite():
    """The default (``plants: default``): the suite is benchmark_suite's, case for case, with
    no plant, no reset options, and the rows carry no plant or road (as before the option)."""
    cfg = load_train_config(ROBUST_V1)
    assert cfg.eval.plants == "default"
    ev = cfg.eval
    suite = validation_suite(ev, cfg.env)
    ref = benchmark_suite(
        episodes=ev.episodes, surfaces=ev.surfaces, manoeuvres=ev.manoeuvres, seed=ev.seed
    )
    assert suite == ref
    assert all(c.plant is None and c.options is None and c.plant_name == "" for c in suite)
    (row,) = evaluate_policy("no_abs", suite[:1], env_kwargs={"speed": 5.0})
    assert "plant" not in row and "road" not in row


def test_train_cycles_over_the_plants_and_draws_the_roads():
    """``plants: train`` on the robust recipe: as many episodes, the same cells, seeds and reset
    options but the road; episode j on plant j mod 8 (each cell's three on three different
    plants, every plant used), roads from env.extra.road drawn by the eval seed."""
    cfg = load_train_config(VALPLANTS)
    off = validation_suite(dataclasses.replace(cfg.eval, plants="default"), cfg.env)
    on = validation_suite(cfg.eval, cfg.env)
    assert len(on) == len(off) == 54
    plants = train_plants(cfg.env)
    assert len(plants) == 8
    names = [c.plant_name for c in on]
    assert names[:9] == [
        "default",
        "sensor tone_ring",
        "tyre pac2002_185_65R15",
        "tyre pac2002_215_60R16, sensor tone_ring",
        "tyre pac2002_225_45R17",
        "vehicle bmw320i_laden, sensor tone_ring",
        "vehicle bmw320i_laden, tyre pac2002_185_65R15",
        "vehicle bmw320i_laden, tyre pac2002_225_45R17, sensor tone_ring",
        "default",
    ]
    for j, (a, b) in enumerate(zip(on, off, strict=True)):
        assert (a.tyre_model, a.surface, a.manoeuvre, a.seed) == (
            b.tyre_model,
            b.surface,
            b.manoeuvre,
            b.seed,
        )
        assert a.plant_name == names[j % 8]
        assert a.plant.get("sensor") == plants[j % 8].get("sensor")
        assert {k: v for k, v in a.reset_options().items() if k != "road"} == b.reset_options()
    for k in range(0, 54, 3):  # the three episodes of a cell: three different plants
        assert len({c.plant_name for c in on[k : k + 3]}) == 3
    roads = [c.options["road"] for c in on]
    assert set(roads) == {"flat", "A", "B"}
    assert roads == [c.options["road"] for c in validation_suite(cfg.eval, cfg.env)]
    other = dataclasses.replace(cfg.eval, seed=cfg.eval.seed + 1)
    assert roads != [c.options["road"] for c in validation_suite(other, cfg.env)]


def test_the_variant_config_is_robust_plus_the_option():
    """configs/train/robust_valplants.yaml is robust_v1.yaml with ``eval.plants: train``, no more."""
    a, b = load_train_config(ROBUST_V1), load_train_config(VALPLANTS)
    assert b.eval.plants == "train"
    assert dataclasses.replace(b, eval=dataclasses.replace(b.eval, plants="default")) == a


def test_the_second_recipe_is_the_variant_kept_by_the_goals():
    """configs/train/robust_v2.yaml is robust_valplants.yaml with the checkpoint kept by the
    validation goals (``criterion: goals``, ``lateral_goal: 1.05``), no more."""
    a, b = load_train_config(VALPLANTS), load_train_config(ROBUST_V2)
    assert (b.eval.plants, b.eval.criterion, b.eval.lateral_goal) == ("train", "goals", 1.05)
    assert a.eval.lateral_goal == 1.1
    ev = dataclasses.replace(b.eval, criterion=a.eval.criterion, lateral_goal=1.1)
    assert dataclasses.replace(b, eval=ev) == a


def test_the_third_recipe_is_the_second_with_its_four_changes():
    """configs/train/robust_v3.yaml is robust_v2.yaml with the yaw term scaled by the stop's
    ideal time (``yaw_time: 6``), the ``episode_goals`` criterion, PPO's learning rate decaying
    to 0 and a checkpoint at every evaluation, no more."""
    a, b = load_train_config(ROBUST_V2), load_train_config(ROBUST_V3)
    assert b.env.extra["reward_weights"] == {**a.env.extra["reward_weights"], "yaw_time": 6.0}
    assert (b.eval.criterion, b.checkpoint_freq) == ("episode_goals", b.eval.freq)
    assert b.hyperparams["learning_rate"] == "lin_3e-4"
    env = dataclasses.replace(
        b.env, extra={**b.env.extra, "reward_weights": a.env.extra["reward_weights"]}
    )
    hp = {**b.hyperparams, "learning_rate": 3.0e-4}
    ev = dataclasses.replace(b.eval, criterion="goals")
    assert dataclasses.replace(b, env=env, eval=ev, hyperparams=hp, checkpoint_freq=50_000) == a


def test_the_robust_recipe_is_the_third_with_the_free_wheel_reference():
    """configs/train/robust.yaml is robust_v3.yaml with the ECU's ``free_wheel_reference``
    (docs/sensors.md), no more."""
    a, b = load_train_config(ROBUST_V3), load_train_config(ROBUST)
    assert b.env.extra["free_wheel_reference"] is True
    assert "free_wheel_reference" not in a.env.extra
    extra = {k: v for k, v in b.env.extra.items() if k != "free_wheel_reference"}
    assert dataclasses.replace(b, env=dataclasses.replace(b.env, extra=extra)) == a


def test_lateral_goal_sets_the_validation_margin(tmp_path):
    """``eval.lateral_goal``: a validation turn beyond that factor of Bosch's deviation misses
    its goal (the default 1.1, the benchmark's); out of [0.5, 2] is an error."""
    from agents.scores import validation_scores

    def rows(d, lat, name):
        return [
            {
                "tyre_model": "t",
                "surface": "snow",
                "manoeuvre": "turn",
                "policy": name,
                "braking_distance_m": d,
                "max_lateral_deviation_m": lat,
            }
        ]

    got, ref = rows(90.0, 5.4, "learned"), rows(93.0, 5.0, "bosch")
    assert validation_scores(got, ref)["cells_missing_goals"] == 0  # 1.08 x: within 1.1
    assert validation_scores(got, ref, 1.05)["cells_missing_goals"] == 1
    assert validation_scores(got, ref, 1.05)["goals_score"] == pytest.approx(1 + 90 / 93)
    assert _small(tmp_path).eval.lateral_goal == 1.1
    with pytest.raises(ConfigError, match="eval.lateral_goal must be in"):
        _small(tmp_path, extra="  lateral_goal: 0.1\n")


def test_episode_goals_count_each_validation_episode():
    """Criterion ``episode_goals``: a cell shorter than Bosch in sum but with one episode longer
    misses no cell goal (``goals``) and one episode goal (``episode_goals``); a NaN episode (a
    failed run) misses its goal; the lateral goal counts per turn cell as before."""
    from agents.config import EVAL_CRITERIA
    from agents.scores import CRITERION_KEYS, validation_scores

    def rows(d, lat):
        return [
            {
                "tyre_model": "t",
                "surface": "snow",
                "manoeuvre": "turn",
                "braking_distance_m": d,
                "max_lateral_deviation_m": lat,
            }
        ]

    # three episodes of the cell: 1.02, 0.95, 0.95 x Bosch -> the cell's sum 0.973 x
    ratios = [1.02, 0.95, 0.95]
    got, ref = rows(sum(ratios) * 30.0, 5.0), rows(90.0, 5.0)
    sc = validation_scores(got, ref, 1.05, ratios)
    assert sc["cells_missing_goals"] == 0 and sc["episodes_longer"] == 1
    assert sc["episode_goals_score"] == pytest.approx(1 + sum(ratios) / 3)
    assert validation_scores(got, ref, 1.05, [0.9, float("nan"), 0.9])["episodes_longer"] == 1
    # a turn cell beyond its lateral goal counts as its three episodes
    wide = validation_scores(rows(80.0, 5.5), ref, 1.05, [0.9, 0.9, 0.9])  # 1.1 x the deviation
    assert (wide["episodes_longer"], wide["episode_goals_score"]) == (0, pytest.approx(3 + 8 / 9))
    assert "episode_goals" in EVAL_CRITERIA and "episode_goals" in CRITERION_KEYS
    assert "episodes_longer" not in validation_scores(got, ref)


@pytest.mark.parametrize(
    "value, match",
    [
        ("trian", r"eval.plants must be one of default, train, got 'trian' \(did you mean 'train'"),
        ("off", "eval.plants must be one of default, train, got False .YAML reads off"),
        ("[train]", "eval.plants must be one of default, train, got"),
    ],
)
def test_unknown_value_is_a_clear_error(tmp_path, value, match):
    with pytest.raises(ConfigError, match=match):
        _small(tmp_path, plants=value)


def test_train_refuses_a_road_it_cannot_draw(tmp_path):
    """With ``plants: train`` the roads of env.extra.road are checked at load time."""
    p = tmp_path / "bad.yaml"
    p.write_text(SMALL_YAML.replace("PLANTS", "train").replace("[flat, A]", "[flat, Z]"))
    with pytest.raises(ConfigError, match="unknown road 'Z'"):
        load_train_config(p)


def _one_evaluation(cfg, run, monkeypatch):
    """The eval callback's first evaluation of ``cfg`` in-process, the no-ABS policy in the
    learned one's place: (the callback, its eval_history.jsonl entry)."""
    import agents.callbacks as cb_mod

    monkeypatch.setattr(cb_mod, "SB3Policy", lambda *a, **k: resolve_policy("no_abs"))
    monkeypatch.setattr(cb_mod, "save_model", lambda model, folder: folder.mkdir(parents=True))
    run.mkdir()
    cb = cb_mod.BoschEvalCallback(cfg, run)
    model = SimpleNamespace(num_timesteps=0, logger=SimpleNamespace(record=lambda *a: None))
    model.get_env = lambda: None
    cb.init_callback(model)
    cb._evaluate()
    (entry,) = [json.loads(x) for x in (run / "eval_history.jsonl").read_text().splitlines()]
    assert json.loads((run / "best" / "eval.json").read_text()) == entry
    return cb, entry


def test_off_writes_the_entries_as_before(tmp_path, monkeypatch):
    """``plants: default``: the callback's entry has the keys it had before the option, its
    Bosch rows no plant or road."""
    cb, entry = _one_evaluation(_small(tmp_path, plants="default"), tmp_path / "run", monkeypatch)
    assert set(entry) == {
        "num_timesteps", "distance_vs_bosch", "friction_limit_ratio", "worst_cell_vs_bosch",
        "criterion", "score", "cells_vs_bosch", "lateral_vs_bosch", "cells_missing_goals",
        "episodes_longer",
    }  # fmt: skip
    assert all("plant" not in r and "road" not in r for r in cb._bosch_episodes)


def test_policy_and_bosch_paired_on_the_same_episodes(tmp_path, monkeypatch):
    """The callback's validation with ``plants: train``: the learned policy (here the no-ABS
    policy in its place) and Bosch run the same cases; the history entry pairs them episode by
    episode (cell, seed, plant, road), Bosch's distance in each is that of Bosch run alone on
    that plant and road, and the plants differ (a smaller tyre with tone rings)."""
    cfg = _small(tmp_path)
    cb, entry = _one_evaluation(cfg, tmp_path / "run", monkeypatch)
    assert entry["plants"] == "train"
    eps = entry["episodes"]
    assert [(e["cell"].split("/")[0], e["seed"], e["plant"]) for e in eps] == [
        (c.tyre_model, c.seed, c.plant_name) for c in cb.suite
    ]
    assert [e["plant"] for e in eps] == ["default", "tyre pac2002_185_65R15, sensor tone_ring"] * 3
    for e, c in zip(eps, cb.suite, strict=True):
        assert e["road"] == ("flat" if c.options["road"] == "flat" else "ISO 8608 A")
    assert set(entry["plants_vs_bosch"]) == {e["plant"] for e in eps}
    # Bosch's distance of each episode: Bosch alone on that plant, road and seed
    kw = {"action_mode": "valve", **cfg.eval.env_kwargs()}
    bosch = resolve_policy("bosch")
    for e, c in list(zip(eps, cb.suite, strict=True))[:2]:
        env = make_eval_env(bosch, {**kw, **c.plant})
        try:
            row = run_episode(env, bosch, c)
        finally:
            env.close()
        assert row["braking_distance_m"] == e["bosch_distance_m"]
        assert row["plant"] == e["plant"] and row["road"] == e["road"]
    # ... and the plant matters: the same case on the default plant stops elsewhere
    env = make_eval_env(bosch, kw)
    try:
        assert run_episode(env, bosch, cb.suite[1])["braking_distance_m"] != pytest.approx(
            eps[1]["bosch_distance_m"]
        )
    finally:
        env.close()


def test_background_worker_runs_the_same_plant_episodes(tmp_path):
    """The cases travel to the background evaluator's worker with their plants: its rows are
    the in-process ones, plant and road included."""
    from agents.background import BackgroundEvaluator

    cfg = _small(tmp_path)
    suite = validation_suite(cfg.eval, cfg.env)[:2]
    kw = {"action_mode": "valve", **cfg.eval.env_kwargs()}
    with BackgroundEvaluator() as ev:
        theirs = ev.submit("bosch", suite, kw).result()
    mine = evaluate_policy("bosch", suite, env_kwargs=kw)
    assert theirs == mine
    assert [r["plant"] for r in mine] == ["default", "tyre pac2002_185_65R15, sensor tone_ring"]


def test_training_records_the_plant_episodes(tmp_path):
    """A short training with ``plants: train`` and the background evaluator: every entry of
    eval_history.jsonl holds its episodes' plants and roads, best/eval.json is one of them."""
    from agents.training import train

    cfg = dataclasses.replace(_small(tmp_path), total_timesteps=1024)
    cfg = dataclasses.replace(
        cfg,
        eval=dataclasses.replace(cfg.eval, background=True),
        hyperparams={"n_steps": 256, "batch_size": 256, "n_epochs": 1},
    )
    run = tmp_path / "run"
    train(cfg, run, progress_bar=False, evaluate_at_end=False, log=lambda s: None)
    hist = [json.loads(x) for x in (run / "eval_history.jsonl").read_text().splitlines()]
    assert [h["num_timesteps"] for h in hist] == [0, 1024]
    for h in hist:
        assert h["plants"] == "train" and len(h["episodes"]) == 6
        assert {e["plant"] for e in h["episodes"]} == set(h["plants_vs_bosch"])
        assert {e["road"] for e in h["episodes"]} == set(h["roads_vs_bosch"])
    assert json.loads((run / "best" / "eval.json").read_text()) in hist
    assert yaml_eval(run)["plants"] == "train"


def yaml_eval(run):
    """The ``eval`` section of a run's config.yaml."""
    import yaml

    return yaml.safe_load((run / "config.yaml").read_text())["eval"]


def test_episode_pairs_refuse_unpaired_rows():
    """Rows of different episodes (another plant or road) are not compared."""
    from agents.validation import episode_pairs, group_vs_bosch

    def row(plant, road, d):
        return dict(
            tyre_model="contact_mass", surface="dry", manoeuvre="straight", seed=1,
            plant=plant, road=road, braking_distance_m=d, max_lateral_deviation_m=0.0,
        )  # fmt: skip

    pairs = episode_pairs([row("default", "flat", 20.0)], [row("default", "flat", 25.0)])
    assert pairs[0]["vs_bosch"] == pytest.approx(0.8)
    assert group_vs_bosch(pairs, "plant") == {"default": pytest.approx(0.8)}
    for other in (row("sensor tone_ring", "flat", 25.0), row("default", "ISO 8608 A", 25.0)):
        with pytest.raises(ValueError, match="validation episodes differ"):
            episode_pairs([row("default", "flat", 20.0)], [other])
