"""The MAVSDK 4 adapter (``mavsdk.asyncio``): the only module that imports mavsdk.

It flies PX4 and ArduPilot alike; what differs between them is a profile
(:mod:`lander.vehicle.profiles`) chosen from the heartbeat: which modes our own commands lead to,
which messages must be requested at connect, which simulator message is the truth.  Commands go
to the system id the vehicle has (never an assumed 1).  A setpoint with NaN never leaves
(:func:`lander.control.safety.bounded_setpoint`), and once the flight mode leaves offboard without
our asking, nothing is sent again in this run: the pilot always wins.
"""

from __future__ import annotations

import asyncio
import json
import math
import statistics
from collections import deque
from collections.abc import AsyncIterator, Callable, Mapping
from typing import Any, TypeVar

import structlog
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkConnectionError, System
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, VelocityNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError
from mavsdk.asyncio.plugins.telemetry import FlightMode as MavFlightMode
from mavsdk.asyncio.plugins.telemetry import LandedState as MavLandedState
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.logging import LogLevel, log_subscribe

from lander.clock import Clock
from lander.config import ConnectionConfig, ControllerConfig
from lander.control.safety import bounded_setpoint
from lander.frames import Attitude, attitude_at, geodetic_to_ned, rot_from_quaternion
from lander.telemetry import (
    FlightMode,
    LandedState,
    LandingTarget,
    PositionAid,
    Setpoint,
    TargetFrame,
    Telemetry,
    VelocityAid,
)
from lander.vehicle.base import (
    ParamsNotSet,
    PrecisionLandingParams,
    VehicleError,
    VehicleFailure,
    VehicleTruth,
)
from lander.vehicle.link_guard import LinkGuard
from lander.vehicle.profiles import PX4, AutopilotProfile, profile_for

log = structlog.get_logger("lander.vehicle")

T = TypeVar("T")

_FLIGHT_MODES: dict[Any, FlightMode] = {
    MavFlightMode.OFFBOARD: FlightMode.OFFBOARD,
    MavFlightMode.HOLD: FlightMode.HOLD,
    MavFlightMode.TAKEOFF: FlightMode.TAKEOFF,
    MavFlightMode.LAND: FlightMode.LAND,
    MavFlightMode.RETURN_TO_LAUNCH: FlightMode.RETURN,
    MavFlightMode.MANUAL: FlightMode.MANUAL,
    MavFlightMode.POSCTL: FlightMode.POSCTL,
    MavFlightMode.ALTCTL: FlightMode.ALTCTL,
}
_LANDED: dict[Any, LandedState] = {
    MavLandedState.ON_GROUND: LandedState.ON_GROUND,
    MavLandedState.IN_AIR: LandedState.IN_AIR,
    MavLandedState.TAKING_OFF: LandedState.TAKING_OFF,
    MavLandedState.LANDING: LandedState.LANDING,
}
_COMMAND_TIMEOUT_S = 10.0
_UNFUSED_SD = 100.0  # a vision aid's part not sent: zero, with a variance no estimator fuses


_mavsdk_log = structlog.get_logger("mavsdk")


GPS_RAW_INT = 24
_UNKNOWN_U16 = 65535


def gnss_velocity_ne_mps(fields: dict[str, Any]) -> tuple[float, float] | None:
    """The receiver's horizontal velocity from GPS_RAW_INT's speed (cm/s) and course (cdeg);
    None without a 3D fix or when either is unknown (UINT16_MAX)."""
    try:
        fix, speed_cm_s, course_cdeg = int(fields["fix_type"]), int(fields["vel"]), int(fields["cog"])
    except (KeyError, TypeError, ValueError):
        return None
    if fix < 3 or speed_cm_s == _UNKNOWN_U16:
        return None
    if speed_cm_s == 0:
        return (0.0, 0.0)  # at rest a receiver may leave its course unknown
    if course_cdeg == _UNKNOWN_U16:
        return None
    speed_mps, course_rad = speed_cm_s / 100.0, math.radians(course_cdeg / 100.0)
    return (speed_mps * math.cos(course_rad), speed_mps * math.sin(course_rad))


