"""The vehicle port: what lander asks of an autopilot, and the MAVSDK adapter that does it."""

from lander.vehicle.base import Vehicle, VehicleError, VehicleFailure

__all__ = ["Vehicle", "VehicleError", "VehicleFailure"]
