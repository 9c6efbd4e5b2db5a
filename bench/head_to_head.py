"""The head-to-head: lander's offboard controller against the autopilot's own precision landing
fed by lander (delegate mode), on the same scenarios, on PX4 SITL and on ArduPilot SITL.

    PX4_SITL=../shared/sitl/px4 ARDUPILOT_SITL=../shared/sitl/ardupilot \\
        python bench/head_to_head.py --flights 10 --out runs/head-to-head

Every flight is a whole `lander fly` against a fresh boot (``lander.sim.sitl.fly``) with the same
virtual robot, camera, perception and estimator; only ``controller.mode`` differs.  Flights are
flown round-robin (flight 0 of every configuration, then flight 1, ...), so a run stopped early
leaves a balanced table, and a re-run skips what OUT/flights.jsonl already holds.  Real time:
about 1.5-2 minutes a flight with the boot, so 10 flights of 21 configurations (PX4's pad at rest
flown a third way, ``delegate, on the pad``: px4-sitl-delegate-parked) take about 6 hours
(two runs with --only px4 and --only ardupilot side by side take about half that).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = {
    "px4": ROOT / "missions/px4-sitl-virtual-camera.yaml",
    "ardupilot": ROOT / "missions/ardupilot-sitl-virtual-camera.yaml",
}
# PX4's delegate mode on the pad at rest is flown a second way, navigating on the pad (a mission
# for a parked robot: docs/delegate.md); its own mode in the table
ON_THE_PAD = ("px4", "stationary", "delegate, on the pad", ROOT / "missions/px4-sitl-delegate-parked.yaml")
# ArduPilot's precision landing is configured at boot (AC_PrecLand picks its backend then)
BOOT_PARAMS: dict[str, dict[str, float]] = {"px4": {}, "ardupilot": {"PLND_ENABLED": 1, "PLND_TYPE": 1}}
SCENARIOS: list[tuple[str, dict[str, object]]] = [
    ("stationary", {"sim.ugv.path": "stationary", "sim.ugv.start_ned_m": [2.0, 1.0]}),
    ("straight 0.5 m/s", {"sim.ugv.speed_mps": 0.5}),
    ("straight 1 m/s", {"sim.ugv.speed_mps": 1.0}),
    ("straight 2 m/s", {"sim.ugv.speed_mps": 2.0}),
    ("circle 1 m/s r4", {"sim.ugv.path": "circle", "sim.ugv.speed_mps": 1.0}),
]
MODES = ("offboard", "delegate")
# every flight: a landing that has not happened in 90 s will not (offboard lands in under 30 s);
# PX4's precision landing following a moving target never descends, and 180 s each cost hours
COMMON: dict[str, object] = {"fsm.mission_timeout_s": 90.0}


Config = tuple[str, str, str, dict[str, object]]  # autopilot, scenario, mode, mission overrides


def _configs(only: str, scenario: str, modes: tuple[str, ...]) -> list[Config]:
    configs = [
        (autopilot, name, mode, overrides)
        for autopilot in MISSIONS
        if not only or autopilot == only
        for name, overrides in SCENARIOS
        if scenario in name
        for mode in modes
    ]
    autopilot, name, mode, _ = ON_THE_PAD
    if (not only or only == autopilot) and scenario in name and "delegate" in modes:
        configs.append((autopilot, name, mode, dict(SCENARIOS[0][1])))
    return configs


def _order(label: tuple[str, str, str]) -> tuple[int, int, str]:
    autopilot, name, mode = label
    scenario = next((i for i, (n, _) in enumerate(SCENARIOS) if n == name), len(SCENARIOS))
    return (list(MISSIONS).index(autopilot), scenario, mode)


def _autopilot_searches(out_dir: Path) -> int:
    """How often the autopilot's own precision landing went back to search (its retries)."""
    log = out_dir / "sitl" / "autopilot.log"
    if not log.exists():
        return 0
    text = log.read_text(errors="replace")
    return text.count("search altitude")  # PX4's navigator: "Climbing to / Moving to search altitude"


def _pct(values: list[float], q: float) -> str:
    return f"{np.percentile(values, q):.3f}" if values else "–"


