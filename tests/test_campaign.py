"""Campaigns: the spec, both executors giving identical runs, resuming after a kill, a run that
raises, and a comparison that tells a regression from noise."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from lander.campaign import runs as runs_module
from lander.campaign.compare import compare
from lander.campaign.executors import LocalExecutor, RayExecutor
from lander.campaign.report import load_stats, write_report
from lander.campaign.runner import run_campaign
from lander.campaign.runs import RESULT_KEYS
from lander.campaign.spec import load_campaign
from lander.campaign.stats import holm, mcnemar_exact, paired_bootstrap, wilson_interval
from lander.campaign.store import read_runs
from lander.cli import main
from lander.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions/thesis_moving_1mps.yaml"

SMALL = f"""\
name: small
missions: [{MISSION}]
seeds: 2
grid:
  sim.ugv.speed_mps: [0.5, 1.0]
"""


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _results(directory: Path) -> dict[tuple[str, int], dict[str, Any]]:
    return {(r["cell"], r["seed"]): {k: r[k] for k in RESULT_KEYS} for r in read_runs(directory)}


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The small spec, and an uninterrupted local run of it."""
    tmp = tmp_path_factory.mktemp("campaign")
    spec = _write(tmp / "small.yaml", SMALL)
    out = tmp / "local"
    run_campaign(load_campaign(spec), out, LocalExecutor(jobs=2), quiet=True)
    return spec, out


# ---------------------------------------------------------------------- the spec
def test_a_spec_is_its_grid_of_valid_missions(tmp_path: Path) -> None:
    spec = _write(
        tmp_path / "grid.yaml",
        SMALL
        + "  sim.faults.frame_drop_prob: [0, 0.3, 0.5]\n"
        + "set:\n  sim.timeout_s: 90\n"
        + "cases:\n  - {name: straight}\n  - {name: circle, set: {sim.ugv.path: circle}}\n",
    )
    campaign = load_campaign(spec)
    assert len(campaign.cells) == 2 * 2 * 3 and campaign.runs == 24
    assert all(c.mission.sim is not None and c.mission.sim.timeout_s == 90 for c in campaign.cells)
    circle = [c for c in campaign.cells if c.swept["case"] == "circle"]
    assert len(circle) == 6 and all(
        c.mission.sim and c.mission.sim.ugv.path.value == "circle" for c in circle
    )
    # the same spec, the same cells (ids and order), wherever it is loaded
    assert [c.id for c in load_campaign(spec).cells] == [c.id for c in campaign.cells]
    assert len({c.id for c in campaign.cells}) == len(campaign.cells)


