"""`lander campaign run | report | compare | schema`, and `lander sim --seeds N` on top of it."""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from lander.campaign.executors import Executor, ExecutorError, LocalExecutor, RayExecutor
from lander.campaign.runs import why_not_landed
from lander.campaign.spec import Campaign
from lander.campaign.stats import percentile
from lander.campaign.store import StoreError
from lander.summary import ON_THE_PAD, retries_words

EXIT_BAD_INPUT = 2


def _err(msg: str) -> None:
    print(f"lander: {msg}", file=sys.stderr)


def _flies_without_a_link(campaign: Campaign) -> str | None:
    for cell in campaign.cells:
        sim = cell.mission.sim
        if sim is not None and sim.faults.link_drop_at_s is not None:
            return (
                f"cell {cell.label}: sim.faults.link_drop_at_s needs a MAVLink link; the lockstep "
                "simulator has none: fly it with `lander fly`"
            )
    return None


def _executor(args: argparse.Namespace, record_dir: str | None = None) -> Executor:
    if args.executor == "ray":
        return RayExecutor(args.ray_address, args.jobs, record_dir)
    return LocalExecutor(args.jobs, record_dir)


def summary_of(records: list[dict[str, Any]]) -> dict[str, Any]:
    landed = [r for r in records if r.get("outcome") == "landed"]

    def pct(key: str) -> dict[str, float | None]:
        values = [float(r[key]) for r in landed if r.get(key) is not None]
        return {"p50": percentile(values, 50), "p95": percentile(values, 95)}

    return {
        "runs": len(records),
        "landed": len(landed),
        "success_rate": len(landed) / len(records) if records else 0.0,
        "time_to_land_s": pct("time_to_land_s"),
        "touchdown_error_m": pct("touchdown_error_m"),
    }


def not_landed_counts(records: list[dict[str, Any]]) -> Counter[str]:
    """How the runs that did not land ended: outcome and why."""
    ended = (r for r in records if r.get("outcome") != "landed")
    return Counter(f"{r.get('outcome')}: {why_not_landed(r)}" for r in ended)


def run_line(r: dict[str, Any]) -> str:
    """One run as a person reads it: how it ended and why, where and how fast it touched down."""
    parts = [str(r.get("outcome"))]
    if r.get("outcome") != "landed":
        parts[0] += f" — {why_not_landed(r)}"
    if r.get("touchdown_error_m") is not None:
        parts.append(f"{r['touchdown_error_m']:.3f} m from the centre")
    speed = r.get("touchdown_rel_speed_mps")
    if speed is not None and r.get("outcome") in ON_THE_PAD:
        parts.append(f"contact {speed[1]:.2f} m/s down, {speed[0]:.2f} m/s across")
    if r.get("time_to_land_s") is not None:
        parts.append(f"{r['time_to_land_s']:.1f} s from first detection")
    parts.append(retries_words(int(r.get("retries") or 0)))
    return ", ".join(parts)


