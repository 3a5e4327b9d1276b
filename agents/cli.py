"""``abs-gym``: one command for the package's jobs (the console script of the install).

    abs-gym train [options]       # = python train.py: train a brake controller (SB3)
    abs-gym evaluate [options]    # = python -m agents.evaluate: score policies on a suite
    abs-gym benchmark [options]   # = python -m agents.benchmark: score policies on the splits
    abs-gym ceiling [options]     # = python -m agents.benchmark.ceiling: the ceiling table
    abs-gym paper [options]       # = python -m abs_gym.paper: the paper's manoeuvres and tables
    abs-gym r13h [options]        # = python -m abs_gym.sim.r13h: the UN R13-H tests
    abs-gym bench [mode] ...      # = python -m abs_gym.bench: speed and start-up benchmarks
    abs-gym sweep [options]       # = python -m agents.sweep: Ray Tune sweeps (extra "ray")
    abs-gym throughput [options]  # = python -m agents.throughput: training throughput
    abs-gym export [options]      # = python -m agents.export: a policy as an ONNX controller
    abs-gym COMMAND --help        # the options of one command

Each command is the ``main(argv)`` of its module, imported only when it runs (``abs-gym
bench`` does not load torch).
"""

from __future__ import annotations

import importlib
import sys

#: command -> (module, one-line summary); the module's ``main(argv)`` runs the command
COMMANDS: dict[str, tuple[str, str]] = {
    "train": ("agents.train_cli", "train a brake controller with Stable-Baselines3 (= train.py)"),
    "evaluate": ("agents.evaluate", "score policies (Bosch, oracle, SB3 models) on a suite"),
    "benchmark": ("agents.benchmark.run", "the benchmark: normalised scores, statistics, per cell"),
    "ceiling": (
        "agents.benchmark.ceiling",
        "the benchmark's ceiling per cell (CMA-ES; extra benchmark)",
    ),
    "paper": ("abs_gym.paper", "the paper's manoeuvres, tables and figures"),
    "r13h": ("abs_gym.sim.r13h.__main__", "the UN R13-H ABS type-approval tests of a controller"),
    "bench": ("abs_gym.bench.__main__", "speed, throughput and start-up benchmarks"),
    "sweep": ("agents.sweep", "training sweeps on Ray Tune (seeds, grids, Optuna)"),
    "throughput": ("agents.throughput", "PPO training throughput on the batched env"),
    "export": ("agents.export", 'a trained policy as an ONNX controller (extra "export")'),
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: abs-gym COMMAND [options]   (abs-gym COMMAND --help: its options)", ""]
    lines.append("commands:")
    for name, (_, summary) in COMMANDS.items():
        lines.append(f"  {name:<{width}}  {summary}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        import difflib

        near = difflib.get_close_matches(name, COMMANDS, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        print(f"abs-gym: unknown command {name!r}{hint}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    rc = module.main(rest)
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