def test_spec_errors_name_the_key_and_its_line(tmp_path: Path) -> None:
    bad_value = _write(tmp_path / "bad.yaml", SMALL.replace("[0.5, 1.0]", "[0.5, -3.0]"))
    with pytest.raises(ConfigError) as exc:
        load_campaign(bad_value)
    text = str(exc.value)
    assert "sim.ugv.speed_mps" in text and "bad.yaml:5" in text
    unknown = _write(tmp_path / "unknown.yaml", SMALL + "  sim.ugv.speeed_mps: [1]\n")
    with pytest.raises(ConfigError) as exc:
        load_campaign(unknown)
    assert "unknown key" in str(exc.value) and "unknown.yaml:6" in str(exc.value)
    missing = _write(tmp_path / "missing.yaml", SMALL.replace(str(MISSION), "nowhere.yaml"))
    with pytest.raises(ConfigError) as exc:
        load_campaign(missing)
    assert "mission file not found" in str(exc.value)
    # on the command line: the message, exit 2, no traceback
    assert main(["campaign", "run", str(bad_value), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


def test_a_sample_is_reproducible(tmp_path: Path) -> None:
    text = (
        f"name: s\nmissions: [{MISSION}]\nseeds: 1\nsample:\n  cells: 5\n  seed: 3\n  keys:\n"
        "    sim.ugv.speed_mps: {uniform: [0, 7]}\n    sim.ugv.path: {choice: [straight, circle]}\n"
    )
    first = load_campaign(_write(tmp_path / "a.yaml", text))
    again = load_campaign(_write(tmp_path / "b.yaml", text))
    assert [c.overrides for c in first.cells] == [c.overrides for c in again.cells]
    speeds = [c.overrides["sim.ugv.speed_mps"] for c in first.cells]
    assert all(0.0 <= s <= 7.0 for s in speeds) and len(set(speeds)) == 5


# ---------------------------------------------------------------------- statistics
def test_statistics_against_known_values() -> None:
    lo, hi = wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(0.8389, abs=1e-3)  # the textbook 20/20 interval
    lo, hi = wilson_interval(10, 20)
    assert (lo, hi) == (pytest.approx(0.2993, abs=1e-3), pytest.approx(0.7007, abs=1e-3))
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(6, 0) == pytest.approx(2 / 64)
    assert mcnemar_exact(3, 3) == 1.0
    same = paired_bootstrap([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
    assert same is not None and same.p_value == 1.0 and not same.excludes_zero
    worse = paired_bootstrap([0.02] * 10, [0.10 + 0.01 * i for i in range(10)])
    assert worse is not None and worse.excludes_zero and worse.p_value < 0.01
    assert holm([0.001, 0.04, 0.5], 0.05) == [True, False, False]


# ---------------------------------------------------------------------- executors
@pytest.fixture(scope="module")
def ray_cluster() -> Iterator[str]:
    """A local two-CPU Ray cluster, started as a user would (`ray start --head`)."""
    # the dev install has the ray extra: a missing Ray fails here, it is never skipped
    ray_bin = Path(sys.executable).with_name("ray")
    assert ray_bin.exists(), "Ray is missing: the dev install (make test) includes lander[ray]"
    with socket.socket() as probe:  # a TCP port nothing holds (Ray's GCS)
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    # Ray 2.61 starts every cluster with token authentication: the cluster and this driver share
    # a token of their own (older Ray ignores these), so no user's ~/.ray/auth_token is touched
    auth = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", **auth}
    started = subprocess.run(
        [str(ray_bin), "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert started.returncode == 0, f"ray start failed:\n{started.stdout}\n{started.stderr}"
    with pytest.MonkeyPatch.context() as mp:
        for key, value in auth.items():
            mp.setenv(key, value)
        try:
            yield f"127.0.0.1:{port}"
        finally:
            subprocess.run([str(ray_bin), "stop", "--force"], capture_output=True, env=env, timeout=120)


def test_ray_gives_the_same_runs_as_local(small: tuple[Path, Path], ray_cluster: str, tmp_path: Path) -> None:
    spec, local = small
    out = tmp_path / "ray"
    result = run_campaign(load_campaign(spec), out, RayExecutor(ray_cluster, jobs=2), quiet=True)
    assert result.ran == 4
    ray_runs, local_runs = _results(out), _results(local)
    assert set(ray_runs) == set(local_runs) and len(ray_runs) == 4
    assert ray_runs == local_runs  # bit for bit, on everything that describes the landing
    assert all(r["outcome"] == "landed" for r in ray_runs.values())
    # and a comparison of the two finds nothing
    assert not compare(local, out).regressions and not compare(local, out).improvements


def test_a_killed_campaign_resumes_to_the_same_runs(small: tuple[Path, Path], tmp_path: Path) -> None:
    spec, local = small
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "lander", "campaign", "run", str(spec), "--out", str(out), "--jobs", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if runs.exists() and runs.read_bytes().count(b"\n") >= 1:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, mid-campaign
    proc.wait()
    before = runs.read_bytes().count(b"\n")
    assert 1 <= before < 4, "the kill came after the campaign had finished: nothing to resume"
    with runs.open("ab") as f:
        f.write(b'{"cell": "torn by the kil')  # as if killed mid-write
    result = run_campaign(load_campaign(spec), out, LocalExecutor(jobs=2), quiet=True)
    assert result.skipped == before and result.ran == 4 - before
    records = read_runs(out)
    keys = [(r["cell"], r["seed"]) for r in records]
    assert len(keys) == len(set(keys)) == 4  # every (cell, seed) exactly once
    assert _results(out) == _results(local)


def test_a_run_that_raises_is_recorded_and_the_rest_complete(
    small: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec, _ = small
    real_fly = runs_module._fly

    def flaky(mission: Any, seed: int, record_dir: str | None, cell: str) -> dict[str, Any]:
        if seed == 1:
            raise RuntimeError("injected failure")
        return real_fly(mission, seed, record_dir, cell)

    monkeypatch.setattr(runs_module, "_fly", flaky)
    campaign = load_campaign(spec)
    only_first_cell = campaign.__class__(campaign.spec, campaign.path, campaign.cells[:1], campaign.seeds)
    result = run_campaign(only_first_cell, tmp_path / "flaky", LocalExecutor(jobs=1), quiet=True)
    by_seed = {r["seed"]: r for r in result.records}
    assert by_seed[0]["outcome"] == "landed" and by_seed[0]["error"] is None
    assert by_seed[1]["outcome"] == "error" and "injected failure" in by_seed[1]["error"]
    assert "RuntimeError" in by_seed[1]["traceback"]
    # the report counts it, and says why
    stats = load_stats(tmp_path / "flaky")
    assert stats.cells[0].outcomes == {"landed": 1, "error": 1}


def test_a_campaign_directory_holds_one_set_of_cells_whose_seeds_may_grow(
    small: tuple[Path, Path], tmp_path: Path
) -> None:
    _, local = small
    other = _write(tmp_path / "other.yaml", SMALL.replace("[0.5, 1.0]", "[0.5, 2.0]"))
    assert main(["campaign", "run", str(other), "--out", str(local)]) == 2
    fewer = _write(tmp_path / "fewer.yaml", SMALL.replace("seeds: 2", "seeds: 1"))
    assert main(["campaign", "run", str(fewer), "--out", str(local)]) == 2
    grown = tmp_path / "grown"
    shutil.copytree(local, grown)
    more = _write(tmp_path / "more.yaml", SMALL.replace("seeds: 2", "seeds: 3"))
    result = run_campaign(load_campaign(more), grown, LocalExecutor(jobs=2), quiet=True)
    assert (result.skipped, result.ran) == (4, 2)  # only seed 2 of each cell is new
    assert sorted(r["seed"] for r in read_runs(grown)) == [0, 0, 1, 1, 2, 2]
    assert json.loads((grown / "campaign.json").read_text())["seeds"] == [0, 1, 2]


def test_report_draws_its_plots_and_tables(small: tuple[Path, Path], tmp_path: Path) -> None:
    _, local = small
    path = write_report(local, tmp_path / "report")
    text = path.read_text()
    assert "4 runs** of 4 planned" in text and "| thesis_moving_1mps speed_mps=0.5 | 2 | 2 | 100 %" in text
    for image in ("touchdown_error.png", "time_to_land_vs_speed.png", "outcomes.png"):
        assert (tmp_path / "report" / image).stat().st_size > 5000
        assert f"]({image})" in text


def test_compare_flags_a_weakened_controller(small: tuple[Path, Path], tmp_path: Path) -> None:
    """Against the small campaign's own cells and seeds (two runs of the same code finding
    nothing is `test_ray_gives_the_same_runs_as_local`)."""
    _, base_dir = small
    # no lead, no acceleration feed-forward, no shortfall made up: it lands, but worse and later
    weak = SMALL + (
        "set: {controller.lead_time_s: 0.0, controller.accel_feedforward_s: 0.0, "
        "controller.compensate_shortfall: false}\n"
    )
    weak_dir = tmp_path / "weak"
    run_campaign(
        load_campaign(_write(tmp_path / "weak.yaml", weak)), weak_dir, LocalExecutor(jobs=2), quiet=True
    )
    result = compare(base_dir, weak_dir)
    assert result.matched_runs == 4
    flagged = {t.metric for t in result.regressions}
    assert "touchdown_error_m" in flagged, [t.detail for t in result.tests]
    assert main(["campaign", "compare", str(base_dir), str(weak_dir)]) == 1
    # the other way round the error regressions are improvements (the weakened controller lands
    # the 0.5 m/s robot sooner since the final descent's flare, so time is not one-sided), and
    # a campaign compared with itself passes the gate
    reverse = compare(weak_dir, base_dir)
    assert "touchdown_error_m" not in {t.metric for t in reverse.regressions}
    assert "touchdown_error_m" in {t.metric for t in reverse.improvements}
    assert main(["campaign", "compare", str(base_dir), str(base_dir)]) == 0


def test_a_missing_or_damaged_directory_is_a_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["campaign", "report", str(tmp_path / "nowhere")]) == 2
    assert "not a campaign directory" in capsys.readouterr().err
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "campaign.json").write_text('{"spec": {"name": "x"}, "cells": []}')
    (damaged / "runs.jsonl").write_text('{"cell": "a", "seed": 0}\nnot json at all\n')
    assert main(["campaign", "compare", str(damaged), str(damaged)]) == 2
    assert "runs.jsonl:2: not a JSON record" in capsys.readouterr().err
