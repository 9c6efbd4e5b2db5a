"""A campaign's directory: ``runs.jsonl`` (one line per finished run), the spec and its cells.

Each record is written as one line and flushed to disk when its run finishes, so a campaign killed
at any instant loses at most the runs in flight, and a line cut short by the kill is dropped (and
cut off the file) when the directory is opened again.  The directory belongs to one spec: opening
it with other cells is refused, as mixing them would make neither's statistics true; the same
cells with more seeds extend it.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import structlog

from lander.campaign.spec import Campaign, cells_hash

log = structlog.get_logger("lander.campaign")

RUNS = "runs.jsonl"
RESOLVED = "campaign.json"
SPEC_COPY = "spec.yaml"


class StoreError(Exception):
    pass


def read_runs(directory: Path) -> list[dict[str, Any]]:
    """Every complete record in ``directory/runs.jsonl`` (a torn last line is left out)."""
    path = directory / RUNS
    if not path.exists():
        raise StoreError(f"{path}: no such file (not a campaign directory?)")
    records = []
    with path.open("rb") as f:
        for number, raw in enumerate(f, start=1):
            if not raw.endswith(b"\n"):
                break  # torn by a kill mid-write
            try:
                records.append(json.loads(raw))
            except json.JSONDecodeError as exc:
                raise StoreError(f"{path}:{number}: not a JSON record ({exc.msg})") from None
    return records


def read_campaign(directory: Path) -> dict[str, Any]:
    path = directory / RESOLVED
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except FileNotFoundError:
        raise StoreError(f"{path}: no such file (not a campaign directory?)") from None
    except json.JSONDecodeError as exc:
        raise StoreError(f"{path}: damaged ({exc.msg})") from None
    return data


class RunStore:
    """Appends records as runs finish; knows which (cell, seed) are already done."""

    def __init__(self, directory: Path, campaign: Campaign) -> None:
        self.directory = directory
        self.path = directory / RUNS
        directory.mkdir(parents=True, exist_ok=True)
        resolved = directory / RESOLVED
        if resolved.exists():
            stored = read_campaign(directory)
            stored_cells = cells_hash([(c["id"], c["mission_hash"]) for c in stored.get("cells", [])])
            name = stored.get("spec", {}).get("name")
            if stored_cells != campaign.cells_hash:
                raise StoreError(
                    f"{directory} holds another campaign ({name!r}: its cells differ from this "
                    "spec's): use a new --out directory"
                )
            missing = sorted(set(stored.get("seeds", [])) - set(campaign.seeds))
            if missing:
                raise StoreError(
                    f"{directory} holds the seeds {missing[:5]}{'…' if len(missing) > 5 else ''} that "
                    "this spec does not: a campaign's seeds may grow, never shrink"
                )
            if stored.get("spec_hash") != campaign.spec_hash:
                log.info(
                    "the same cells with more seeds: extending the campaign",
                    seeds_before=len(stored.get("seeds", [])),
                    seeds_now=len(campaign.seeds),
                )
                self._describe(campaign)
        else:
            self._describe(campaign)
        self.done: dict[tuple[str, int], dict[str, Any]] = {}
        self._repair()
        for record in read_runs(directory) if self.path.exists() else []:
            self.done[(record["cell"], int(record["seed"]))] = record
        self._file = self.path.open("ab")

    def _describe(self, campaign: Campaign) -> None:
        resolved = self.directory / RESOLVED
        tmp = resolved.with_suffix(".tmp")
        tmp.write_text(json.dumps(campaign.resolved(), indent=1))
        tmp.replace(resolved)
        if campaign.path.is_file():
            shutil.copyfile(campaign.path, self.directory / SPEC_COPY)

    def _repair(self) -> None:
        """Cut a line torn by a kill, so the next record starts on a line of its own."""
        if not self.path.exists():
            return
        with self.path.open("rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                keep = data.rfind(b"\n") + 1
                f.truncate(keep)
                log.warning("dropped a record torn by an interrupted run", file=str(self.path))

    def append(self, record: dict[str, Any]) -> None:
        line = json.dumps(record, separators=(",", ":")).encode() + b"\n"
        self._file.write(line)
        self._file.flush()
        os.fsync(self._file.fileno())
        self.done[(record["cell"], int(record["seed"]))] = record

    def close(self) -> None:
        self._file.close()
