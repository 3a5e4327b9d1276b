"""``python -m abs_gym.paper`` (= ``abs-gym paper``): run the study, write its tables and figures
(options: :mod:`abs_gym.paper`, ``--help``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from abs_gym.paper.figures import write_figures
from abs_gym.paper.run import _DEFAULT_PROFILE, PROFILES, friction_scaling_arg, run_study
from abs_gym.paper.tables import tables, write_tables
from abs_gym.params.surface import FRICTION_SCALINGS
from abs_gym.params.transient import DAMP_RESIDUAL_V1
from abs_gym.sim.scenarios import PEDAL_APPLY_TIME, TURN_HAND_WHEEL_DEG

_DESCRIPTION = "Reproduction of the study's results (paper section 5, Tables 2-4, Figs 5-18)."


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    out = Path(args.out)
    study = run_study(
        quick=args.quick,
        progress=not args.no_progress,
        friction_scaling=args.friction_scaling,
        turn_hand_wheel_deg=args.turn_hand_wheel,
        ms_sigma_star=args.ms_sigma_star,
        abs_config=args.abs_config,
        profile=args.profile,
        dt=args.dt,
        pedal_apply_time_s=args.pedal_apply_time,
        cm_damping=args.cm_damping,
    )
    tabs = tables(study)
    write_tables(tabs, out)
    _write_settings_note(study["settings"], out / "tables.md")
    figs = []
    if not args.no_figures and (not args.quick or args.figures):
        figs = write_figures(study, out)
    print((out / "tables.md").read_text())
    print(f"wrote {len(tabs)} tables and {len(figs)} figures to {out}")
    return 0


def _write_settings_note(st: dict, tm: Path) -> None:
    """Head ``tables.md`` with the settings when they are not the package defaults."""
    if st != {**PROFILES["default"], "profile": "default"}:
        note = (
            f"Settings: profile '{st['profile']}': friction scaling '{st['friction_scaling']}', "
            f"turn hand-wheel {st['turn_hand_wheel_deg']:g} deg, pedal ramp "
            f"{st['pedal_apply_time_s']:g} s, modified string sigma* '{st['ms_sigma_star']}', "
            f"ABS {st['abs_config']}, dt {st['dt'] * 1e3:g} ms, contact-mass carcass damping "
            f"{st['cm_damping']:g} s (package defaults: "
            + ", ".join(str(v) for v in PROFILES["default"].values())
            + ").\n\n"
        )
        tm.write_text(note + tm.read_text())


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m abs_gym.paper", description=_DESCRIPTION)
    ap.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="reduced set for CI: dry only, straight + turn with ABS, turn without ABS, "
        "4-step pressure test, no figures unless --figures",
    )
    ap.add_argument("--figures", action="store_true", help="write figures in quick mode too")
    ap.add_argument("--no-figures", action="store_true", help="tables only")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--profile",
        choices=tuple(PROFILES),
        default="default",
        help="'default' (the package defaults, docs/paper.md 'The plant'; env -v2), 'v1' (the "
        "defaults of env -v1: contact-mass carcass damping 0.002 s) or 'v0' (the first "
        "release's: peak friction scaling, 90 deg turn, explicit sigma*, configs/abs/"
        "bosch_v0.yaml); the options below override single settings of the profile",
    )
    _add_setting_options(ap)
    return ap


def _add_setting_options(ap: argparse.ArgumentParser) -> None:
    """The options that override single settings of the profile."""
    ap.add_argument(
        "--friction-scaling",
        type=friction_scaling_arg,
        default=None,
        metavar="{" + ",".join(FRICTION_SCALINGS) + ",curve^K}",
        help="how a surface scales the tyre: 'curve' (the whole force-slip curve scales with mu, "
        "relaxation lengths with it, the carcass is the tyre's), 'peak' (LMUX/LMUY only: the "
        "peak slip falls with mu), 'curve_file_sigma' (as 'curve', with the file's "
        "relaxation lengths and a carcass scaled with mu) or 'curve^K', 0 <= K <= 1 (slip "
        "stiffnesses and relaxation lengths scale with mu^K, the carcass is the tyre's)",
    )
    ap.add_argument(
        "--turn-hand-wheel",
        type=float,
        default=None,
        metavar="DEG",
        help=f"hand-wheel angle of the turn [deg] (default {TURN_HAND_WHEEL_DEG:g}; the paper "
        "prints 90, profile v0)",
    )
    ap.add_argument(
        "--pedal-apply-time",
        type=float,
        default=None,
        metavar="SECONDS",
        help=f"the driver's pressure ramp to 120 bar [s] (default {PEDAL_APPLY_TIME:g})",
    )
    ap.add_argument(
        "--ms-sigma-star",
        choices=("explicit", "implicit", "kinematic"),
        default=None,
        help="closure of the modified string's sigma* (TransientParams.sigma_star)",
    )
    ap.add_argument(
        "--abs-config",
        default=None,
        metavar="YAML",
        help="Bosch ABS parameters: a file in configs/abs/ or a path",
    )
    ap.add_argument(
        "--dt",
        type=float,
        default=None,
        metavar="SECONDS",
        help="physics step (default 0.001; the 2 ms ECU period must be a whole multiple of it)",
    )
    ap.add_argument(
        "--cm-damping",
        type=float,
        default=None,
        metavar="SECONDS",
        help=f"carcass damping of the contact mass, c = SECONDS x carcass stiffness (default "
        f"{_DEFAULT_PROFILE['cm_damping']:g}, TMeasy's xi = 0.5 rule; {DAMP_RESIDUAL_V1:g} = "
        "MF-Swift's DAMP_RESIDUAL, "
        "env -v1; docs/paper.md)",
    )