def _route_mavsdk_log(level: LogLevel, message: str, file: str | None, line: int) -> bool:
    # MAVSDK's own lines go through our logging (debug chatter dropped), not raw to stdout.
    if level >= LogLevel.WARN:
        _mavsdk_log.warning(message)
    elif level == LogLevel.INFO:
        _mavsdk_log.debug(message)
    return True


def _vehicle_error(failure: VehicleFailure, what: str, exc: BaseException) -> VehicleError:
    result = getattr(exc, "result", None)
    detail = getattr(result, "name", None) or str(exc) or type(exc).__name__
    return VehicleError(failure, f"{what}: {detail}")


class MavsdkVehicle:
    """:class:`lander.vehicle.base.Vehicle` over MAVSDK's offboard, action and telemetry plugins."""

    def __init__(self, connection: ConnectionConfig, limits: ControllerConfig, clock: Clock) -> None:
        self._connection = connection
        self._limits = limits
        self._clock = clock
        self._mavsdk: Mavsdk | None = None
        self._system: System | None = None
        self._action: ActionAsync | None = None
        self._offboard: OffboardAsync | None = None
        self._telemetry: TelemetryAsync | None = None
        self._position: tuple[float, float, float] | None = None
        self._velocity: tuple[float, float, float] | None = None
        self._position_s: float | None = None
        self._attitude = Attitude(math.nan, math.nan, math.nan)
        self._armed = False
        self._landed = LandedState.UNKNOWN
        self._mode = FlightMode.OTHER
        self._battery_fraction = 1.0
        self._gnss_velocity: tuple[float, float] | None = None  # the receiver's own, north/east
        self._gnss_s: float | None = None  # when its latest new fix arrived (our clock)
        self._gnss_fix_us: int | None = None  # that fix's own stamp: a repeat is not a new fix
        self._armable = False
        self._position_ok = False
        self._last_message_s: float | None = None
        self._offboard_active = False
        self._delegating = False  # delegate mode: the autopilot's precision landing has it
        self._force_declined = False  # a forced disarm declined after it (said once)
        self.landing_targets_sent = 0
        self._velocity_aid_ages_s: list[float] = []  # each ODOMETRY's age when sent (velocity_aid)
        self._position_aid_ages_s: list[float] = []  # and of those with a position (position_aid)
        self._expected_modes: set[FlightMode] = set()
        self._released = False
        self.setpoints_sent = 0
        self.profile: AutopilotProfile = PX4
        self.system_id = 1
        # the truth's frame: latched at its first sample (geodetic origin, and where the estimate put
        # the vehicle then) and never moved: PX4 re-sends HOME_POSITION every ~2 s with a drifting
        # altitude, which is why it is not the reference
        self._truth_origin: tuple[float, float, float] | None = None
        self._truth_offset_ned = (0.0, 0.0, 0.0)
        self._truth: VehicleTruth | None = None
        self._direct: MavlinkDirectAsync | None = None
        self._truth_requested = False
        self.link_guard: LinkGuard | None = None  # on a udpin:// link: one vehicle, one system
        self._attitudes: deque[tuple[float, Attitude]] = deque(maxlen=200)

    # ------------------------------------------------------------------ connection
    async def connect(self, timeout_s: float) -> None:
        log_subscribe(_route_mavsdk_log)
        config = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
        self._mavsdk = Mavsdk(config)
        url = self._connection.url
        mavsdk_url = url
        if url.startswith("udpin://"):
            host, _, port = url.removeprefix("udpin://").rpartition(":")
            self.link_guard = LinkGuard(host or "0.0.0.0", int(port), self._connection.system_id)
            try:
                mavsdk_url = await self.link_guard.start()
            except (OSError, ValueError) as exc:
                raise VehicleError(VehicleFailure.CONNECT, f"cannot open {url}: {exc}") from exc
        try:
            await self._mavsdk.add_any_connection(mavsdk_url)
        except MavsdkConnectionError as exc:
            raise VehicleError(VehicleFailure.CONNECT, f"cannot open {url}: {exc}") from exc
        system = await self._mavsdk.first_autopilot(timeout_s=timeout_s)
        wanted = self._connection.system_id
        deadline = self._clock.now_s() + timeout_s
        while system is not None and wanted is not None and await system.get_system_id() != wanted:
            if self._clock.now_s() > deadline:
                system = None
                break
            await asyncio.sleep(0.2)  # another autopilot answered first: wait for ours
            matches = [x for x in await self._mavsdk.get_systems() if await x.get_system_id() == wanted]
            system = matches[0] if matches else system
        if system is None:
            which = "no autopilot" if wanted is None else f"no autopilot with system id {wanted}"
            raise VehicleError(VehicleFailure.CONNECT, f"{which} answered on {url} within {timeout_s:.0f} s")
        self._system = system
        self._action = ActionAsync(system)
        self._offboard = OffboardAsync(system)
        self._telemetry = TelemetryAsync(system)
        self._direct = MavlinkDirectAsync(system)
        kind = await system.autopilot_type()  # mavsdk.autopilot.Autopilot, an IntEnum
        autopilot = getattr(kind, "name", str(kind))
        self.profile = profile_for(autopilot)
        self.system_id = int(await system.get_system_id())
        log.info(
            "autopilot connected",
            url=url,
            autopilot=autopilot,
            profile=self.profile.name,
            system_id=self.system_id,
        )
        await self._request_rates()

    async def _request_rates(self) -> None:
        # ArduPilot sends no telemetry until asked; PX4 accepts the same requests.
        tel = self._telemetry
        assert tel is not None
        rate = self._connection.telemetry_rate_hz
        requests = {
            "position_velocity_ned": tel.set_rate_position_velocity_ned(rate),
            "attitude_euler": tel.set_rate_attitude_euler(rate),
            "position": tel.set_rate_position(min(rate, 10.0)),
            "landed_state": tel.set_rate_landed_state(5.0),
            "in_air": tel.set_rate_in_air(5.0),
            "battery": tel.set_rate_battery(1.0),
        }
        for name, request in requests.items():
            try:
                await asyncio.wait_for(request, 3.0)
            except (TimeoutError, Exception) as exc:  # a refused rate is not fatal
                log.warning("telemetry rate not set", stream=name, error=str(exc) or type(exc).__name__)
        # what MAVSDK does not ask for itself (ArduPilot: SYS_STATUS, behind is_armable)
        if not await self._set_interval(GPS_RAW_INT, 10.0):
            log.warning("telemetry rate not set", message_id=GPS_RAW_INT)
        for message_id, hz in self.profile.streams_hz:
            if not await self._set_interval(message_id, hz):
                log.warning("telemetry rate not set", message_id=message_id)

    async def _command_long(self, command_id: int, params: tuple[float, ...], timeout_s: float) -> int | None:
        """One COMMAND_LONG to the vehicle's autopilot (its system id, component 1); the ack's
        MAV_RESULT (0: accepted).  Raises whatever MAVSDK raises for no answer."""
        assert self._direct is not None
        padded = (*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[:7]
        fields: dict[str, Any] = {
            "target_system": self.system_id,
            "target_component": 1,  # MAV_COMP_ID_AUTOPILOT1
            "command": command_id,
            "confirmation": 0,
            **{f"param{i + 1}": float(v) for i, v in enumerate(padded)},
        }
        command = MavlinkMessage(message_name="COMMAND_LONG", fields_json=json.dumps(fields))
        ack = await asyncio.wait_for(self._direct.send_command(command), timeout_s)
        result = json.loads(ack.fields_json).get("result") if ack.fields_json else None
        return None if result is None else int(result)

    async def _set_interval(self, message_id: int, rate_hz: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL to the vehicle's own system id; True when accepted."""
        try:
            result = await self._command_long(511, (float(message_id), 1e6 / rate_hz), 5.0)
        except Exception as exc:  # no answer, or no MavlinkDirect support
            log.warning(
                "message interval not set", message_id=message_id, error=str(exc) or type(exc).__name__
            )
            return False
        return result == 0

    async def close(self) -> None:
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None
        if self.link_guard is not None:
            self.link_guard.close()  # kept: its statistics say what was dropped

    # ------------------------------------------------------------------ telemetry
    async def run_telemetry(self) -> None:
        tel = self._telemetry
        assert tel is not None
        async with asyncio.TaskGroup() as group:
            group.create_task(self._follow(tel.subscribe_position_velocity_ned(), self._on_position))
            group.create_task(self._follow(tel.subscribe_attitude_euler(), self._on_attitude))
            group.create_task(self._follow(tel.subscribe_armed(), self._on_armed))
            group.create_task(self._follow(tel.subscribe_landed_state(), self._on_landed))
            group.create_task(self._follow(tel.subscribe_flight_mode(), self._on_mode))
            group.create_task(self._follow(tel.subscribe_battery(), self._on_battery))
            group.create_task(self._follow(tel.subscribe_health(), self._on_health))
            assert self._direct is not None
            group.create_task(self._follow(self._direct.subscribe_message("GPS_RAW_INT"), self._on_gps_raw))
            if self._truth_requested:
                stream = self._direct.subscribe_message(self.profile.truth_message)
                group.create_task(self._follow(stream, self._on_truth))

    async def _follow(self, stream: AsyncIterator[T], handler: Callable[[T], None]) -> None:
        async for item in stream:
            self._last_message_s = self._clock.now_s()
            handler(item)

    def _on_position(self, pv: Any) -> None:
        p, v = pv.position, pv.velocity
        self._position = (float(p.north_m), float(p.east_m), float(p.down_m))
        self._velocity = (float(v.north_m_s), float(v.east_m_s), float(v.down_m_s))
        self._position_s = self._clock.now_s()

    def _on_attitude(self, e: Any) -> None:
        self._attitude = Attitude(
            math.radians(e.roll_deg), math.radians(e.pitch_deg), math.radians(e.yaw_deg)
        )
        self._attitudes.append((self._clock.now_s(), self._attitude))

    def attitude_at(self, time_s: float) -> Attitude | None:
        """The attitude when a frame was captured (interpolated), so tilt compensation uses the
        tilt the camera had, not the one a few tens of milliseconds later."""
        return attitude_at(self._attitudes, time_s)

    def _on_armed(self, armed: bool) -> None:
        self._armed = bool(armed)

    def _on_landed(self, state: Any) -> None:
        self._landed = _LANDED.get(state, LandedState.UNKNOWN)

    def _on_battery(self, battery: Any) -> None:
        pct = float(battery.remaining_percent)
        if math.isfinite(pct):
            self._battery_fraction = pct / 100.0 if pct > 1.0 else pct

    def _on_health(self, health: Any) -> None:
        self._armable = bool(health.is_armable)
        self._position_ok = bool(health.is_local_position_ok)

    def _on_gps_raw(self, message: Any) -> None:
        if message.system_id != self.system_id:
            return
        try:
            fields = json.loads(message.fields_json)
            fix_us = int(fields["time_usec"])
        except (KeyError, TypeError, ValueError):
            return
        velocity = gnss_velocity_ne_mps(fields)
        if velocity is None or fix_us == self._gnss_fix_us:
            return
        self._gnss_fix_us = fix_us
        self._gnss_velocity = velocity
        self._gnss_s = self._clock.now_s()

    def _on_truth(self, message: Any) -> None:
        if message.system_id != self.system_id:
            return  # another vehicle's simulator
        try:
            sample = self.profile.parse_truth(json.loads(message.fields_json))
        except (KeyError, TypeError, ValueError):
            return
        if sample is None:
            return
        if self._truth_origin is None:
            self._truth_origin = (sample.lat_deg, sample.lon_deg, sample.alt_m)
            if self._position is not None:
                self._truth_offset_ned = self._position
            log.info(
                "simulator truth: frame latched",
                lat_deg=sample.lat_deg,
                lon_deg=sample.lon_deg,
                alt_m=sample.alt_m,
                estimate_ned_m=self._truth_offset_ned,
            )
        n, e, d = geodetic_to_ned(sample.lat_deg, sample.lon_deg, sample.alt_m, self._truth_origin)
        o = self._truth_offset_ned
        ned = (n + o[0], e + o[1], d + o[2])
        try:
            rot = rot_from_quaternion(*sample.quaternion_wxyz)
        except ValueError:
            return
        self._truth = VehicleTruth(self._clock.now_s(), ned, sample.velocity_ned_mps, rot)

    async def request_truth(self, rate_hz: float) -> bool:
        """Ask for the simulator's true state (the profile's message: PX4 SIH's
        HIL_STATE_QUATERNION, ArduPilot SITL's SIM_STATE).  Its NED origin is its first sample."""
        self._truth_requested = await self._set_interval(self.profile.truth_message_id, rate_hz)
        if not self._truth_requested:
            log.warning(
                "simulator truth refused; the camera renders from the estimate",
                message=self.profile.truth_message,
            )
        return self._truth_requested

    def truth(self) -> VehicleTruth | None:
        return self._truth

    def _on_mode(self, mode: Any) -> None:
        new = _FLIGHT_MODES.get(mode, FlightMode.OTHER)
        if new is self._mode:
            return
        self._mode = new
        log.info("flight mode", mode=new.value)
        if self._delegating and self._armed and new not in self._expected_modes:
            self._released = True
            self._delegating = False
            log.warning(
                "precision landing left without our request: a pilot took over; commanding stops",
                mode=new.value,
            )
        if self._offboard_active and new is not FlightMode.OFFBOARD and new not in self._expected_modes:
            # A pilot or ground station took over: stop at once and for good.
            self._released = True
            self._offboard_active = False
            log.warning(
                "offboard left without our request: a pilot took over; commanding stops", mode=new.value
            )

    def telemetry(self) -> Telemetry | None:
        if self._position is None or self._velocity is None or self._position_s is None:
            return None
        return Telemetry(
            time_s=self._position_s,
            position_ned_m=self._position,
            velocity_ned_mps=self._velocity,
            attitude=self._attitude,
            armed=self._armed,
            landed_state=self._landed,
            flight_mode=self._mode,
            battery_fraction=self._battery_fraction,
            gnss_velocity_ne_mps=self._gnss_velocity,
            gnss_time_s=self._gnss_s,
        )

    def last_message_s(self) -> float | None:
        return self._last_message_s

    @property
    def released(self) -> bool:
        return self._released

    # ------------------------------------------------------------------ actions
    async def wait_ready(self, timeout_s: float) -> None:
        deadline = self._clock.now_s() + timeout_s
        while not (self._armable and self._position_ok and self._position is not None):
            if self._clock.now_s() > deadline:
                missing = [
                    name
                    for name, ok in (
                        ("armable", self._armable),
                        ("local position", self._position_ok),
                        ("position telemetry", self._position is not None),
                    )
                    if not ok
                ]
                raise VehicleError(
                    VehicleFailure.NOT_READY,
                    f"vehicle not ready after {timeout_s:.0f} s (missing: {', '.join(missing)})",
                )
            await asyncio.sleep(0.1)

    async def _call(self, failure: VehicleFailure, what: str, call: Any) -> None:
        try:
            await asyncio.wait_for(call, _COMMAND_TIMEOUT_S)
        except TimeoutError as exc:
            raise VehicleError(failure, f"{what}: no answer within {_COMMAND_TIMEOUT_S:.0f} s") from exc
        except (ActionError, OffboardError) as exc:
            raise _vehicle_error(failure, what, exc) from exc

    async def arm(self) -> None:
        assert self._action is not None
        await self._call(VehicleFailure.ARMING_REFUSED, "arming refused", self._action.arm())

    async def takeoff(self, altitude_m: float) -> None:
        assert self._action is not None
        try:
            await asyncio.wait_for(self._action.set_takeoff_altitude(float(altitude_m)), 3.0)
        except (TimeoutError, ActionError) as exc:
            log.warning("takeoff altitude not set; the autopilot's own is used", error=str(exc))
        self._expected_modes |= self.profile.after_takeoff
        await self._call(VehicleFailure.TAKEOFF_FAILED, "takeoff refused", self._action.takeoff())

    async def start_offboard(self, first: Setpoint) -> None:
        assert self._offboard is not None
        if self._released:
            raise VehicleError(VehicleFailure.OFFBOARD_REFUSED, "a pilot has taken over: offboard stays off")
        # PX4 answers NO_SETPOINT_SET unless a setpoint is already streaming.
        for _ in range(3):
            await self._send(first)
            await asyncio.sleep(0.05)
        await self._call(VehicleFailure.OFFBOARD_REFUSED, "offboard refused", self._offboard.start())
        self._offboard_active = True
        self._expected_modes = set()

    async def _send(self, setpoint: Setpoint) -> bool:
        assert self._offboard is not None
        safe = bounded_setpoint(setpoint, self._limits)
        if safe is None:
            log.error("non-finite setpoint withheld", setpoint=str(setpoint))
            safe = Setpoint((0.0, 0.0, 0.0), 0.0 if not math.isfinite(setpoint.yaw_deg) else setpoint.yaw_deg)
        vn, ve, vd = safe.velocity_ned_mps
        try:
            await self._offboard.set_velocity_ned(VelocityNedYaw(vn, ve, vd, safe.yaw_deg))
        except OffboardError as exc:
            log.warning("setpoint not sent", error=str(exc))
            return False
        self.setpoints_sent += 1
        return True

    async def send_setpoint(self, setpoint: Setpoint) -> bool:
        if self._released:
            return False
        return await self._send(setpoint)

    def _leave_offboard(self, expected: frozenset[FlightMode]) -> None:
        self._expected_modes |= expected
        self._offboard_active = False

    async def stop_offboard(self) -> None:
        assert self._offboard is not None
        if self._released:
            return
        self._leave_offboard(self.profile.after_stop)
        await self._call(VehicleFailure.COMMAND_FAILED, "offboard stop failed", self._offboard.stop())

    async def land(self) -> None:
        assert self._action is not None
        if self._released:
            return
        self._leave_offboard(self.profile.after_land)
        await self._call(VehicleFailure.COMMAND_FAILED, "land refused", self._action.land())

    async def hold(self) -> None:
        assert self._action is not None
        if self._released:
            return
        self._leave_offboard(self.profile.after_hold)
        await self._call(VehicleFailure.COMMAND_FAILED, "hold refused", self._action.hold())

    async def disarm(self) -> None:
        assert self._action is not None
        self._leave_offboard(self.profile.after_stop | self.profile.after_land)
        await self._call(VehicleFailure.COMMAND_FAILED, "disarm refused", self._action.disarm())

    async def force_disarm(self) -> None:
        assert self._action is not None
        if self._delegating and not self.profile.force_disarm_when_delegating:
            # its own land detector disarms it; a refusal means it does not think it has landed
            if not self._force_declined:
                self._force_declined = True
                log.warning(
                    "disarm refused on the pad: no forced disarm after this autopilot's precision landing"
                )
            await self.disarm()
            return
        log.warning("disarm refused for too long on the pad: forcing the disarm")
        self._leave_offboard(self.profile.after_stop | self.profile.after_land)
        # MAVSDK's kill is MAV_CMD_COMPONENT_ARM_DISARM with the force flag (21196)
        await self._call(VehicleFailure.COMMAND_FAILED, "forced disarm refused", self._action.kill())

    # ------------------------------------------------------------------ delegate mode
    async def check_precision_landing(self) -> PrecisionLandingParams:
        """The autopilot's precision-landing parameters (the profile's list); a
        :class:`VehicleError` names each one that must differ for delegate mode to work."""
        assert self._system is not None
        params = ParamAsync(self._system)
        values: dict[str, float] = {}
        wrong: list[str] = []
        for name, wanted in self.profile.precision_land_params:
            value = await self._param(params, name)
            if value is None:
                wrong.append(f"{name} is not a parameter of this autopilot")
                continue
            values[name] = value
            if wanted is not None and value != wanted:
                wrong.append(f"{name} is {value:g}, needs {wanted:g}")
        log.info("precision landing parameters", **values)
        if wrong:
            raise VehicleError(
                VehicleFailure.NOT_READY,
                "delegate mode: " + "; ".join(wrong) + " (docs/delegate.md lists what each means)",
            )
        return PrecisionLandingParams(values, self.profile.target_gain_param)

    async def _param(self, params: ParamAsync, name: str) -> float | None:
        found = await self._typed_param(params, name)
        return None if found is None else found[0]

    async def _typed_param(self, params: ParamAsync, name: str) -> tuple[float, bool] | None:
        """Its value and whether it is an integer parameter; None if the autopilot has no such."""
        for getter, is_int in ((params.get_param_float, False), (params.get_param_int, True)):
            try:
                return float(await asyncio.wait_for(getter(name), 5.0)), is_int
            except (ParamError, TimeoutError):
                continue
        return None

    async def set_params(self, values: Mapping[str, float]) -> dict[str, float]:
        """Set each parameter, in its own type, and read it back; what each was before.  A
        :class:`VehicleError` names the first the autopilot does not have or did not take (the
        ones set before it stay set, and are in the error's ``previous``)."""
        assert self._system is not None
        params = ParamAsync(self._system)
        previous: dict[str, float] = {}
        for name, value in values.items():
            found = await self._typed_param(params, name)
            if found is None:
                raise ParamsNotSet(f"{name} is not a parameter of this autopilot", previous)
            old, is_int = found
            try:
                if is_int:
                    await asyncio.wait_for(params.set_param_int(name, int(round(value))), 5.0)
                else:
                    await asyncio.wait_for(params.set_param_float(name, float(value)), 5.0)
            except (ParamError, TimeoutError) as exc:
                raise ParamsNotSet(f"{name} could not be set to {value:g}: {exc}", previous) from exc
            now = await self._param(params, name)
            previous[name] = old
            if now is None or abs(now - value) > 1e-4 * max(1.0, abs(value)):
                raise ParamsNotSet(f"{name} was set to {value:g} but reads {now}", previous)
        return previous

    async def stop_gnss_position(self) -> dict[str, float]:
        """Clear bit 0 of the profile's GNSS control parameter (PX4: EKF2_GPS_CTRL); what it was."""
        assert self._system is not None
        name = self.profile.gnss_position_param
        if name is None:
            raise VehicleError(
                VehicleFailure.NOT_READY,
                f"{self.profile.name}: navigating on the pad (GNSS position off) is not offered",
            )
        value = await self._param(ParamAsync(self._system), name)
        if value is None:
            raise ParamsNotSet(f"{name} is not a parameter of this autopilot", {})
        bits = int(round(value))
        if not bits & 1:
            return {}
        return await self.set_params({name: float(bits & ~1)})

    async def start_precision_landing(self) -> None:
        """Hand the landing to the autopilot's precision landing: PX4's AUTO_PRECLAND (a custom
        mode, MAV_CMD_DO_SET_MODE), ArduPilot's LAND (precision landing runs inside it)."""
        assert self._action is not None and self._direct is not None
        if self._released:
            return
        self._leave_offboard(self.profile.after_precision_land)
        if self.profile.name == "ardupilot":
            await self._call(VehicleFailure.COMMAND_FAILED, "land refused", self._action.land())
        else:
            # MAV_CMD_DO_SET_MODE: custom mode enabled, PX4's main mode AUTO (4), sub mode PRECLAND (9)
            try:
                result = await self._command_long(176, (1.0, 4.0, 9.0), _COMMAND_TIMEOUT_S)
            except Exception as exc:
                raise VehicleError(VehicleFailure.COMMAND_FAILED, f"precision land refused: {exc}") from exc
            if result != 0:
                raise VehicleError(VehicleFailure.COMMAND_FAILED, f"precision land refused (result {result})")
        self._delegating = True
        log.info("precision landing handed to the autopilot", autopilot=self.profile.name)

    async def send_landing_target(self, target: LandingTarget) -> bool:
        """One LANDING_TARGET, in the frame the target asks for or the autopilot takes."""
        assert self._direct is not None
        if self._released:
            return False
        frame = target.frame or self.profile.target_frame
        fields: dict[str, Any] = {
            "time_usec": int(target.time_s * 1e6),  # lander's monotonic clock: PX4 maps it by TIMESYNC
            "target_num": 0,
            "frame": 1 if frame is TargetFrame.LOCAL_NED else 12,  # MAV_FRAME_LOCAL_NED, _BODY_FRD
            "angle_x": target.angle_x_rad,
            "angle_y": target.angle_y_rad,
            "distance": target.distance_m,
            "size_x": target.size_rad,
            "size_y": target.size_rad,
            "x": 0.0,
            "y": 0.0,
            "z": 0.0,
            "q": [1.0, 0.0, 0.0, 0.0],
            "type": 2,  # LANDING_TARGET_TYPE_VISION_FIDUCIAL
            "position_valid": 0,
        }
        if frame is not TargetFrame.ANGLES:
            xyz = target.position_ned_m if frame is TargetFrame.LOCAL_NED else target.offset_frd_m
            fields.update(x=xyz[0], y=xyz[1], z=xyz[2], position_valid=1)
        if not await self._send_direct("LANDING_TARGET", fields):
            return False
        if target.velocity_aid is not None or target.position_aid is not None:
            await self._send_vision_aid(target.velocity_aid, target.position_aid)
        self.landing_targets_sent += 1
        return True

    async def _send_vision_aid(self, aid: VelocityAid | None, position: PositionAid | None) -> None:
        """One ODOMETRY: a velocity, body FRD, that PX4 v1.17's EKF2 fuses as external vision
        velocity (EKF2_EV_CTRL 4), and a position, LOCAL_NED, that it fuses as external vision
        position (EKF2_EV_CTRL 1); no attitude, which it must not take from us.  A part not sent is zero
        with a variance no estimator would fuse."""
        sd = aid.sd_mps if aid is not None else _UNFUSED_SD
        covariance = [0.0] * 21  # the 6x6 upper-right triangle, row-major: vx, vy, vz at 0, 6, 11
        covariance[0], covariance[6], covariance[11] = sd * sd, sd * sd, (3.0 * sd) ** 2
        pose = [0.0] * 21  # x, y, z at 0, 6, 11; roll, pitch, yaw at 15, 18, 20
        p_sd = position.sd_m if position is not None else _UNFUSED_SD
        pose[0], pose[6], pose[11] = p_sd * p_sd, p_sd * p_sd, _UNFUSED_SD**2
        pose[15], pose[18], pose[20] = _UNFUSED_SD**2, _UNFUSED_SD**2, _UNFUSED_SD**2
        xyz = position.position_ned_m if position is not None else (0.0, 0.0, 0.0)
        velocity = aid.velocity_frd_mps if aid is not None else (0.0, 0.0, 0.0)
        # one message, one time: the position's fix when both go (PX4 stamps it on arrival anyway,
        # and EKF2_EV_DELAY is one figure for both)
        time_s = position.time_s if position is not None else aid.time_s if aid is not None else 0.0
        fields: dict[str, Any] = {
            "time_usec": int(time_s * 1e6),  # lander's clock, mapped by TIMESYNC like the target
            "frame_id": 1,  # MAV_FRAME_LOCAL_NED: the pose's (fused only with EKF2_EV_CTRL bit 0)
            "child_frame_id": 12,  # MAV_FRAME_BODY_FRD: the velocity's
            "x": xyz[0],
            "y": xyz[1],
            "z": xyz[2],
            "q": [1.0, 0.0, 0.0, 0.0],
            "vx": velocity[0],
            "vy": velocity[1],
            "vz": velocity[2],
            "rollspeed": 0.0,
            "pitchspeed": 0.0,
            "yawspeed": 0.0,
            "pose_covariance": pose,
            "velocity_covariance": covariance,
            "reset_counter": 0,
            "estimator_type": 2,  # MAV_ESTIMATOR_TYPE_VISION
            "quality": 100,
        }
        if await self._send_direct("ODOMETRY", fields):
            now_s = self._clock.now_s()
            if aid is not None:
                self._velocity_aid_ages_s.append(now_s - aid.time_s)
            if position is not None:
                self._position_aid_ages_s.append(now_s - position.time_s)

    @property
    def velocity_aid_age_s(self) -> tuple[int, float | None]:
        ages = self._velocity_aid_ages_s
        return len(ages), (statistics.median(ages) if ages else None)

    @property
    def position_aid_age_s(self) -> tuple[int, float | None]:
        ages = self._position_aid_ages_s
        return len(ages), (statistics.median(ages) if ages else None)

    async def _send_direct(self, name: str, fields: dict[str, Any]) -> bool:
        assert self._direct is not None
        message = MavlinkMessage(
            message_name=name,
            system_id=0,
            component_id=0,
            target_system_id=self.system_id,
            target_component_id=1,
            fields_json=json.dumps(fields),
        )
        try:
            await self._direct.send_message(message)
        except Exception as exc:  # a refused message is not a lost flight: the autopilot times it out
            log.warning("message not sent", message=name, error=str(exc) or type(exc).__name__)
            return False
        return True
