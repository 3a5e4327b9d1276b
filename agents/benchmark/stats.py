"""Statistics of normalised scores over training seeds (Agarwal et al. 2021, ``rliable``).

A policy's **score matrix** has one row per run (training seed) and one column per task
(benchmark cell): ``scores[n, m]`` is the normalised score of run ``n`` on cell ``m``. From it:

* the **IQM** (interquartile mean: the mean of the middle 50 % of all runs x tasks scores,
  ``rliable.metrics.aggregate_iqm``) and the **mean** (``aggregate_mean``), each with a 95 %
  **stratified bootstrap** confidence interval: each bootstrap sample redraws, for every task
  separately, ``N`` runs with replacement from that task's ``N`` runs, and the interval is the
  2.5-97.5 percentiles of the aggregate over the samples (rliable's ``StratifiedBootstrap``,
  "percentile" method, tasks not resampled);
* the **probability of improvement** over Bosch, P(X > Y) averaged over tasks
  (``rliable.metrics.probability_of_improvement``: per task the Mann-Whitney U statistic over
  runs x runs pairs; Bosch is deterministic, one run of score 0);
* the **performance profile**: the fraction of runs x tasks with score > tau, for tau on a grid,
  with pointwise bootstrap intervals (rliable's ``score_distributions``), plotted with
  ``rliable.plot_utils.plot_performance_profiles``.

Needs the optional extra ``pip install "abs_gym[benchmark]"`` (rliable). The bootstrap is done
here in NumPy, the same resampling as rliable's: rliable's own (``rliable.library``) goes through
``arch``, and the ``arch`` releases rliable 1.2 accepts (< 8) do not import with pandas 3. NaN
scores (undefined cells) are left out of a run's aggregate: tasks with a NaN for any run are
dropped from that policy's matrix, and the dropped cells are reported.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from abs_gym.errors import ConfigError

#: bootstrap replications and the seed of their generator (fixed: the same CIs every run)
BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0
CI_SIZE = 0.95
#: the fewest training seeds the benchmark reports statistics over
MIN_SEEDS = 5


def _rliable_metrics():
    try:
        from rliable import metrics
    except ImportError as exc:
        raise ConfigError(
            f"the benchmark's statistics need rliable ({exc}): pip install 'abs_gym[benchmark]'"
        ) from None
    return metrics


def check_matrix(scores) -> np.ndarray:
    """A finite 2-D (runs x tasks) float array, or ConfigError."""
    a = np.asarray(scores, dtype=float)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ConfigError(f"a score matrix is runs x tasks (2-D, non-empty), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ConfigError("a score matrix must be finite (drop undefined cells first)")
    return a


def iqm(scores) -> float:
    """Interquartile mean over all runs x tasks (rliable.metrics.aggregate_iqm)."""
    return float(_rliable_metrics().aggregate_iqm(check_matrix(scores)))


def mean(scores) -> float:
    """Mean over all runs x tasks (rliable.metrics.aggregate_mean: mean of the task means)."""
    return float(_rliable_metrics().aggregate_mean(check_matrix(scores)))


def probability_of_improvement(x, y) -> float:
    """P(X > Y) averaged over tasks (rliable.metrics.probability_of_improvement)."""
    x, y = check_matrix(x), check_matrix(y)
    if x.shape[1] != y.shape[1]:
        raise ConfigError(f"X and Y need the same tasks, got {x.shape[1]} and {y.shape[1]}")
    return float(_rliable_metrics().probability_of_improvement(x, y))


def _poi_fast(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + 0.5 P(X = Y) per task (= U / (n_x n_y)), averaged: vectorised for the
    bootstrap. rliable gives 0.5 to a task where X's and Y's runs are identical arrays."""
    gt = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    eq = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(gt + 0.5 * eq))


