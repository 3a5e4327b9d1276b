"""Step-size convergence study of the 14-DOF simulator -> docs/convergence.md.

For each tyre model and manoeuvre, runs dt = 2, 1, 0.5, 0.25 ms and reports the braking
distance and the peak wheel force (max |F_x| over the wheels after the brake application) and
their relative change when the step is halved. Criterion: halving dt changes the
straight-line braking distance by < 0.5 % and the peak wheel force by < 1 %. Also: the scatter
of the closed-loop (Bosch ABS) braking distance over six steps.

    python -m studies.convergence_study [--out docs/convergence.md] [--quick]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from abs_gym.params.enums import TyreModel
from abs_gym.sim.api import simulate
from abs_gym.sim.simulator import DEFAULT_DT

DTS = (2e-3, 1e-3, 5e-4, 2.5e-4)
CASES = (
    ("straight", "dry", None),
    ("straight", "wet", None),
    ("turn", "dry", None),
    ("step_pressure", "dry", None),
    ("straight", "dry", "bosch"),
    ("turn", "dry", "bosch"),
)
V_HIGH = 3.0  # [m/s] the peak force is also reported over the part of the run above this speed
SCATTER_DTS = (1e-3, 5e-4, 4e-4, 2.5e-4, 2e-4, 1.25e-4)  # all divide the 2 ms ECU period


def _peak_above(r, v: float) -> float:
    tr = r.traces
    sel = (tr["t"] >= r.scenario.t_brake) & (tr["speed"] > v)
    return float(np.max(np.abs(tr["fx"][sel]))) if sel.any() else float("nan")


def study(quick: bool = False):
    rows = []
    dts = DTS[:3] if quick else DTS
    cases = (CASES[0], CASES[4]) if quick else CASES
    for scen, surf, ctrl in cases:
        for model in TyreModel:
            res = []
            for dt in dts:
                t0 = time.perf_counter()
                r = simulate(scen, model, surf, controller=ctrl, dt=dt)
                m = r.metrics
                wall = time.perf_counter() - t0
                res.append(
                    (
                        dt,
                        m["braking_distance_m"],
                        m["peak_wheel_force_N"],
                        wall,
                        _peak_above(r, V_HIGH),
                    )
                )
            rows.append((scen, surf, ctrl or "none", model.value, res))
    return rows


def closed_loop_scatter(quick: bool = False):
    """Braking distance of the closed loop (Bosch ABS, straight, dry) over several steps."""
    out = []
    dts = SCATTER_DTS[:3] if quick else SCATTER_DTS
    for model in TyreModel:
        d = [
            simulate("straight", model, "dry", controller="bosch", dt=dt).metrics[
                "braking_distance_m"
            ]
            for dt in dts
        ]
        out.append((model.value, dts, d))
    return out


def _pct(a: float, b: float) -> str:
    return f"{(a - b) / b * 100:+.3f} %"


_HEADER = [
    "# Step-size convergence study",
    "",
    "Produced by `python -m studies.convergence_study` (fixed-step integration, see "
    "`abs_gym/physics/integrate.py`). For each run: braking distance d and peak wheel force "
    "F (max |F_x| over the four wheels after the brake application); the change columns "
    "give the relative change from the previous (twice larger) step. Criterion: "
    "halving the step changes the straight-line d by < 0.5 % and F by < 1 %.",
    "",
    f"Default step chosen: **dt = {DEFAULT_DT * 1e3:g} ms** for all three tyre models.",
    "",
    "| manoeuvre | surface | ABS | tyre model | dt [ms] | d [m] | change d | F [N] | change F "
    f"| F above {V_HIGH:g} m/s [N] | change | wall [s] |",
    "|---|---|---|---|---|---|---|---|---|---|---|---|",
]

_NOTES = [
    "",
    "**Open loop (the plant: vehicle, tyres, brakes, modulator)**: at 1 ms every tyre model "
    "changes the straight-line braking distance by far less than 0.5 % and the peak wheel "
    "force by less than 1 % when the step is halved (the criterion above, used to choose "
    "the step); the open-loop turn passes as well.",
    "",
    "**Step-pressure test (Fig. 18 set-up)** and **low speed**: the distance converges; the "
    "peak wheel force over the whole run is reached in the last pulses near standstill "
    "(about 1 m/s), where the lightly damped wheel-tyre oscillation excited by the pulses "
    "makes its amplitude sensitive to small phase differences; the column 'F above "
    f"{V_HIGH:g} m/s' gives the peak over the part of the run above that speed.",
    "",
    "**Closed loop with the Bosch ABS**: the braking distance is not a smooth function of "
    "dt. The controller is event-driven (threshold crossings sampled every 2 ms ECU period, "
    "valve commands switching between -1/0/+1), so a round-off-sized change of the wheel "
    "speed can move one threshold crossing by one ECU period and change the later sequence "
    "of cycles; the distance then scatters from step to step without a trend. The last "
    "table gives that scatter over six steps (all dividing the ECU period); it is the "
    "resolution of any closed-loop comparison (e.g. between tyre models), and closed-loop "
    "results are best reported as distributions (several steps or small perturbations of "
    "the initial speed). A known amplifier is the low-speed end, where the string models' "
    "wheel-tyre torsional mode is lightly damped (damping ratio U/(2 sigma omega) ~ 0.03 at "
    "3 m/s, omega ~ 92 rad/s) and the ECU can keep releasing on the oscillating wheel speed "
    "until its low-speed cut-out (the paper's section 5.1 observation). This is a property "
    "of the controller/tyre interaction, not an integration error of the plant.",
    "",
    "Stiff states and why the step can stay at 1 ms: the contact-mass states are advanced by "
    "the tyre layer's L-stable ROS2 scheme and the string deflections by exponential "
    "integration (`abs_gym/physics/transient.py`), both stable at any step; the tyre sees "
    "the slip velocity at mid-step (wheel speed predicted from the previous rim force), "
    "which makes the staggered wheel/tyre coupling second order; the wheel spin's "
    "brake/rolling-resistance friction is an exact stick/slip update (no chatter at "
    "standstill, no reversal); the modulator resolves valve events inside the step; body "
    "and unsprung masses use semi-implicit (symplectic) Euler, whose stiffest mode "
    "(unsprung mass on tyre + spring, ~12 Hz) has omega*dt = 0.08 at 1 ms.",
    "",
]


def _run_rows(scen, surf, ctrl, model, res) -> list[str]:
    """The study table's rows of one run (one per step, each with its change from the last)."""
    out = []
    prev = None
    for dt, d, f, wall, fh in res:
        if prev is None:
            cd = cf = ch = "-"
        else:
            cd, cf, ch = _pct(d, prev[0]), _pct(f, prev[1]), _pct(fh, prev[2])
        out.append(
            f"| {scen} | {surf} | {ctrl} | {model} | {dt * 1e3:g} | {d:.3f} | {cd} | "
            f"{f:.1f} | {cf} | {fh:.1f} | {ch} | {wall:.2f} |"
        )
        prev = (d, f, fh)
    return out


