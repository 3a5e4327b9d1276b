"""Soak test of the batched env: random actions over every option the env documents, counting
non-finite observations and rewards and every numerical failure with its reason.

    python scripts/soak.py --steps 10000000            # the figures of docs/soak.md
    python scripts/soak.py --steps 200000 --json out/soak.json

``--steps`` env steps (one agent decision of one row each) are spread over groups of
``--rows`` rows (an ``AbsBrakingVectorEnv`` each, NEXT_STEP autoreset, random actions from the
action space; the serial batch kernel unless ``--parallel``). The groups cycle through

* the five action modes (valve, pressure_rate, pressure_target, slip_target, residual), each
  with every road: flat and ISO 8608 classes A-G, each at initial speeds from 3 m/s up to
  60 m/s or the class's validity limit (docs/road.md; class G, which independent tracks make
  tip the car over, on correlated tracks), class H, valid only below 3 m/s, is tried and its
  refusal reported;
* random tyre models; mu drawn from 0.05-1.3, or friction maps (split, both jumps, checkerboard,
  patches) next to the three surfaces;
* the manoeuvres straight and turn, and in every fourth group on roads that allow their speeds
  the UN R13-H runs (their own friction maps and speeds);
* ideal and tone-ring wheel-speed sensors; no fault, or one of every fault kind (sensor dropout
  and stuck, inlet and outlet stuck closed and open, a weak pump).

It prints the steps (env and physics), the episodes per action mode and road, the non-finite
count, every numerical failure and reset re-draw with its reason, the wall time and the
machine; ``--json`` also writes them. The exit code is 1 if an observation or reward was
non-finite.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import platform
import re
import sys
import time
from pathlib import Path

import numpy as np

import abs_gym  # noqa: F401  (registers the env ids)
from abs_gym.envs.core import MAX_REDRAWS
from abs_gym.envs.vector import AbsBrakingVectorEnv
from abs_gym.errors import ConfigError
from abs_gym.params.road import FrictionMap, RoadProfile
from abs_gym.params.vehicle import default_vehicle
from abs_gym.physics import state as S
from abs_gym.sim.ride import ride_speed_limit

MODES = ("valve", "pressure_rate", "pressure_target", "slip_target", "residual")
ROADS = ("flat", "A", "B", "C", "D", "E", "F", "G")
R13H = "adhesion_utilisation,mu_jump_high_low,mu_jump_low_high,split_mu,no_lock_high_speed"
R13H_MAX_SPEED = 38.0  # [m/s] the fastest R13-H run (the high-low jump at 120 km/h)
MAPS = (
    FrictionMap.split(0.9, 0.2),
    FrictionMap.jump(1.1, 0.1, 30.0),
    FrictionMap.jump(0.15, 1.0, 25.0),
    FrictionMap.checkerboard(1.2, 0.3, 4.0, 1.0),
    FrictionMap.with_patches(
        0.8, [(10.0, 14.0, -math.inf, math.inf, 0.1), (30.0, 60.0, 0.0, math.inf, 0.05)]
    ),
)
FAULTS = (
    [],
    [{"kind": "sensor_dropout", "wheel": "FL", "t_start": 0.2}],
    [{"kind": "sensor_stuck", "wheel": "RR", "t_start": 0.5}],
    [{"kind": "inlet_stuck", "wheel": "FR", "position": "closed"}],
    [{"kind": "inlet_stuck", "wheel": "RL", "position": "open", "t_start": 0.3}],
    [{"kind": "outlet_stuck", "wheel": "FL", "position": "closed", "t_start": 0.1}],
    [{"kind": "outlet_stuck", "wheel": "RR", "position": "open"}],
    [{"kind": "pump_weak", "wheel": "FR", "factor": 0.3}],
)
G_TRACKS = 0.9  # track correlation of the class G roads (independent tracks are refused)


def road_option(road: str, vehicle) -> tuple[object, float]:
    """(the env's ``road`` option, the highest initial speed it is valid at, <= 60 m/s)."""
    if road == "flat":
        return "flat", 60.0
    if road == "G":  # a fixed profile each: 16 seeds, drawn per episode
        profs = [RoadProfile("G", seed=s, track_correlation=G_TRACKS) for s in range(16)]
        return profs, min(60.0, 0.999 * ride_speed_limit(profs[0], vehicle))
    return road, min(60.0, 0.999 * ride_speed_limit(RoadProfile(road), vehicle))


def groups(n_groups: int, vehicle, episode_time: float = 4.0) -> list[dict]:
    """The groups' env keyword arguments (module docstring)."""
    out = []
    for k in range(n_groups):
        mode = MODES[k % len(MODES)]
        road = ROADS[(k // len(MODES)) % len(ROADS)]
        opt, v_hi = road_option(road, vehicle)
        kw = {
            "action_mode": mode,
            "tyre_model": "random",
            "road": opt,
            "speed": (3.0, v_hi),
            "surface": (0.05, 1.3) if k % 2 == 0 else [*MAPS, "dry", "wet", "snow"],
            "manoeuvre": "straight,turn",
            "sensor": "tone_ring" if k % 3 == 1 else "ideal",
            "faults": FAULTS[k % len(FAULTS)],
            "max_episode_time": episode_time,
        }
        if k % 4 == 3 and v_hi >= R13H_MAX_SPEED:
            kw["manoeuvre"] = "straight,turn," + R13H
        out.append({"label": f"{mode} / {road}", "mode": mode, "road": road, "kw": kw})
    return out


def coverage(gs: list[dict]) -> str:
    """What the groups cover (modes, roads, surfaces, manoeuvres, sensors, faults)."""
    kinds = {f["kind"] + ("/" + f["position"] if "position" in f else "")
             for g in gs for f in g["kw"]["faults"]}  # fmt: skip
    return (
        f"{len({g['mode'] for g in gs})} action modes x {len({g['road'] for g in gs})} roads "
        f"({', '.join(sorted({g['road'] for g in gs}))}); "
        f"{sum(isinstance(g['kw']['surface'], list) for g in gs)} groups on friction maps, "
        f"{sum(R13H in g['kw']['manoeuvre'] for g in gs)} with the R13-H runs, "
        f"{sum(g['kw']['sensor'] == 'tone_ring' for g in gs)} with tone-ring sensors, "
        f"fault variants {len(kinds)}: {', '.join(sorted(kinds))}"
    )


_WHEEL = re.compile(r"\b(FL|FR|RL|RR)\b")


def reason(msg: str) -> str:
    """The kind of a failure message (wheel names, numbers and the context dropped)."""
    head = msg.split(": ", 1)[1] if msg.startswith("reset of env row") else msg
    head = re.split(r" at t = | \(env row| \(lead-in", head)[0]
    head = _WHEEL.sub("<wheel>", head)
    head = re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", head)
    return head[:160]


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return (
        f"{cpu}, {os.cpu_count()} logical CPUs; {platform.system()} {platform.release()}; "
        f"Python {platform.python_version()}, NumPy {np.__version__}, numba {numba.__version__}"
    )


def run_group(g: dict, steps: int, rows: int, seed: int, stats: dict, parallel: bool) -> None:
    env = AbsBrakingVectorEnv(rows, parallel=parallel, **g["kw"])
    n_sub = env.core.n_sub * env.core.n_ecu
    rng = np.random.default_rng(seed)
    env.action_space.seed(int(rng.integers(2**31)))
    _, info = env.reset(seed=seed)
    _redraws(info, g, stats)
    calls = max(1, steps // rows)
    for _ in range(calls):
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
        bad = ~np.isfinite(obs).all(axis=1) | ~np.isfinite(rew)
        stats["non_finite"] += int(bad.sum())
        _redraws(info, g, stats)
        if "_numerical_failure" in info:
            ended = info["_numerical_failure"]
            for i in np.nonzero(ended)[0]:
                road = info["road"][i]
                stats["episodes"][g["mode"]][road] += 1
                if info["numerical_failure"][i]:
                    msg = str(info["error"][i])
                    x = env.core.batch.X[i]
                    ctx = (
                        f"{info['manoeuvre'][i]}, from {env.core.batch.scenario(i).v0:.1f} m/s, "
                        f"{info['surface'][i]}, {info['tyre_model'][i]}, "
                        f"speed {math.hypot(x[S.S_U], x[S.S_V]):.1f} m/s, "
                        f"roll {math.degrees(x[S.S_PHI]):.0f} deg at the failure"
                    )
                    stats["failures"][(reason(msg), road, g["mode"])].append(f"{msg} [{ctx}]")
                    stats["failed_manoeuvres"][str(info["manoeuvre"][i])] += 1
                elif info["stopped"][i]:
                    stats["stopped"] += 1
                else:
                    stats["truncated"] += 1
    stats["env_steps"] += calls * rows
    stats["physics_steps"] += calls * rows * n_sub
    stats["redraw_total"] += int(env.core.reset_redraws.sum())


def _redraws(info: dict, g: dict, stats: dict) -> None:
    if "_reset_redraws" not in info:
        return
    for i in np.nonzero(info["_reset_redraws"])[0]:
        for msg in info["reset_errors"][i]:
            stats["redraws"][(reason(msg), g["road"], g["mode"])].append(msg)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python scripts/soak.py", description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=10_000_000, help="env steps in all (rows x steps)")
    ap.add_argument("--rows", type=int, default=128, help="rows per VectorEnv group")
    ap.add_argument("--groups", type=int, default=40, help="groups (multiple of 40: all cells)")
    ap.add_argument("--episode-time", type=float, default=4.0,
                    help="max_episode_time [s] (random actions rarely stop a fast car)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--parallel", action="store_true",
                    help="rows under prange (bit-identical; the serial kernel is faster on a "
                    "loaded machine)")  # fmt: skip
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    return ap


def _report(a, gs, stats, refused, wall, cpu) -> list[str]:
    """The printed report of :func:`main`."""
    n_fail = sum(len(v) for v in stats["failures"].values())
    n_ep = sum(sum(c.values()) for c in stats["episodes"].values())
    lines = [
        f"machine: {machine()}",
        f"command: python scripts/soak.py --steps {a.steps} --rows {a.rows} --groups {a.groups}"
        f" --episode-time {a.episode_time:g} --seed {a.seed}"
        + (" --parallel" if a.parallel else ""),
        "covered: " + coverage(gs),
        f"env steps {stats['env_steps']:,}, physics steps {stats['physics_steps']:,}, "
        f"{len(gs)} groups of {a.rows} rows; wall {wall:.0f} s, CPU {cpu:.0f} s "
        f"({stats['env_steps'] / wall:,.0f} env steps/s)",
        f"episodes ended: {n_ep:,} (stopped {stats['stopped']:,}, truncated at the time limit "
        f"{stats['truncated']:,}, numerical failures {n_fail})",
        f"non-finite observations or rewards: {stats['non_finite']}",
        f"reset draws re-drawn: {stats['redraw_total']} (at most {MAX_REDRAWS} per row and reset)",
        "",
        "episodes per action mode and road:",
    ]
    roads = sorted({r for c in stats["episodes"].values() for r in c})
    lines.append(f"  {'mode':<16}" + "".join(f"{r:>14}" for r in roads))
    for mode in MODES:
        c = stats["episodes"][mode]
        lines.append(f"  {mode:<16}" + "".join(f"{c[r]:>14,}" for r in roads))
    for title, key in (("numerical failures", "failures"), ("reset re-draws", "redraws")):
        lines.append("")
        lines.append(f"{title} (reason, road, mode: count; one message):")
        if not stats[key]:
            lines.append("  none")
        for (why, road, mode), msgs in sorted(stats[key].items(), key=lambda kv: -len(kv[1])):
            lines.append(f"  {why} | {road} | {mode}: {len(msgs)}")
            for m in msgs[:3]:
                lines.append(f"      e.g. {m}")
        if key == "failures" and stats[key]:
            by = ", ".join(f"{m} {n}" for m, n in stats["failed_manoeuvres"].most_common())
            lines.append(f"  by manoeuvre: {by}")
    lines.append("")
    lines.append("refused at construction:")
    for road, msg in refused.items():
        lines.append(f"  class {road}: {msg}")
    return lines


def _write_json(path, a, stats, refused, wall, cpu) -> None:
    """:func:`main`'s figures as JSON (``--json``)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    data = {
        "machine": machine(), "wall_s": wall, "cpu_s": cpu, "args": vars(a),
        "env_steps": stats["env_steps"], "physics_steps": stats["physics_steps"],
        "non_finite": stats["non_finite"], "stopped": stats["stopped"],
        "truncated": stats["truncated"], "redraw_total": stats["redraw_total"],
        "episodes": {m: dict(c) for m, c in stats["episodes"].items()},
        "failures": [
            {"reason": w, "road": r, "mode": m, "count": len(v), "messages": v[:5]}
            for (w, r, m), v in stats["failures"].items()
        ],
        "redraws": [
            {"reason": w, "road": r, "mode": m, "count": len(v), "messages": v[:5]}
            for (w, r, m), v in stats["redraws"].items()
        ],
        "failed_manoeuvres": dict(stats["failed_manoeuvres"]),
        "refused": refused,
    }  # fmt: skip
    Path(path).write_text(json.dumps(data, indent=1))


def main(argv=None) -> int:
    a = _parser().parse_args(argv)
    vehicle = default_vehicle()
    gs = groups(a.groups, vehicle, a.episode_time)
    per = a.steps // len(gs)
    stats = {
        "env_steps": 0, "physics_steps": 0, "non_finite": 0, "stopped": 0, "truncated": 0,
        "redraw_total": 0,
        "episodes": collections.defaultdict(collections.Counter),
        "failures": collections.defaultdict(list),
        "redraws": collections.defaultdict(list),
        "failed_manoeuvres": collections.Counter(),
    }  # fmt: skip
    refused = {}
    for road in ("G", "H"):  # the classes the env refuses with independent tracks
        try:
            AbsBrakingVectorEnv(2, road=road, speed=3.0)
        except ConfigError as e:
            refused[road] = str(e)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    for k, g in enumerate(gs):
        run_group(g, per, a.rows, a.seed + 1000 * k, stats, a.parallel)
        print(f"[{k + 1}/{len(gs)}] {g['label']:<28} {time.perf_counter() - t0:7.1f} s", flush=True)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - cpu0
    print("\n".join(_report(a, gs, stats, refused, wall, cpu)))
    if a.json:
        _write_json(a.json, a, stats, refused, wall, cpu)
    return 1 if stats["non_finite"] else 0


if __name__ == "__main__":
    sys.exit(main())