def bootstrap_samples(scores, reps: int = BOOTSTRAP_REPS, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """``reps`` stratified bootstrap samples (reps x runs x tasks) of the runs x tasks
    ``scores``: for every task separately, its runs drawn with replacement (tasks kept)."""
    a = check_matrix(scores)
    n, m = a.shape
    idx = np.random.default_rng(seed).integers(0, n, size=(reps, n, m))
    return a[idx, np.arange(m)[None, None, :]]


def percentile_interval(values, size: float = CI_SIZE) -> np.ndarray:
    """(lower, upper) percentiles of coverage ``size`` over the first axis."""
    alpha = (1.0 - size) / 2
    return np.quantile(np.asarray(values, dtype=float), [alpha, 1.0 - alpha], axis=0)


def stratified_bootstrap(
    scores,
    func: Callable[[np.ndarray], np.ndarray | float],
    reps: int = BOOTSTRAP_REPS,
    size: float = CI_SIZE,
    seed: int = BOOTSTRAP_SEED,
) -> tuple[np.ndarray, np.ndarray]:
    """(point, (lower, upper)) of ``func`` on the runs x tasks ``scores``: runs resampled with
    replacement within each task (:func:`bootstrap_samples`), percentile interval."""
    a = check_matrix(scores)
    point = np.atleast_1d(np.asarray(func(a), dtype=float))
    samples = np.array([np.atleast_1d(func(b)) for b in bootstrap_samples(a, reps, seed)])
    return point, percentile_interval(samples, size)


def _iqm_many(b: np.ndarray) -> np.ndarray:
    """IQM of each sample of a reps x runs x tasks array (scipy's trim_mean, as rliable)."""
    import scipy.stats

    return scipy.stats.trim_mean(b.reshape(b.shape[0], -1), proportiontocut=0.25, axis=1)


def _poi_many(b: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:func:`_poi_fast` of each sample of a reps x runs x tasks array."""
    gt = (b[:, :, None, :] > y[None, None, :, :]).mean(axis=(1, 2))
    eq = (b[:, :, None, :] == y[None, None, :, :]).mean(axis=(1, 2))
    return (gt + 0.5 * eq).mean(axis=1)


def score_distribution(scores, taus) -> np.ndarray:
    """Fraction of runs x tasks with score > tau, per tau (rliable's score_distributions)."""
    a = np.asarray(scores, dtype=float).reshape(-1, 1)
    return (a > np.asarray(taus, dtype=float)[None, :]).mean(axis=0)


@dataclasses.dataclass
class GroupStats:
    """The aggregates of one policy group on one split (``ci``: (lower, upper), 95 %)."""

    policy: str
    split: str
    runs: int
    tasks: int
    dropped_cells: list[str]
    iqm: float
    iqm_ci: tuple[float, float]
    mean: float
    mean_ci: tuple[float, float]
    p_improve_bosch: float
    p_improve_ci: tuple[float, float]
    profile: list[float]
    profile_ci: list[list[float]]
    note: str = ""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


#: the thresholds of the performance profiles (normalised score)
PROFILE_TAUS = np.round(np.linspace(-1.0, 1.25, 46), 4)


def score_matrix(
    rows: Sequence[Mapping], policy: str, split: str
) -> tuple[np.ndarray, list[str], list[str], list[str]]:
    """(runs x cells matrix, the cells kept, the cells dropped (NaN for some run), the runs)
    of ``policy`` on ``split`` from benchmark rows (``policy``, ``run``, ``split``, ``cell``,
    ``normalised_score``)."""
    sel = [r for r in rows if r["policy"] == policy and r["split"] == split]
    if not sel:
        raise ConfigError(f"no rows of policy {policy!r} on split {split!r}")
    runs = list(dict.fromkeys(str(r.get("run", "-")) for r in sel))
    cells = list(dict.fromkeys(r["cell"] for r in sel))
    a = np.full((len(runs), len(cells)), np.nan)
    for r in sel:
        v = r["normalised_score"]
        a[runs.index(str(r.get("run", "-"))), cells.index(r["cell"])] = np.nan if v is None else v
    keep = np.isfinite(a).all(axis=0)
    kept = [c for c, k in zip(cells, keep, strict=True) if k]
    dropped = [c for c, k in zip(cells, keep, strict=True) if not k]
    return a[:, keep], kept, dropped, runs


def group_stats(
    rows: Sequence[Mapping],
    policy: str,
    split: str,
    reps: int = BOOTSTRAP_REPS,
    seed: int = BOOTSTRAP_SEED,
) -> GroupStats:
    """IQM, mean and P(improvement over Bosch) with 95 % stratified bootstrap CIs, and the
    performance profile, of ``policy`` on ``split`` (module docstring)."""
    metrics = _rliable_metrics()
    a, kept, dropped, runs = score_matrix(rows, policy, split)
    if a.shape[1] == 0:
        raise ConfigError(f"{policy} on {split}: no cell with a defined normalised score")
    bosch = np.zeros((1, a.shape[1]))
    p_iqm, p_mean = metrics.aggregate_iqm(a), metrics.aggregate_mean(a)
    p_poi = probability_of_improvement(a, bosch)
    prof = score_distribution(a, PROFILE_TAUS)
    b = bootstrap_samples(a, reps, seed)
    ci_iqm = percentile_interval(_iqm_many(b))
    ci_mean = percentile_interval(b.mean(axis=1).mean(axis=1))  # mean of the task means
    ci_poi = percentile_interval(_poi_many(b, bosch))
    flat = b.reshape(b.shape[0], -1)
    ci_prof = percentile_interval((flat[:, :, None] > PROFILE_TAUS[None, None, :]).mean(axis=1))
    note = ""
    if len(runs) < MIN_SEEDS:
        note = f"{len(runs)} run(s): fewer than {MIN_SEEDS} training seeds, the CI shows no seed spread"
    return GroupStats(
        policy=policy,
        split=split,
        runs=len(runs),
        tasks=a.shape[1],
        dropped_cells=dropped,
        iqm=float(p_iqm),
        iqm_ci=(float(ci_iqm[0]), float(ci_iqm[1])),
        mean=float(p_mean),
        mean_ci=(float(ci_mean[0]), float(ci_mean[1])),
        p_improve_bosch=float(p_poi),
        p_improve_ci=(float(ci_poi[0]), float(ci_poi[1])),
        profile=[float(v) for v in prof],
        profile_ci=[[float(v) for v in ci_prof[0]], [float(v) for v in ci_prof[1]]],
        note=note,
    )


def empty_stats(policy: str, split: str, note: str) -> GroupStats:
    """The :class:`GroupStats` of a group without any defined score (NaNs and the reason)."""
    nan = math.nan
    return GroupStats(
        policy, split, 0, 0, [], nan, (nan, nan), nan, (nan, nan), nan, (nan, nan), [], [], note
    )


def profile_colors(names: Sequence[str]) -> dict:
    """One colour per group: matplotlib's tab10 up to ten groups, tab20 up to twenty, then
    tab20 again (a leaderboard has more groups than the default cycle's ten colours)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if len(names) <= 10 else "tab20"]
    return {n: cmap(i % cmap.N) for i, n in enumerate(names)}


def plot_profiles(stats: Sequence[GroupStats], path, title: str = "") -> None:
    """The performance profiles of ``stats`` (one split) as a figure at ``path``
    (rliable.plot_utils.plot_performance_profiles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from abs_gym._png import save_png

    try:
        from rliable import plot_utils
    except ImportError as exc:
        raise ConfigError(f"performance profiles need rliable ({exc})") from None
    stats = [s for s in stats if s.profile]
    profiles = {s.policy: np.asarray(s.profile) for s in stats}
    cis = {s.policy: np.asarray(s.profile_ci) for s in stats}
    fig, ax = plt.subplots(figsize=(9, 4.5))
    plot_utils.plot_performance_profiles(
        profiles,
        PROFILE_TAUS,
        performance_profile_cis=cis,
        colors=profile_colors(list(profiles)),
        xlabel=r"normalised score $\tau$ (0 = Bosch, 1 = ceiling)",
        ylabel=r"fraction of runs x cells with score $> \tau$",
        ax=ax,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")  # beside the axes
    if title:
        ax.set_title(title)
    fig.tight_layout()
    save_png(fig, path, dpi=120)  # a palette PNG (the docs' size budget)
    plt.close(fig)
