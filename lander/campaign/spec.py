"""A campaign file: base missions, the overrides that make its cells, and the seeds.

    name: envelope
    missions: [../missions/thesis_moving_1mps.yaml]   # relative to this file
    seeds: 20                                          # or {first: 100, count: 20}
    set: {sim.timeout_s: 120}                          # on every cell
    grid:                                              # every combination
      sim.ugv.speed_mps: [0, 1, 2, 3, 5, 7]
      sim.faults.frame_drop_prob: [0, 0.3, 0.5]
    cases:                                             # named override sets, crossed with the grid
      - {name: circle, set: {sim.ugv.path: circle}}
    sample:                                            # or: random cells instead of the grid
      cells: 200
      seed: 1
      keys: {sim.ugv.speed_mps: {uniform: [0, 7]}, sim.ugv.path: {choice: [straight, circle]}}

A cell is one base mission with one set of overrides: a mission `lander sim` could fly alone.  It
is named by a hash of the mission file's name and what varies between cells (case, grid or sample
values; not `set`), so the same spec gives the same cells in the same order on any machine, two
specs that differ in a setting have the same cells to compare, and a run is (cell, seed).  Every cell is
validated as a mission when the spec is loaded: a bad key or value is reported with the spec's
line, before anything runs.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from lander.config import (
    ConfigError,
    ConfigIssue,
    MissionConfig,
    line_of,
    merge_dotted,
    mission_from_data,
    read_yaml,
    validate_model,
)

Overrides = dict[str, Any]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SeedRange(_Model):
    first: int = Field(0, ge=0, description="the first seed")
    count: int = Field(20, ge=1, le=100_000, description="seeds per cell: first, first+1, ...")


class Case(_Model):
    name: str = Field(description="a short name for the cell's label")
    set: Overrides = Field(default_factory=dict, description="dotted mission keys and their values")


class Uniform(_Model):
    uniform: tuple[float, float] = Field(description="low and high, drawn uniformly")


class Choice(_Model):
    choice: list[Any] = Field(min_length=1, description="one of these, equally likely")


class Sample(_Model):
    cells: int = Field(ge=1, le=1_000_000, description="how many random cells")
    seed: int = Field(0, ge=0, description="the draw's seed: the same seed, the same cells")
    keys: dict[str, Uniform | Choice] = Field(min_length=1)


class CampaignSpec(_Model):
    """One campaign: what to fly and how often (``lander campaign schema`` prints this schema)."""

    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    missions: list[str] = Field(min_length=1, description="base mission files, relative to the spec")
    seeds: SeedRange | int = Field(20, description="seeds per cell (a count from 0, or a range)")
    set: Overrides = Field(default_factory=dict, description="dotted mission keys set on every cell")
    grid: dict[str, list[Any]] = Field(
        default_factory=dict, description="dotted mission keys and the values to sweep: every combination"
    )
    cases: list[Case] = Field(default_factory=list, description="named override sets, crossed with the grid")
    sample: Sample | None = Field(None, description="random cells instead of a grid")

    @model_validator(mode="after")
    def _one_way_to_vary(self) -> CampaignSpec:
        if self.grid and self.sample is not None:
            raise ValueError("give either `grid` or `sample`, not both")
        for key, values in self.grid.items():
            if not values:
                raise ValueError(f"grid key {key} has no values")
        names = [c.name for c in self.cases]
        if len(set(names)) != len(names):
            raise ValueError("case names must be unique")
        return self

    @property
    def seed_range(self) -> SeedRange:
        return self.seeds if isinstance(self.seeds, SeedRange) else SeedRange(first=0, count=self.seeds)

    def seed_list(self) -> list[int]:
        r = self.seed_range
        return list(range(r.first, r.first + r.count))


@dataclass(frozen=True)
class Cell:
    """One mission of the campaign: a base mission and its overrides."""

    id: str
    index: int
    label: str
    mission_file: str  # as the spec names it
    overrides: Overrides  # everything set on the base mission (spec `set`, case, grid or sample)
    swept: Overrides  # the part that varies between cells (case name included as `case`)
    mission: MissionConfig

    @property
    def mission_hash(self) -> str:
        """A hash of the resolved mission: equal hashes, the same flight."""
        text = json.dumps(self.mission.model_dump(mode="json"), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Campaign:
    spec: CampaignSpec
    path: Path
    cells: list[Cell]
    seeds: list[int]

    @property
    def runs(self) -> int:
        return len(self.cells) * len(self.seeds)

    @property
    def spec_hash(self) -> str:
        text = json.dumps(self.spec.model_dump(mode="json"), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def cells_hash(self) -> str:
        """What the cells fly (ids and resolved missions): a results directory holds one such set;
        its seeds may grow."""
        return cells_hash([(c.id, c.mission_hash) for c in self.cells])

    def resolved(self) -> dict[str, Any]:
        """Everything needed to see what each cell flew (written beside the results)."""
        return {
            "spec": self.spec.model_dump(mode="json"),
            "spec_hash": self.spec_hash,
            "cells_hash": self.cells_hash,
            "seeds": self.seeds,
            "cells": [
                {
                    "id": c.id,
                    "label": c.label,
                    "mission_file": c.mission_file,
                    "overrides": c.overrides,
                    "swept": c.swept,
                    "mission_hash": c.mission_hash,
                    "mission": c.mission.model_dump(mode="json"),
                }
                for c in self.cells
            ],
        }


def cells_hash(cells: list[tuple[str, str]]) -> str:
    return hashlib.sha256(json.dumps(cells).encode()).hexdigest()[:16]


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return "[" + ",".join(_short(v) for v in value) + "]"
    return str(value)


def _label(mission_name: str, swept: Overrides) -> str:
    parts = [f"{k.rsplit('.', 1)[-1]}={_short(v)}" for k, v in swept.items()]
    return " ".join([mission_name, *parts])


def cell_id(mission_file: str, swept: Overrides) -> str:
    """A cell's name: its base mission's file name and what varies between cells (not what the
    spec sets on all of them), so that two specs differing in a setting compare cell by cell."""
    text = json.dumps({"mission": Path(mission_file).name, "swept": swept}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _variations(spec: CampaignSpec) -> list[Overrides]:
    if spec.sample is not None:
        rng = np.random.default_rng(spec.sample.seed)
        out = []
        for _ in range(spec.sample.cells):
            cell: Overrides = {}
            for key, dist in spec.sample.keys.items():
                if isinstance(dist, Uniform):
                    lo, hi = dist.uniform
                    cell[key] = round(float(rng.uniform(lo, hi)), 6)
                else:
                    cell[key] = dist.choice[int(rng.integers(len(dist.choice)))]
            out.append(cell)
        return out
    keys = list(spec.grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*spec.grid.values())]


def _line_for(spec_node: yaml.Node | None, key: str, spec: CampaignSpec, case: Case | None) -> int | None:
    """The spec line that set ``key``, in the order that wins: the grid or sample, the case, `set`."""
    if key in spec.grid:
        return line_of(spec_node, ["grid", key])
    if spec.sample is not None and key in spec.sample.keys:
        return line_of(spec_node, ["sample", "keys", key])
    if case is not None and key in case.set:
        return line_of(spec_node, ["cases", spec.cases.index(case), "set", key])
    if key in spec.set:
        return line_of(spec_node, ["set", key])
    return None


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file; :class:`ConfigError` lists every problem with its line."""
    p = Path(path)
    data, node = read_yaml(p, "campaign file")
    if not isinstance(data, dict):
        raise ConfigError([ConfigIssue("", 1, "a campaign file must be a mapping", str(p))])
    spec: CampaignSpec = validate_model(CampaignSpec, data, node, str(p))
    issues: list[ConfigIssue] = []
    bases: dict[str, tuple[dict[str, Any], Path]] = {}
    for i, name in enumerate(spec.missions):
        mpath = (p.parent / name).resolve()
        try:
            raw, mnode = read_yaml(mpath, "mission file")
            mission_from_data(raw, mpath, mnode)  # the base itself must be sound
            bases[name] = (raw if isinstance(raw, dict) else {}, mpath)
        except ConfigError as exc:
            issues += [
                ConfigIssue(f"missions[{i}]", line_of(node, ["missions", i]), str(e), str(p))
                for e in exc.issues
            ]
    if issues:
        raise ConfigError(issues)
    cells: list[Cell] = []
    seen: set[str] = set()
    reported: set[tuple[str, int | None, str]] = set()
    cases: list[Case | None] = list(spec.cases) or [None]
    for name in spec.missions:
        raw, mpath = bases[name]
        for case in cases:
            for variation in _variations(spec):
                overrides = {**spec.set, **(case.set if case else {}), **variation}
                swept = ({"case": case.name} if case else {}) | variation
                cid = cell_id(name, swept)
                if cid in seen:
                    continue  # the same mission twice (a grid value repeated): one cell
                seen.add(cid)
                try:
                    mission = mission_from_data(merge_dotted(raw, overrides), mpath)
                except ConfigError as exc:
                    for e in exc.issues:
                        key = next((k for k in overrides if e.path == k or e.path.startswith(k + ".")), None)
                        line = _line_for(node, key, spec, case) if key else None
                        if (e.path, line, e.message) not in reported:
                            reported.add((e.path, line, e.message))
                            where = f"{e.message} (first in cell {_label(mpath.stem, swept)})"
                            issues.append(ConfigIssue(e.path, line, where, str(p)))
                    continue
                if mission.sim is None:
                    issues.append(
                        ConfigIssue(
                            "missions", line_of(node, ["missions"]), f"{name} has no `sim:` section", str(p)
                        )
                    )
                    break
                cells.append(
                    Cell(cid, len(cells), _label(mission.name, swept), name, overrides, swept, mission)
                )
    if issues:
        raise ConfigError(sorted(issues, key=lambda i: (i.line or 0, i.path)))
    return Campaign(spec, p, cells, spec.seed_list())


def single_mission(mission_path: str | Path, seeds: list[int]) -> Campaign:
    """The campaign of one mission file and no overrides (what `lander sim --seeds N` flies)."""
    p = Path(mission_path).resolve()
    raw, node = read_yaml(p, "mission file")
    mission = mission_from_data(raw, p, node)
    spec = CampaignSpec(name="sim", missions=[str(p)], seeds=SeedRange(first=seeds[0], count=len(seeds)))
    cell = Cell(cell_id(str(p), {}), 0, mission.name, str(p), {}, {}, mission)
    return Campaign(spec, p, [cell], seeds)


def campaign_schema() -> dict[str, Any]:
    return CampaignSpec.model_json_schema()
