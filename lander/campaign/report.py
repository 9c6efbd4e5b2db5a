"""A campaign's report: per-cell statistics, the plots an engineer reads, one Markdown page.

Per cell: runs, landed, success rate with its 95 % Wilson interval, outcome counts, time to land
and touchdown error (p50 / p95), and why the others did not land (the judge's verdict, or the last
transition's reason and phase).
Plots (matplotlib, drawn off-screen): success-rate heat maps over each pair of swept keys with the
other keys pooled, touchdown-error distributions, time to land against the robot's speed, and
outcomes per value of the first swept key.  ``report.md`` embeds them.
"""

from __future__ import annotations

import itertools
import json
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lander.campaign.runs import why_not_landed
from lander.campaign.stats import percentile, wilson_interval
from lander.campaign.store import read_campaign, read_runs

_OUTCOME_COLOURS = {
    "landed": "#2a9d8f",
    "missed": "#e9c46a",
    "crashed": "#e76f51",
    "touch_and_go": "#f4a261",
    "aborted": "#8d99ae",
    "timeout": "#6d597a",
    "error": "#222222",
}


@dataclass
class CellStats:
    id: str
    label: str
    swept: dict[str, Any]
    mission: dict[str, Any]
    runs: int = 0
    landed: int = 0
    outcomes: Counter[str] = field(default_factory=Counter)
    reasons: Counter[str] = field(default_factory=Counter)
    times_s: list[float] = field(default_factory=list)
    errors_m: list[float] = field(default_factory=list)

    @property
    def rate(self) -> float:
        return self.landed / self.runs if self.runs else 0.0

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.landed, self.runs)

    def add(self, record: dict[str, Any]) -> None:
        self.runs += 1
        outcome = str(record.get("outcome"))
        self.outcomes[outcome] += 1
        if outcome == "landed":
            self.landed += 1
            if record.get("time_to_land_s") is not None:
                self.times_s.append(float(record["time_to_land_s"]))
            if record.get("touchdown_error_m") is not None:
                self.errors_m.append(float(record["touchdown_error_m"]))
        else:
            self.reasons[f"{outcome}: {why_not_landed(record)}"] += 1


@dataclass
class CampaignStats:
    name: str
    description: str
    cells: list[CellStats]
    records: list[dict[str, Any]]
    revisions: Counter[str]

    @property
    def runs(self) -> int:
        return sum(c.runs for c in self.cells)

    @property
    def landed(self) -> int:
        return sum(c.landed for c in self.cells)

    def swept_keys(self) -> list[str]:
        """Keys that take at least two values across the cells, in the spec's order."""
        keys: dict[str, set[str]] = defaultdict(set)
        for c in self.cells:
            for k, v in c.swept.items():
                keys[k].add(json.dumps(v))
        return [k for k, vals in keys.items() if len(vals) >= 2]


def load_stats(directory: Path) -> CampaignStats:
    resolved = read_campaign(directory)
    records = read_runs(directory)
    cells = {
        c["id"]: CellStats(c["id"], c["label"], c.get("swept", {}), c.get("mission", {}))
        for c in resolved["cells"]
    }
    for r in records:
        cell = cells.get(r["cell"])
        if cell is not None:
            cell.add(r)
    spec = resolved.get("spec", {})
    return CampaignStats(
        spec.get("name", directory.name),
        spec.get("description", ""),
        list(cells.values()),
        records,
        Counter(str(r.get("git_rev")) for r in records),
    )