def _verdict_row(scen, surf, ctrl, model, res) -> str | None:
    """The verdict row of one run at the default step (None without both steps)."""
    by_dt = {round(dt * 1e7): (d, f, fh) for dt, d, f, _, fh in res}
    a = by_dt.get(round(DEFAULT_DT * 1e7))
    b = by_dt.get(round(DEFAULT_DT / 2 * 1e7))
    if not (a and b):
        return None
    cd = abs(b[0] - a[0]) / a[0] * 100
    cf = abs(b[1] - a[1]) / a[1] * 100
    ch = abs(b[2] - a[2]) / a[2] * 100
    ok = "PASS" if (cd < 0.5 and cf < 1.0) else "FAIL"
    if ctrl != "none":
        ok += " (closed loop, see note)"
    elif scen != "straight":
        ok += " (not the criterion's manoeuvre)"
    return f"| {scen} | {surf} | {ctrl} | {model} | {cd:.3f} % | {cf:.3f} % | {ch:.3f} % | {ok} |"


def _scatter_table(scatter) -> list[str]:
    """The closed-loop scatter table (:func:`closed_loop_scatter`'s rows)."""
    dts = scatter[0][1]
    out = [
        "## Closed-loop scatter (Bosch ABS, straight, dry): braking distance [m] per step",
        "",
        "| tyre model | " + " | ".join(f"dt {dt * 1e3:g} ms" for dt in dts) + " | mean | std |",
        "|---|" + "---|" * (len(dts) + 2),
    ]
    for model, _, d in scatter:
        cells = " | ".join(f"{v:.2f}" for v in d)
        out.append(f"| {model} | {cells} | {np.mean(d):.2f} | {np.std(d):.2f} |")
    out.append("")
    return out


def to_markdown(rows, scatter=None) -> str:
    """docs/convergence.md from :func:`study`'s rows and :func:`closed_loop_scatter`'s."""
    out = list(_HEADER)
    verdict = []
    for row in rows:
        out += _run_rows(*row)
        v = _verdict_row(*row)
        if v is not None:
            verdict.append(v)
    out += [
        "",
        f"## Verdict at the default step (dt = {DEFAULT_DT * 1e3:g} ms -> {DEFAULT_DT * 5e2:g} ms)",
        "",
        f"| manoeuvre | surface | ABS | tyre model | change d | change F | change F above {V_HIGH:g} "
        "m/s | < 0.5 % / < 1 % |",
        "|---|---|---|---|---|---|---|---|",
        *verdict,
        *_NOTES,
    ]
    if scatter:
        out += _scatter_table(scatter)
    return "\n".join(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/convergence.md")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    md = to_markdown(study(args.quick), closed_loop_scatter(args.quick))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(md)
    print(md)


if __name__ == "__main__":
    main()
