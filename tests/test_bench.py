"""The throughput benchmark's comparison machinery (``python -m abs_gym.bench --baseline REF``)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from abs_gym import bench
from abs_gym.bench import items as bench_items

ROOT = Path(__file__).resolve().parent.parent


def _git_ok() -> bool:
    try:
        subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, check=True)
        return True
    except (OSError, subprocess.CalledProcessError):
        return False


def test_items_measure_positive_rates():
    """Every kind of item returns a positive rate in-process (the worker's code path)."""
    for item in ("sim/stretched_string", "step/contact_mass"):
        assert bench_items.measure(item) > 0.0
    assert bench_items.measure("where").endswith("__init__.py")


def test_every_listed_item_is_known():
    kinds = {name.split("/")[0] for name, _ in bench.ITEMS}
    assert kinds == {"sim", "sim_abs", "step", "batch256", "env", "venv256"}


@pytest.mark.skipif(not _git_ok(), reason="needs a git checkout")
def test_export_ref_rejects_unknown_revision(tmp_path):
    with pytest.raises(SystemExit, match="cannot resolve git revision"):
        bench.export_ref("no-such-revision-xyz", tmp_path)


@pytest.mark.skipif(not _git_ok(), reason="needs a git checkout")
def test_export_ref_writes_the_package_outside_the_repo(tmp_path):
    dest = bench.export_ref("HEAD", tmp_path)
    assert (dest / "abs_gym" / "__init__.py").is_file()
    assert (dest / "abs_gym" / "configs" / "vehicle").is_dir()  # the data package's lookup
    assert not str(dest).startswith(str(ROOT))


@pytest.mark.slow
@pytest.mark.skipif(not _git_ok(), reason="needs a git checkout")
def test_compare_against_head_runs_both_workers():
    """One item, one round, against HEAD: both workers answer, the ratio is finite (compiles the
    exported tree's kernels on first use: slow)."""
    rows = bench.compare("HEAD", rounds=1, items=[("step/stretched_string", "x real time")])
    assert len(rows) == 1 and rows[0]["ref"] > 0 and rows[0]["cur"] > 0


# ---- the LFDM peer (abs_gym.bench.peer_lfdm) ----------------------------------------------------


def test_lfdm_timing_is_parsed_per_step():
    from abs_gym.bench.peer_lfdm import LFDM_STEPS, parse_timing

    out = "11 DoF model mean time: 0.002 seconds\n24 DoF model mean time: 0.0048 seconds\n"
    assert parse_timing(out) == pytest.approx(0.0048 / LFDM_STEPS * 1e6)  # 0.48 us
    with pytest.raises(RuntimeError, match="no '24 DoF model mean time"):
        parse_timing("18 DoF model mean time: 0.003 seconds")
    with pytest.raises(RuntimeError, match="mean time of 0.0 s"):
        parse_timing("24 DoF model mean time: 0 seconds")


def test_lfdm_runner_runs_from_the_binary_directory(tmp_path):
    """The peer opens its data by relative paths, so it runs in its own directory; a missing
    executable or a failing run is reported with its path."""
    import os
    import stat

    from abs_gym.bench.peer_lfdm import lfdm_us_per_step

    exe = tmp_path / "build" / "timingTest"
    exe.parent.mkdir()
    (tmp_path / "data.txt").write_text("0.0052\n")
    exe.write_text('#!/bin/sh\necho "24 DoF model mean time: $(cat ../data.txt) seconds"\n')
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    cwd = os.getcwd()
    assert lfdm_us_per_step(exe) == pytest.approx(0.52)
    assert os.getcwd() == cwd
    with pytest.raises(FileNotFoundError, match="LFDM benchmark not found"):
        lfdm_us_per_step(tmp_path / "nope")
    exe.write_text("#!/bin/sh\necho broken >&2\nexit 3\n")
    with pytest.raises(RuntimeError, match="exited with 3: broken"):
        lfdm_us_per_step(exe)


def test_lfdm_mode_needs_the_path():
    from abs_gym.bench.__main__ import main

    with pytest.raises(SystemExit, match="--lfdm PATH"):
        main(["lfdm"])


def test_lfdm_table_states_the_ratio():
    from abs_gym.bench.peer_lfdm import outside_table

    prof = {"whole step": 2.0, "tyre_step x4": 1.25, "outside the tyre forces": 0.75}
    txt = outside_table({"lfdm_us": 0.5, "profiles": {"stretched_string": prof}})
    assert "| stretched_string | 2.000 | 1.250 | 0.750 | 1.50x |" in txt
    assert "LFDM 24-DOF whole step: 0.500 us" in txt
