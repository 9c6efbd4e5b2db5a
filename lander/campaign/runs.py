"""One run of a campaign, (cell, seed) → one JSON record, whatever happens inside.

The record is what ``runs.jsonl`` holds: the cell's identity and overrides, the seed, how the
landing went (outcome, time to land, touchdown error and relative speed, retries, the last
state-machine transition and why), how long it took, and what ran it (lander version, git
revision, the resolved mission's hash).  A run that raises is a record too, with the error and its
traceback: a campaign never stops for one run.

The work a worker needs for every run (the cells' missions) is given once, to
:class:`RunContext`, not with each run.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lander.campaign.spec import Cell
from lander.config import MissionConfig

# What a record says about the landing (the rest is identity and provenance).  Results from two
# executors are compared on these, never on wall time or which worker ran it.
RESULT_KEYS = (
    "outcome",
    "time_to_land_s",
    "touchdown_error_m",
    "touchdown_rel_speed_mps",
    "retries",
    "last_transition",
    "sim_time_s",
    "frames",
    "detections",
    "first_detection_s",
    "error",
)


@functools.cache
def provenance() -> dict[str, str]:
    """The code that runs here: lander's version and the git revision of its source tree."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        lander_version = version("lander")
    except PackageNotFoundError:
        lander_version = "unknown"
    root = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        if dirty:
            rev += "+dirty"
    except (OSError, subprocess.SubprocessError):
        rev = "unknown"
    return {"lander_version": lander_version, "git_rev": rev}


@dataclass(frozen=True)
class CellRef:
    """What a worker keeps of a cell: enough to fly it and to name it in the record."""

    id: str
    label: str
    mission_file: str
    overrides: dict[str, Any]
    mission_hash: str
    mission: MissionConfig

    @classmethod
    def of(cls, cell: Cell) -> CellRef:
        return cls(cell.id, cell.label, cell.mission_file, cell.overrides, cell.mission_hash, cell.mission)


class RunContext:
    """A worker's share of a campaign, given once: every cell, and where to record flights."""

    def __init__(self, cells: list[CellRef], record_dir: str | None = None) -> None:
        self.cells = cells
        self.record_dir = record_dir
        self._warm = False

    def warm_up(self) -> None:
        """Load perception's compiled kernels once per worker, before its first run is timed."""
        if not self._warm and self.cells:
            import cv2

            from lander.perception.frame import Perception

            cv2.setNumThreads(1)  # one core per run: runs are the parallel unit
            Perception(self.cells[0].mission)
            self._warm = True

    def run(self, cell_index: int, seed: int) -> dict[str, Any]:
        self.warm_up()
        cell = self.cells[cell_index]
        record: dict[str, Any] = {
            "cell": cell.id,
            "label": cell.label,
            "mission": cell.mission.name,
            "mission_file": cell.mission_file,
            "overrides": cell.overrides,
            "seed": seed,
        }
        start = time.perf_counter()
        try:
            record |= _fly(cell.mission, seed, self.record_dir, cell.id)
            record["error"] = None
        except Exception as exc:  # a run that fails is recorded; the campaign goes on
            record |= {key: None for key in RESULT_KEYS}
            record["outcome"] = "error"
            record["error"] = f"{type(exc).__name__}: {exc}"
            record["traceback"] = traceback.format_exc()
        record["wall_s"] = round(time.perf_counter() - start, 4)
        record["worker"] = f"{platform.node()}:{os.getpid()}"
        record["mission_hash"] = cell.mission_hash
        record |= provenance()
        return record


def _fly(mission: MissionConfig, seed: int, record_dir: str | None, cell: str) -> dict[str, Any]:
    from lander.sim.lockstep import run_landing

    if record_dir is None:
        result = run_landing(mission, seed)
    else:
        from lander.record.mcap_recorder import McapRecorder

        path = Path(record_dir) / f"{mission.name}-{cell}-seed{seed}.mcap"
        recorder = McapRecorder.open(path, mission, drop_frames=False)
        recorder.start()
        try:
            result = run_landing(mission, seed, recorder=recorder)
        finally:
            recorder.close_sync()
    last = result.transitions[-1] if result.transitions else None
    record = result.as_json()
    del record["seed"]  # the caller's record has it
    return record | {
        "last_transition": None
        if last is None
        else {
            "time_s": round(last.time_s, 4),
            "from": last.source.value,
            "to": last.target.value,
            "event": last.event.value,
            "reason": last.reason,
        },
        "sim_time_s": round(result.sim_time_s, 4),
        "frames": result.frames,
        "detections": result.detections,
        "first_detection_s": result.first_detection_s,
    }


def why_not_landed(record: dict[str, Any]) -> str:
    """How a run that did not land ended, as a person reads it (no figures: runs count by it)."""
    if record.get("error"):
        return f"raised {record['error']}"
    outcome = record.get("outcome")
    if outcome == "missed":
        return "touched down off the pad"
    if outcome == "crashed":
        return "touched down too fast"
    if outcome == "touch_and_go":
        return "touched down, then flew off again"
    last = record.get("last_transition") or {}
    if last:
        return f"{last.get('reason')} (in {last.get('from')})"
    return "no transition recorded"