def row(label: str, runs: list[dict[str, Any]]) -> str:
    landed = [r for r in runs if r.get("outcome") == "landed"]
    errors = [float(r["touchdown_error_m"]) for r in runs if r.get("touchdown_error_m") is not None]
    times = [float(r["time_to_land_s"]) for r in landed if r.get("time_to_land_s") is not None]
    retries = [int(r.get("retries") or 0) + int(r.get("autopilot_searches") or 0) for r in runs]
    outcomes: dict[str, int] = {}
    for r in runs:
        outcomes[str(r.get("outcome"))] = outcomes.get(str(r.get("outcome")), 0) + 1
    mean_retries = f"{np.mean(retries):.1f}" if retries else "–"
    return (
        f"| {label} | {len(landed)}/{len(runs)} | {_pct(errors, 50)} / {_pct(errors, 95)} | "
        f"{_pct(times, 50)} | {mean_retries} | {outcomes} |"
    )


def main() -> int:
    from lander.sim.sitl import SitlError, fly, locate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=10, help="flights per configuration (default 10)")
    ap.add_argument("--out", type=Path, default=ROOT / "runs/head-to-head")
    ap.add_argument("--only", default="", help="fly one autopilot alone: px4 or ardupilot")
    ap.add_argument("--scenario", default="", help="fly only the scenarios whose name contains this")
    ap.add_argument("--mode", choices=MODES, help="fly one mode alone")
    ap.add_argument(
        "--plnd-options",
        type=int,
        help="ArduPilot's PLND_OPTIONS at boot (1: a moving landing target); its flights are their own "
        "mode in the table, `delegate, PLND_OPTIONS N`",
    )
    ap.add_argument("--table", action="store_true", help="print the table of what is there, fly nothing")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "flights.jsonl"
    done = [json.loads(ln) for ln in store.read_text().splitlines() if ln.strip()] if store.exists() else []
    modes = (args.mode,) if args.mode else MODES
    configs = _configs(args.only, args.scenario, modes)
    variant = "" if args.plnd_options is None else f", PLND_OPTIONS {args.plnd_options}"
    have = {(d["autopilot"], d["scenario"], d["mode"], d["flight"]) for d in done}
    for i in range(0 if args.table else args.flights):
        for autopilot, name, config_mode, overrides in configs:
            on_the_pad = (autopilot, name, config_mode) == ON_THE_PAD[:3]
            base_mode = "delegate" if on_the_pad else config_mode
            mode = config_mode if on_the_pad else base_mode + (variant if base_mode == "delegate" else "")
            mission_path = ON_THE_PAD[3] if on_the_pad else MISSIONS[autopilot]
            if (autopilot, name, mode, i) in have:
                continue
            try:
                install = locate(autopilot)  # type: ignore[arg-type]
            except SitlError as exc:
                print(f"head_to_head: {exc}", file=sys.stderr)
                return 2
            # no commas or spaces in the path: ArduPilot's --defaults is a comma-separated list
            folder = [part.replace(" ", "_").replace("/", "").replace(",", "") for part in (name, mode)]
            out_dir = args.out / autopilot / folder[0] / folder[1] / f"{i:02d}"
            shutil.rmtree(out_dir, ignore_errors=True)
            params: dict[str, float] = dict(BOOT_PARAMS[autopilot])
            if args.plnd_options is not None and autopilot == "ardupilot":
                params["PLND_OPTIONS"] = args.plnd_options
            summary = fly(
                install,
                mission_path,
                out_dir,
                {**COMMON, **overrides, "controller.mode": base_mode},
                params=params,
            )
            record = {"autopilot": autopilot, "scenario": name, "mode": mode, "flight": i, **summary}
            record["autopilot_searches"] = _autopilot_searches(out_dir) if base_mode == "delegate" else 0
            record.pop("transitions", None)
            with store.open("a") as f:
                f.write(json.dumps(record) + "\n")
            done.append(record)
            print(
                f"{autopilot} {name} {mode} #{i}: {summary.get('outcome')} "
                f"err {summary.get('touchdown_error_m')} t {summary.get('time_to_land_s')}",
                flush=True,
            )
    print(
        "\n| autopilot, scenario, mode | landed | error by truth p50 / p95 (m) | time to land p50 (s) "
        "| retries (lander's + the autopilot's searches), mean | outcomes |"
    )
    print("|---|---|---|---|---|---|")
    labels = sorted({(d["autopilot"], d["scenario"], d["mode"]) for d in done}, key=_order)
    for autopilot, name, mode in labels:
        if (autopilot, name, mode.split(",")[0]) not in {(a, n, m) for a, n, m, _ in configs}:
            continue
        runs = [d for d in done if (d["autopilot"], d["scenario"], d["mode"]) == (autopilot, name, mode)]
        print(row(f"{autopilot}, {name}, {mode}", runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
