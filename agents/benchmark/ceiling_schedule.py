"""Slip-target schedules of the ceiling search evaluated in a batched env: the search's
settings (:class:`CeilingConfig`), :class:`ScheduleEvaluator` (one cell's episodes under
schedules, a generation at a time) and :func:`fit_schedule` (a controller's trajectory as a
schedule). The method: :mod:`agents.benchmark.ceiling`."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from abs_gym.errors import ConfigError
from agents.benchmark.splits import BenchCell

#: the smallest slip-target magnitude of the search (a wheel can still be left unbraked: the
#: inner loop releases it fully while its slip is above the target)
SLIP_MIN = 0.002


@dataclasses.dataclass(frozen=True)
class CeilingConfig:
    """The search's settings (module docstring).

    ``knots``: slip-target knots per wheel over v / v0; ``budget``: episodes evaluated by
    CMA-ES (warm starts not counted); ``popsize``: candidates per generation (rows of the
    batched env); ``sigma0``: CMA-ES's initial step (in log units of the slip target);
    ``slip_max``: the largest slip-target magnitude; ``decision_period`` [s]: how often the
    schedule's target is updated (the inner loop runs every 2 ms); ``seed``: the optimiser's
    seed; ``warm_start``: controllers whose trajectories start the search (``bosch``,
    ``ideal_slip``, ``no_abs``, ``pretrained`` or a policy path); ``restarts``: extensions of
    the budget from the best point while a reference controller is still shorter; ``starts``:
    independent runs of the budget from the warm start (other seeds; the best of all
    candidates is the ceiling)."""

    knots: int = 6
    budget: int = 2000
    popsize: int = 24
    sigma0: float = 0.25
    slip_max: float = 0.4
    decision_period: float = 0.002
    slip_gain: float = 20.0
    lead_s: float = 0.01
    seed: int = 0
    warm_start: tuple = ("ideal_slip", "bosch", "pretrained")
    restarts: int = 2
    starts: int = 1

    def __post_init__(self):
        checks = (
            ("knots", self.knots, 2, 40),
            ("budget", self.budget, 0, 10**7),
            ("popsize", self.popsize, 4, 4096),
            ("restarts", self.restarts, 0, 100),
            ("starts", self.starts, 1, 100),
        )
        for name, v, lo, hi in checks:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ConfigError(f"ceiling {name} must be an integer in [{lo}, {hi}], got {v!r}")
        for name, v, lo, hi in (
            ("sigma0", self.sigma0, 1e-4, 5.0),
            ("slip_max", self.slip_max, 0.05, 1.0),
            ("decision_period", self.decision_period, 0.002, 0.1),
            ("slip_gain", self.slip_gain, 0.1, 1000.0),
            ("lead_s", self.lead_s, 0.0, 0.5),
        ):
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ConfigError(f"ceiling {name} must be a number in [{lo}, {hi}], got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ConfigError(f"ceiling seed must be an integer, got {self.seed!r}")

    def env_kwargs(self) -> dict[str, Any]:
        """The action mode of the search (over the cell's own env kwargs)."""
        return {
            "action_mode": "slip_target",
            "slip_source": "true",
            "slip_target_max": float(self.slip_max),
            "slip_target_mid": None,
            "decision_period": float(self.decision_period),
            "slip_gain": float(self.slip_gain),
        }


def _check_cell(cell: Any) -> BenchCell:
    if not isinstance(cell, BenchCell):
        raise ConfigError(f"a ceiling needs a BenchCell, got {type(cell).__name__}: {cell!r}")
    return cell


# ---- evaluating schedules in a batched env -------------------------------------------------


class ScheduleEvaluator:
    """Episodes of one cell under slip-target schedules, ``rows`` at a time (one batched env).

    A schedule is an array ``(4, knots)`` of slip-target magnitudes at the speed fractions
    :attr:`u_knots` (1 ... 0 of v0 in steps, stored ascending: 0 ... 1)."""

    def __init__(self, cell: BenchCell, config: CeilingConfig, rows: int | None = None):
        import gymnasium as gym

        from abs_gym.envs import PLANT_ID

        self.cell = _check_cell(cell)
        self.config = config
        self.rows = int(rows or config.popsize)
        kw = dict(cell.env_kwargs)
        kw.update(config.env_kwargs())
        kw["parallel"] = False  # one core; rows are independent, so results are the same
        self.env = gym.make_vec(PLANT_ID, num_envs=self.rows, **kw)
        self.u_knots = np.linspace(0.0, 1.0, config.knots)
        self.episodes = 0
        self.wall_s = 0.0
        self.cpu_s = 0.0
        # the episode's start (the same in every row): peak slips, initial speed
        self.env.reset(seed=[cell.seed] * self.rows, options=dict(cell.options))
        core = self.env.unwrapped.core
        self.kappa_peak = np.abs(core.kappa_peak[0]).copy()
        self.v0 = float(core.batch.speed()[0])
        self.mu = float(core.batch.mu_peak()[0])

    @property
    def base(self) -> np.ndarray:
        """The oracle's slip targets per wheel (0.75 x the peak-friction slip)."""
        return np.clip(0.75 * self.kappa_peak, 0.01, self.config.slip_max)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The optimiser's box per coordinate: slip targets from :data:`SLIP_MIN` to
        ``slip_max``."""
        lo = np.repeat(np.log(SLIP_MIN / self.base), self.config.knots)
        hi = np.repeat(np.log(self.config.slip_max / self.base), self.config.knots)
        return lo, hi

    def to_schedule(self, x: np.ndarray) -> np.ndarray:
        """Optimiser coordinates (4 * knots,) -> slip targets (4, knots)."""
        x = np.asarray(x, dtype=float).reshape(4, self.config.knots)
        return np.clip(self.base[:, None] * np.exp(x), SLIP_MIN, self.config.slip_max)

    def to_coords(self, sched: np.ndarray) -> np.ndarray:
        s = np.asarray(sched, dtype=float)
        x = np.log(np.clip(s, SLIP_MIN, self.config.slip_max) / self.base[:, None]).ravel()
        lo, hi = self.bounds
        margin = 1e-6 * (hi - lo)
        return np.clip(x, lo + margin, hi - margin)

    def evaluate(self, schedules: Sequence[np.ndarray]) -> list[dict]:
        """One episode per schedule; a row per schedule: distance, lateral deviation, lock time,
        stopping time, whether it stopped and failed (with the error)."""
        out: list[dict] = []
        for i in range(0, len(schedules), self.rows):
            out += self._batch(schedules[i : i + self.rows])
        return out

    def _batch(self, schedules: Sequence[np.ndarray]) -> list[dict]:
        t0, c0 = time.perf_counter(), time.process_time()
        n = len(schedules)
        sched = np.zeros((self.rows, 4, self.config.knots))
        sched[:n] = np.asarray(schedules, dtype=float)
        sched[n:] = sched[0]  # spare rows repeat the first schedule (ignored)
        env = self.env
        env.reset(seed=[self.cell.seed] * self.rows, options=dict(self.cell.options))
        core = env.unwrapped.core
        smax = self.config.slip_max
        u = self.u_knots
        done = np.zeros(self.rows, dtype=bool)
        res: list[dict | None] = [None] * self.rows
        act = np.zeros((self.rows, 4))
        lead = self.config.lead_s / self.config.decision_period
        m_prev = np.abs(core.batch.slips())
        while not done[:n].all():
            frac = np.clip(core.batch.speed() / self.v0, 0.0, 1.0)
            # piecewise-linear interpolation over u (ascending knots) per row and wheel
            j = np.clip(np.searchsorted(u, frac, side="right") - 1, 0, len(u) - 2)
            w = ((frac - u[j]) / (u[j + 1] - u[j]))[:, None]
            rows = np.arange(self.rows)
            s = sched[rows, :, j] * (1.0 - w) + sched[rows, :, j + 1] * w
            # phase lead: the target falls while the slip grows (lead_s x its rate), which
            # damps the inner loop's limit cycle on the true slip
            m = np.abs(core.batch.slips())
            s -= lead * (m - m_prev)
            m_prev = m
            np.clip(s, 0.0, smax, out=s)
            np.multiply(s, 2.0 / smax, out=act)
            act -= 1.0
            _, _, term, trunc, info = env.step(act)
            fin = (term | trunc) & ~done
            for i in np.nonzero(fin)[0]:
                failed = bool(info["numerical_failure"][i])
                res[i] = {
                    "braking_distance_m": float(info["braking_distance_m"][i]),
                    "max_lateral_deviation_m": float(info["max_lateral_deviation_m"][i]),
                    "wheel_lock_time_s": float(info["wheel_lock_time_s"][i]),
                    "stopping_time_s": float(info["stopping_time_s"][i]),
                    "stopped": bool(info["stopped"][i]),
                    "numerical_failure": failed,
                }
                if failed and "error" in info:
                    res[i]["error"] = str(info["error"][i])
            done |= fin
        self.episodes += n
        self.wall_s += time.perf_counter() - t0
        self.cpu_s += time.process_time() - c0
        return [r for r in res[:n]]  # type: ignore[misc]

    def close(self) -> None:
        self.env.close()


def fit_schedule(trace: dict, u_knots: np.ndarray, v0: float, slip_max: float) -> np.ndarray:
    """A controller's true slip per wheel over v / v0 fitted to the knots (least squares on
    the piecewise-linear hat functions; the last 2.5 m/s, where the inner loops apply full
    pressure, is left out)."""
    frac = np.asarray(trace["speed"], dtype=float) / v0
    slip = np.abs(np.asarray(trace["slip"], dtype=float))
    keep = (frac > max(0.03, 2.5 / v0)) & (frac <= 1.0)
    frac, slip = frac[keep], slip[keep]
    k = len(u_knots)
    if len(frac) < k:
        return np.full((4, k), 0.1)
    a = np.zeros((len(frac), k))
    j = np.clip(np.searchsorted(u_knots, frac, side="right") - 1, 0, k - 2)
    w = (frac - u_knots[j]) / (u_knots[j + 1] - u_knots[j])
    a[np.arange(len(frac)), j] = 1.0 - w
    a[np.arange(len(frac)), j + 1] = w
    reg = 1e-3 * np.eye(k)  # knots without samples take their neighbours' values
    lap = np.diff(np.eye(k), 2, axis=0) if k > 2 else np.zeros((0, k))
    m = np.vstack([a, 0.3 * lap * math.sqrt(len(frac) / k), reg])
    out = np.zeros((4, k))
    for wh in range(4):
        rhs = np.concatenate(
            [slip[:, wh], np.zeros(len(lap)), np.full(k, 1e-3 * slip[:, wh].mean())]
        )
        out[wh] = np.linalg.lstsq(m, rhs, rcond=None)[0]
    return np.clip(out, 0.005, slip_max)
