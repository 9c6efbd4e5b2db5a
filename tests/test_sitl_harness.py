"""The SITL harness's own checks, without booting an autopilot."""

from __future__ import annotations

from pathlib import Path

import pytest

from lander.sim.sitl import SitlAutopilot, SitlError, SitlInstall


def test_a_px4_module_command_needs_a_running_px4(tmp_path: Path) -> None:
    px4 = SitlAutopilot(SitlInstall("px4", tmp_path / "px4"), tmp_path / "run")
    with pytest.raises(SitlError, match="no PX4 running"):
        px4.px4_command("landing_target_estimator", "start")
    ardupilot = SitlAutopilot(SitlInstall("ardupilot", tmp_path / "ap"), tmp_path / "run2")
    with pytest.raises(SitlError, match="no PX4 running"):
        ardupilot.px4_command("landing_target_estimator", "start")
