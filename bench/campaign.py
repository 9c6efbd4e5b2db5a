"""Every mission in missions/ over N seeds: the success statistics the issues ask for."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from lander.config import load_mission
from lander.sim.campaign import run_seeds, summarize


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--glob", default="*.yaml")
    parser.add_argument("--json", type=Path, help="also write all results here")
    args = parser.parse_args()
    everything = {}
    for path in sorted(Path("missions").glob(args.glob)):
        mission = load_mission(path)
        if mission.sim is None:
            continue
        seeds = list(range(mission.sim.seed, mission.sim.seed + args.seeds))
        results = run_seeds(mission, seeds, jobs=args.jobs)
        s = summarize(results)
        outcomes: dict[str, int] = {}
        for r in results:
            outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        t, e = s["time_to_land_s"], s["touchdown_error_m"]
        fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
        print(
            f"{mission.name:24s} landed {s['landed']:2d}/{s['runs']:2d}"
            f"  time p50 {fmt(t['p50'])} p95 {fmt(t['p95'])} s"
            f"  error p50 {fmt(e['p50'])} p95 {fmt(e['p95'])} m  {outcomes}",
            flush=True,
        )
        everything[mission.name] = {"summary": s, "runs": [r.as_json() for r in results]}
    if args.json:
        args.json.write_text(json.dumps(everything, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