def cmd_run(args: argparse.Namespace) -> int:
    from lander.campaign.report import cell_table, load_stats
    from lander.campaign.runner import run_campaign
    from lander.campaign.spec import load_campaign

    campaign = load_campaign(args.spec)
    problem = _flies_without_a_link(campaign)
    if problem:
        _err(f"{args.spec}: {problem}")
        return EXIT_BAD_INPUT
    out = Path(args.out)
    try:
        result = run_campaign(campaign, out, _executor(args))
    except (StoreError, ExecutorError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    for line in cell_table(load_stats(out)):
        print(line)
    errors = [r for r in result.records if r.get("outcome") == "error"]
    print(f"{len(result.records)} runs in {out / 'runs.jsonl'} ({result.ran} now, {result.skipped} before)")
    print(f"report: lander campaign report {out}")
    if errors:
        _err(f"{len(errors)} runs raised; their errors and tracebacks are in runs.jsonl")
        return 1
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from lander.campaign.report import cell_table, load_stats, write_report

    directory = Path(args.dir)
    try:
        path = write_report(directory, Path(args.out) if args.out else None)
        stats = load_stats(directory)
    except StoreError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    for line in cell_table(stats):
        print(line)
    print(f"report: {path}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from lander.campaign.compare import as_json, compare, render

    try:
        result = compare(Path(args.base), Path(args.new), args.alpha)
    except StoreError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    if result.matched_runs == 0:
        _err("no run of one is in the other: compare campaigns of the same spec and seeds")
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(as_json(result)))
    else:
        for line in render(result):
            print(line)
    return 1 if result.regressions else 0


def cmd_schema(args: argparse.Namespace) -> int:
    from lander.campaign.spec import campaign_schema

    print(json.dumps(campaign_schema(), indent=2))
    return 0


def cmd_sim(args: argparse.Namespace) -> int:
    """One mission over N seeds, through the campaign runner, stored nowhere."""
    from lander.campaign.runner import run_in_memory
    from lander.campaign.spec import single_mission
    from lander.config import load_mission

    mission = load_mission(args.config)
    if mission.sim is None:
        _err(f"{args.config} has no `sim:` section: nothing to simulate")
        return EXIT_BAD_INPUT
    if args.seeds < 1:
        _err("--seeds must be at least 1")
        return EXIT_BAD_INPUT
    seeds = list(range(mission.sim.seed, mission.sim.seed + args.seeds))
    campaign = single_mission(args.config, seeds)
    problem = _flies_without_a_link(campaign)
    if problem:
        _err(f"{args.config}: {problem}")
        return EXIT_BAD_INPUT
    if args.record:
        Path(args.record).mkdir(parents=True, exist_ok=True)
    records = run_in_memory(campaign, LocalExecutor(args.jobs, args.record))
    summary = summary_of(records)
    keys = ("seed", "outcome", "time_to_land_s", "touchdown_error_m", "touchdown_rel_speed_mps", "retries")
    if args.json:
        print(json.dumps({"runs": [{k: r.get(k) for k in keys} for r in records], "summary": summary}))
        return 0
    print(f"mission {mission.name}: {summary['landed']}/{summary['runs']} landed")
    for r in records:
        print(f"  seed {r['seed']}: {run_line(r)}")
    t, e = summary["time_to_land_s"], summary["touchdown_error_m"]
    if t["p50"] is not None:
        print(
            f"time to land p50 {t['p50']:.1f} s, p95 {t['p95']:.1f} s; "
            f"touchdown error p50 {e['p50']:.3f} m, p95 {e['p95']:.3f} m"
        )
    for why, n in not_landed_counts(records).most_common():
        print(f"not landed, {n} of {len(records)}: {why}")
    return 1 if any(r.get("outcome") == "error" for r in records) else 0


def add_parsers(sub: Any) -> None:
    p = sub.add_parser(
        "campaign", help="run, report and compare landing campaigns (grids of scenarios × seeds)"
    )
    csub = p.add_subparsers(dest="campaign_command", required=True)

    r = csub.add_parser("run", help="run a campaign spec into a directory (resumes what is there)")
    r.add_argument("spec", help="a campaign spec (YAML), e.g. campaigns/shipped.yaml")
    r.add_argument(
        "--out", required=True, metavar="DIR", help="results: DIR/runs.jsonl, the spec and its cells"
    )
    r.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="local: processes on this machine; ray: a Ray cluster (pip install 'lander[ray]') "
        "(default %(default)s)",
    )
    r.add_argument("--jobs", type=int, help="parallel runs (default: every CPU)")
    r.add_argument(
        "--ray-address",
        default="auto",
        help="Ray cluster: auto (one `ray start` made), HOST:PORT, or local (a private one) "
        "(default %(default)s)",
    )
    r.set_defaults(func=cmd_run)

    r = csub.add_parser("report", help="statistics, plots and report.md of a campaign directory")
    r.add_argument("dir", help="a campaign directory (lander campaign run --out)")
    r.add_argument("--out", metavar="REPORT_DIR", help="default: DIR/report")
    r.set_defaults(func=cmd_report)

    r = csub.add_parser(
        "compare", help="paired tests between two campaign directories; exit 1 on a regression"
    )
    r.add_argument("base", help="the campaign directory to compare against")
    r.add_argument("new", help="the campaign directory of the change, same spec and seeds")
    r.add_argument(
        "--alpha",
        type=float,
        default=0.05,
        help="family-wise significance level, Holm-corrected (default %(default)s)",
    )
    r.add_argument("--json", action="store_true", help="print the comparison as one JSON object")
    r.set_defaults(func=cmd_compare)

    r = csub.add_parser("schema", help="print the JSON Schema of a campaign file")
    r.set_defaults(func=cmd_schema)
