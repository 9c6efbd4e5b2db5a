"""Fly the sim-to-SITL table: N whole `lander fly` flights per scenario, each against a fresh boot.

    PX4_SITL=../shared/sitl/px4 ARDUPILOT_SITL=../shared/sitl/ardupilot \\
        python bench/sitl_table.py --flights 10 --out runs/sitl-table

One JSON line per flight is appended to OUT/flights.jsonl as it ends (a re-run skips the flights
already there), then the table is printed: landed, touchdown error by truth (p50/p95) and time to
land (first detection to first contact, p50/p95) per scenario, beside the lockstep simulator's
figures for the same scenario and as many seeds.  Real time: about a minute a flight.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = {
    "px4": ROOT / "missions/px4-sitl-virtual-camera.yaml",
    "ardupilot": ROOT / "missions/ardupilot-sitl-virtual-camera.yaml",
}

# (autopilot, scenario, overrides of the shipped mission)
SCENARIOS: list[tuple[str, str, dict[str, object]]] = [
    ("px4", "stationary", {"sim.ugv.path": "stationary", "sim.ugv.start_ned_m": [2.0, 1.0]}),
    ("px4", "straight 1 m/s", {"sim.ugv.speed_mps": 1.0}),
    ("px4", "straight 2 m/s", {"sim.ugv.speed_mps": 2.0}),
    ("px4", "circle 1 m/s r4", {"sim.ugv.path": "circle", "sim.ugv.speed_mps": 1.0}),
    ("ardupilot", "stationary", {"sim.ugv.path": "stationary", "sim.ugv.start_ned_m": [2.0, 1.0]}),
    ("ardupilot", "straight 1 m/s", {"sim.ugv.speed_mps": 1.0}),
]


def _pct(values: list[float], q: float) -> str:
    return f"{np.percentile(values, q):.3f}" if values else "  n/a"


def _lockstep(autopilot: str, overrides: dict[str, object], seeds: int) -> list[dict[str, Any]]:
    """The same scenario in the lockstep simulator: the mission with the fake autopilot built in."""
    import tempfile

    import yaml

    from lander.campaign.executors import LocalExecutor
    from lander.campaign.runner import run_in_memory
    from lander.campaign.spec import load_campaign

    spec = {
        "name": "sitl-table-lockstep",
        "missions": [str(MISSIONS[autopilot])],
        "seeds": seeds,
        "set": {**overrides, "sim.vehicle": "internal"},
    }
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "spec.yaml"
        path.write_text(yaml.safe_dump(spec))
        return run_in_memory(load_campaign(path), LocalExecutor(jobs=2))


def _row(name: str, runs: list[dict[str, Any]]) -> str:
    landed = [r for r in runs if r.get("outcome") == "landed"]
    errors = [float(r["touchdown_error_m"]) for r in runs if r.get("touchdown_error_m") is not None]
    times = [float(r["time_to_land_s"]) for r in landed if r.get("time_to_land_s") is not None]
    outcomes: dict[str, int] = {}
    for r in runs:
        outcomes[str(r.get("outcome"))] = outcomes.get(str(r.get("outcome")), 0) + 1
    return (
        f"| {name} | {len(landed)}/{len(runs)} | {_pct(errors, 50)} / {_pct(errors, 95)} | "
        f"{_pct(times, 50)} / {_pct(times, 95)} | {outcomes} |"
    )


def main() -> int:
    from lander.sim.sitl import SitlError, fly, locate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=10)
    ap.add_argument("--out", type=Path, default=ROOT / "runs/sitl-table")
    ap.add_argument("--only", default="", help="autopilot (px4 | ardupilot) to fly alone")
    ap.add_argument("--scenario", default="", help="fly only the scenarios whose name contains this")
    ap.add_argument("--no-lockstep", action="store_true", help="skip the lockstep column")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "flights.jsonl"
    done: list[dict[str, Any]] = []
    if store.exists():
        done = [json.loads(line) for line in store.read_text().splitlines() if line.strip()]
    scenarios = [s for s in SCENARIOS if (not args.only or s[0] == args.only) and args.scenario in s[1]]
    for autopilot, name, overrides in scenarios:
        try:
            install = locate(autopilot)  # type: ignore[arg-type]
        except SitlError as exc:
            print(f"sitl_table: {exc}", file=sys.stderr)
            return 2
        for i in range(args.flights):
            if any(d["autopilot"] == autopilot and d["scenario"] == name and d["flight"] == i for d in done):
                continue
            out_dir = args.out / autopilot / name.replace(" ", "_").replace("/", "") / f"{i:02d}"
            if out_dir.exists():
                import shutil

                shutil.rmtree(out_dir)
            summary = fly(install, MISSIONS[autopilot], out_dir, overrides)
            record = {"autopilot": autopilot, "scenario": name, "flight": i, **summary}
            record.pop("transitions", None)
            with store.open("a") as f:
                f.write(json.dumps(record) + "\n")
            done.append(record)
            print(
                f"{autopilot} {name} #{i}: {summary.get('outcome')} err {summary.get('touchdown_error_m')} "
                f"t {summary.get('time_to_land_s')} exit {summary.get('exit_code')}",
                flush=True,
            )
    print(
        "\n| autopilot, scenario | landed | error by truth p50 / p95 (m) "
        "| time to land p50 / p95 (s) | outcomes |"
    )
    print("|---|---|---|---|---|")
    for autopilot, name, overrides in scenarios:
        runs = [d for d in done if d["autopilot"] == autopilot and d["scenario"] == name]
        print(_row(f"{autopilot} SITL, {name}", runs))
        if not args.no_lockstep:
            print(
                _row(
                    f"lockstep, {name} ({autopilot} mission)",
                    _lockstep(autopilot, overrides, len(runs) or 10),
                )
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
