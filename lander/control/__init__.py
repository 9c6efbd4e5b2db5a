"""Control: the outer loop of the cascade (the autopilot runs the inner one), behind the
:class:`lander.control.base.Controller` seam."""

from __future__ import annotations

from lander.config import ControllerConfig
from lander.control.base import Controller


def make_controller(cfg: ControllerConfig) -> Controller:
    """The controller the mission's ``controller.type`` names."""
    from lander.control.landing import LandingController  # the implementation imports the seam

    if cfg.type == "cascade":
        return LandingController(cfg)
    raise ValueError(f"unknown controller type {cfg.type!r}")  # pragma: no cover - config refuses it