def _fmt(value: float | None, digits: int) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _value_label(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(_value_label(v) for v in value) + "]"
    return str(value)


def _robot_speed(cell: CellStats) -> float | None:
    try:
        return float(cell.mission["sim"]["ugv"]["speed_mps"])
    except (KeyError, TypeError):
        return None


def _pooled(stats: CampaignStats, keys: list[str]) -> dict[tuple[str, ...], tuple[int, int]]:
    """(landed, runs) per combination of ``keys``' values, every other key pooled."""
    out: dict[tuple[str, ...], list[int]] = defaultdict(lambda: [0, 0])
    for c in stats.cells:
        combo = tuple(json.dumps(c.swept.get(k)) for k in keys)
        out[combo][0] += c.landed
        out[combo][1] += c.runs
    return {k: (v[0], v[1]) for k, v in out.items()}


def _ordered_values(stats: CampaignStats, key: str) -> list[str]:
    seen: dict[str, None] = {}
    for c in stats.cells:
        seen.setdefault(json.dumps(c.swept.get(key)), None)
    return list(seen)


def _plots(stats: CampaignStats, out_dir: Path) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures: list[tuple[str, str]] = []
    swept = stats.swept_keys()
    for kx, ky in list(itertools.combinations(swept, 2))[:8]:
        xs, ys = _ordered_values(stats, kx), _ordered_values(stats, ky)
        pooled = _pooled(stats, [kx, ky])
        grid = [[pooled.get((x, y), (0, 0)) for x in xs] for y in ys]
        rates = [[(lnd / n if n else float("nan")) for lnd, n in row] for row in grid]
        size = (max(6.5, 1.1 * len(xs) + 3.0), max(3.5, 0.7 * len(ys) + 2.2))
        fig, ax = plt.subplots(figsize=size, constrained_layout=True)
        image = ax.imshow(rates, cmap="RdYlGn", vmin=0.0, vmax=1.0, origin="lower", aspect="auto")
        for j, row in enumerate(grid):
            for i, (lnd, n) in enumerate(row):
                if n:
                    ax.text(i, j, f"{100 * lnd / n:.0f}%\n{lnd}/{n}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(xs)), [_value_label(json.loads(x)) for x in xs])
        ax.set_yticks(range(len(ys)), [_value_label(json.loads(y)) for y in ys])
        ax.set_xlabel(kx)
        ax.set_ylabel(ky)
        ax.set_title("success rate, other keys pooled", fontsize=10)
        fig.colorbar(image, ax=ax, label="landed fraction")
        name = f"heatmap_{kx.rsplit('.', 1)[-1]}_x_{ky.rsplit('.', 1)[-1]}.png"
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        figures.append((name, f"Success rate over {kx} × {ky}"))

    errors = [e for c in stats.cells for e in c.errors_m]
    if errors:
        fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
        groups: dict[str, list[float]] = defaultdict(list)
        key = swept[0] if swept else None
        for c in stats.cells:
            label = _value_label(c.swept.get(key)) if key else "all"
            groups[label].extend(c.errors_m)
        top = max(max(errors), 0.2) * 1.05
        bins = [top * i / 30 for i in range(31)]
        for label, values in groups.items():
            if values:
                ax.hist(values, bins=bins, histtype="step", linewidth=1.5, label=f"{label} (n={len(values)})")
        ax.axvline(0.2, color="k", linestyle="--", linewidth=1, label="landed radius 0.20 m")
        ax.set_xlabel("touchdown error by truth (m)")
        ax.set_ylabel("landings")
        ax.set_title("touchdown error of landed runs" + (f", by {key}" if key else ""))
        ax.legend(fontsize=8, title=key.rsplit(".", 1)[-1] if key else None)
        fig.savefig(out_dir / "touchdown_error.png", dpi=110)
        plt.close(fig)
        figures.append(("touchdown_error.png", "Touchdown error distribution"))

    by_speed: dict[float, list[float]] = defaultdict(list)
    for c in stats.cells:
        speed = _robot_speed(c)
        if speed is not None:
            by_speed[speed].extend(c.times_s)
    speeds = sorted(s for s, v in by_speed.items() if v)
    if speeds:
        fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
        ax.boxplot([by_speed[s] for s in speeds], positions=range(len(speeds)), widths=0.5)
        ax.set_xticks(range(len(speeds)), [f"{s:g}" for s in speeds])
        ax.set_xlabel("robot speed (m/s)")
        ax.set_ylabel("time to land (s), first detection → contact")
        ax.set_title("time to land against robot speed (landed runs)")
        ax.set_ylim(bottom=0)
        fig.savefig(out_dir / "time_to_land_vs_speed.png", dpi=110)
        plt.close(fig)
        figures.append(("time_to_land_vs_speed.png", "Time to land against robot speed"))

    if swept:
        key = swept[0]
        levels = _ordered_values(stats, key)
        counts: dict[str, Counter[str]] = {v: Counter() for v in levels}
        for c in stats.cells:
            counts[json.dumps(c.swept.get(key))].update(c.outcomes)
        fig, ax = plt.subplots(figsize=(1.0 * len(levels) + 3.5, 4), constrained_layout=True)
        bottom = [0] * len(levels)
        for outcome, colour in _OUTCOME_COLOURS.items():
            heights = [counts[v][outcome] for v in levels]
            if any(heights):
                ax.bar(range(len(levels)), heights, bottom=bottom, color=colour, label=outcome)
                bottom = [b + h for b, h in zip(bottom, heights, strict=True)]
        ax.set_xticks(range(len(levels)), [_value_label(json.loads(v)) for v in levels])
        ax.set_xlabel(key)
        ax.set_ylabel("runs")
        ax.set_title(f"outcomes by {key.rsplit('.', 1)[-1]}")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.savefig(out_dir / "outcomes.png", dpi=110)
        plt.close(fig)
        figures.append(("outcomes.png", f"Outcomes by {key}"))
    return figures


def cell_table(stats: CampaignStats) -> list[str]:
    lines = [
        "| cell | runs | landed | rate (95 % CI) | time p50 / p95 (s) | error p50 / p95 (m) | outcomes |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in stats.cells:
        lo, hi = c.interval
        outcomes = ", ".join(f"{k} {v}" for k, v in c.outcomes.most_common())
        lines.append(
            f"| {c.label} | {c.runs} | {c.landed} | {100 * c.rate:.0f} % ({100 * lo:.0f}–{100 * hi:.0f}) | "
            f"{_fmt(percentile(c.times_s, 50), 1)} / {_fmt(percentile(c.times_s, 95), 1)} | "
            f"{_fmt(percentile(c.errors_m, 50), 3)} / {_fmt(percentile(c.errors_m, 95), 3)} | {outcomes} |"
        )
    return lines


def write_report(directory: Path, out_dir: Path | None = None) -> Path:
    """Draw the plots and write ``report.md`` (default: ``DIR/report/``); returns its path."""
    stats = load_stats(directory)
    out = out_dir or directory / "report"
    out.mkdir(parents=True, exist_ok=True)
    figures = _plots(stats, out)
    lo, hi = wilson_interval(stats.landed, stats.runs)
    expected = len(stats.cells) * len(read_campaign(directory).get("seeds", []))
    lines = [
        f"# Campaign `{stats.name}`",
        "",
        stats.description,
        "",
        f"- **{stats.runs} runs** of {expected} planned, {len(stats.cells)} cells; landed {stats.landed} "
        f"({100 * stats.landed / max(stats.runs, 1):.1f} %, 95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)",
        "- code: " + ", ".join(f"`{rev}` ({n} runs)" for rev, n in stats.revisions.most_common()),
        f"- swept: {', '.join(f'`{k}`' for k in stats.swept_keys()) or 'nothing (one cell per mission)'}",
        "",
    ]
    for name, caption in figures:
        lines += [f"![{caption}]({name})", ""]
    lines += ["## Cells", "", *cell_table(stats), ""]
    reasons: Counter[str] = Counter()
    for c in stats.cells:
        reasons.update(c.reasons)
    if reasons:
        lines += [
            "## Why the others did not land",
            "",
            "| outcome: why (the judge, or the last transition and its phase) | runs |",
            "|---|---|",
        ]
        lines += [f"| {why} | {n} |" for why, n in reasons.most_common(20)]
        lines.append("")
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
