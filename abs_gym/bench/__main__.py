"""``python -m abs_gym.bench [MODE] [options]`` (modes: :mod:`abs_gym.bench`)."""

from __future__ import annotations

import argparse
import json

from abs_gym import bench
from abs_gym.bench.tyre_step import MODELS

MODES = ("kernels", "vehicle", "env", "tyre", "profile", "lanes", "lfdm", "startup")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m abs_gym.bench",
        description=bench.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("mode", nargs="?", default="kernels", choices=MODES)
    ap.add_argument("--quick", action="store_true", help="kernels: short runs (CI)")
    ap.add_argument(
        "--sim-seconds", type=float, default=None, help="kernels, vehicle: simulated s per run"
    )
    ap.add_argument("--baseline", metavar="REF", help="kernels, profile: git revision to compare")
    ap.add_argument(
        "--rounds", type=int, default=None, help="interleaved rounds (--baseline; 5, profile 3)"
    )
    ap.add_argument("--items", default=None, help="kernels --baseline: comma-separated kinds")
    ap.add_argument(
        "--repeats", type=int, default=None, help="vehicle: best of (3); profile: passes (5)"
    )
    ap.add_argument("--reps", type=int, default=20, help="profile: passes over the states")
    ap.add_argument("--json", action="store_true", help="profile: one JSON line")
    ap.add_argument("--seconds", type=float, default=2.0, help="env: timing window per cell")
    ap.add_argument("--models", default=",".join(MODELS), help="env, tyre, vehicle: tyre models")
    ap.add_argument("--sizes", default="1,16,64,256", help="env: VectorEnv sizes")
    ap.add_argument("--steps", type=int, default=20000, help="tyre: vehicle steps per run")
    ap.add_argument(
        "--env-id",
        default=None,
        help="startup: the env id to make (default the current main id; with --baseline an id "
        "that both trees register, e.g. abs_gym/AbsBraking-v2)",
    )
    ap.add_argument(
        "--kernels",
        type=int,
        default=0,
        metavar="N",
        help="startup: also list the N longest kernel compiles of the cold run (CPU s)",
    )
    ap.add_argument(
        "--lfdm", metavar="PATH", default=None, help="lfdm: LFDM's timingTest executable"
    )
    return ap


def _profile(args) -> None:
    repeats = args.repeats or 5
    if not args.baseline:
        out = bench.profile(repeats, args.reps)
        print(json.dumps(out) if args.json else bench.profile_table(out))
        return
    ref = args.baseline
    best = bench.compare_profiles(ref, args.rounds or 3, repeats, args.reps)
    for name in (ref, "current"):
        print(f"{name}:")
        print(bench.profile_table(best[name]))
    cur = best["current"]
    ratio = {m: {k: best[ref][m][k] / cur[m][k] for k in cur[m]} for m in cur}
    print(f"{ref} / current (speed-up per part):")
    print(bench.profile_table(ratio))


def _startup(args) -> None:
    from abs_gym.bench import startup as su

    if not args.baseline:
        runs = [su.startup(None, args.env_id) for _ in range(args.rounds or 1)]
        best = su.best_of(runs)
        print(su.startup_table({"current": best}))
        print(f"cold start to the first env step: {su.to_first_step(best['cold']):.1f} s wall")
        if args.kernels:
            print()
            print(su.kernel_table(best["cold"], args.kernels))
        return
    env_id = args.env_id or "abs_gym/AbsBraking-v2"
    runs = su.compare_startup(args.baseline, args.rounds or 2, env_id)
    best = {k: su.best_of(v) for k, v in runs.items()}
    print(f"env id {env_id}, best of {args.rounds or 2} alternating rounds (wall s, CPU s):")
    print(su.startup_table(best))
    ref, cur = best[args.baseline]["cold"], best["current"]["cold"]
    print(
        f"cold start to the first env step: {args.baseline} / current = "
        f"{su.to_first_step(ref):.1f} / {su.to_first_step(cur):.1f} s wall = "
        f"{su.to_first_step(ref) / su.to_first_step(cur):.2f}x "
        f"(CPU {su.to_first_step(ref, True) / su.to_first_step(cur, True):.2f}x)"
    )


def main(argv=None) -> None:
    args = _parser().parse_args(argv)
    models = args.models.split(",")
    if args.mode == "kernels":
        if args.baseline:
            items = bench.items_of_kinds(args.items)
            rows = bench.compare(args.baseline, args.rounds or 5, items)
            print(bench.baseline_table(args.baseline, rows))
        else:
            print(bench.throughput_table(bench.batch_throughput(args.quick, args.sim_seconds)))
    elif args.mode == "lanes":
        from abs_gym.bench import lanes as ml

        r = args.rounds or 7
        print(
            ml.lanes_table(
                ml.lanes_benchmark(r), ml.functions_benchmark(r), ml.string_step_benchmark(r)
            )
        )
    elif args.mode == "startup":
        _startup(args)
    elif args.mode == "lfdm":
        from abs_gym.bench import peer_lfdm

        if not args.lfdm:
            raise SystemExit("mode lfdm needs --lfdm PATH (LFDM's timingTest executable)")
        out = peer_lfdm.compare_outside(args.lfdm, args.rounds or 3, args.repeats or 5, args.reps)
        print(json.dumps(out) if args.json else peer_lfdm.outside_table(out))
    elif args.mode == "vehicle":
        s = args.sim_seconds or 5.0
        for m in models:
            rt = bench.vehicle_realtime(m, s, args.repeats or 3)
            print(f"{m:18s} {rt:8.0f} x real time")
    elif args.mode == "env":
        sizes = [int(s) for s in args.sizes.split(",")]
        print(bench.env_rate_table(models, sizes, args.seconds))
    elif args.mode == "tyre":
        for m in models:
            wall, cpu = bench.tyre_step_time(m, args.steps)
            print(
                f"{m:18s} {wall:7.3f} us wall, {cpu:7.3f} us CPU per vehicle step (4 x tyre_step)"
            )
    else:
        _profile(args)


if __name__ == "__main__":
    main()
