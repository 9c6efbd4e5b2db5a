"""Run a campaign into its directory: skip what is done, store what finishes, show progress."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import structlog

from lander.campaign.executors import Executor, Task
from lander.campaign.runs import CellRef, provenance
from lander.campaign.spec import Campaign
from lander.campaign.store import RunStore

log = structlog.get_logger("lander.campaign")


class Progress:
    """A bar on a terminal (done / total, landed so far, rate, ETA); plain lines off one."""

    def __init__(self, total: int, already: int, stream: TextIO | None = None, every_s: float = 10.0) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.total = total
        self.already = already
        self.done = 0
        self.landed = 0
        self.errors = 0
        self.start_s = time.monotonic()
        self.every_s = every_s
        self._last_line_s = -math.inf

    def update(self, record: dict[str, Any]) -> None:
        self.done += 1
        self.landed += record.get("outcome") == "landed"
        self.errors += record.get("outcome") == "error"
        now = time.monotonic()
        last = self.already + self.done == self.total
        if self.tty or now - self._last_line_s >= self.every_s or last:
            self._last_line_s = now
            self._show(now, last)

    def _show(self, now: float, last: bool) -> None:
        elapsed = max(now - self.start_s, 1e-9)
        rate_per_min = 60.0 * self.done / elapsed
        remaining = self.total - self.already - self.done
        eta_s = remaining / (self.done / elapsed) if self.done else math.inf
        eta = "--:--" if not math.isfinite(eta_s) else f"{int(eta_s // 60):02d}:{int(eta_s % 60):02d}"
        finished = self.already + self.done
        landed = f"landed {self.landed}/{self.done}" + (f", {self.errors} errors" if self.errors else "")
        text = f"{finished}/{self.total} runs, {landed}, {rate_per_min:.1f} runs/min, ETA {eta}"
        if self.tty:
            width = 24
            filled = int(width * finished / max(self.total, 1))
            end = "\n" if last else ""
            print(
                f"\r[{'#' * filled}{'.' * (width - filled)}] {text}   ", end=end, file=self.stream, flush=True
            )
        else:
            print(f"campaign: {text}", file=self.stream, flush=True)


@dataclass
class CampaignRun:
    directory: Path
    total: int
    skipped: int  # already in runs.jsonl
    ran: int
    records: list[dict[str, Any]]  # every record, old and new, in the spec's order


def tasks_of(campaign: Campaign) -> list[Task]:
    """Every (cell, seed), seed-major: an interrupted campaign has every cell at similar counts."""
    return [(cell.index, seed) for seed in campaign.seeds for cell in campaign.cells]


def run_campaign(
    campaign: Campaign,
    directory: Path,
    executor: Executor,
    progress_stream: TextIO | None = None,
    quiet: bool = False,
) -> CampaignRun:
    store = RunStore(directory, campaign)
    try:
        todo = [t for t in tasks_of(campaign) if (campaign.cells[t[0]].id, t[1]) not in store.done]
        skipped = campaign.runs - len(todo)
        code = provenance()
        earlier = {r.get("git_rev") for r in store.done.values()}
        if earlier and earlier != {code["git_rev"]}:
            log.warning(
                "resuming a campaign begun with other code: its records say which revision ran each",
                earlier=sorted(str(e) for e in earlier),
                now=code["git_rev"],
            )
        if skipped and not quiet:
            print(
                f"campaign: {skipped} of {campaign.runs} runs already in {store.path}; "
                f"running the other {len(todo)}",
                file=progress_stream or sys.stderr,
            )
        progress = Progress(campaign.runs, skipped, progress_stream) if not quiet else None
        cells = [CellRef.of(c) for c in campaign.cells]
        for record in executor.run(cells, todo):
            store.append(record)
            if progress is not None:
                progress.update(record)
        ordered = [
            store.done[(c.id, s)] for s in campaign.seeds for c in campaign.cells if (c.id, s) in store.done
        ]
        return CampaignRun(directory, campaign.runs, skipped, len(todo), ordered)
    finally:
        store.close()


def run_in_memory(campaign: Campaign, executor: Executor) -> list[dict[str, Any]]:
    """Every run's record, in the spec's order, stored nowhere (`lander sim --seeds N`)."""
    order = {task: i for i, task in enumerate(tasks_of(campaign))}
    out: list[dict[str, Any] | None] = [None] * len(order)
    index = {c.id: c.index for c in campaign.cells}
    for record in executor.run([CellRef.of(c) for c in campaign.cells], list(order)):
        out[order[(index[record["cell"]], int(record["seed"]))]] = record
    return [r for r in out if r is not None]
