"""The fake vehicle on the wire: :class:`FakePx4` speaking MAVLink 2 over UDP, in real time.

It sits where PX4 SITL sits: bound to a local port, sending to the API port (127.0.0.1:14540 by
default), so MAVSDK's ``udpin://0.0.0.0:14540`` reaches it exactly as it reaches PX4.  pymavlink
does the wire format; the behaviour is :mod:`lander.sim.autopilot`.  Physics steps on a deadline
schedule in the event loop; the world is guarded by a lock because the simulated camera renders
it from a thread.
"""

from __future__ import annotations

import asyncio
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import structlog
from pymavlink.dialects.v20 import common as mavlink

from lander.config import MissionConfig
from lander.frames import ned_to_geodetic, quaternion_from_rpy
from lander.sim.autopilot import AutopilotEvent, FakePx4, Px4Mode, Result
from lander.sim.camera import CameraView
from lander.telemetry import LandedState

log = structlog.get_logger("lander.sim.vehicle")

_SYSTEM_ID = 1
_COMPONENT_ID = 1
_FORCE_MAGIC = 21196
_SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_AHRS
)
# Default stream rates (Hz), as PX4's onboard/API MAVLink instance roughly sends them.
_DEFAULT_RATES_HZ: dict[int, float] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION: 0.0,  # only when asked (PX4 SIH sends it so)
}
_YAW_IGNORE = 1 << 10
# EXTENDED_SYS_STATE's landed_state for the fake's own (lander.telemetry.LandedState)
_MAV_LANDED_STATE = {
    LandedState.ON_GROUND: int(mavlink.MAV_LANDED_STATE_ON_GROUND),
    LandedState.TAKING_OFF: int(mavlink.MAV_LANDED_STATE_TAKEOFF),
    LandedState.LANDING: int(mavlink.MAV_LANDED_STATE_LANDING),
    LandedState.IN_AIR: int(mavlink.MAV_LANDED_STATE_IN_AIR),
    LandedState.UNKNOWN: int(mavlink.MAV_LANDED_STATE_UNDEFINED),
}
# Messages that carry the (noisy) estimate: the estimate is sampled when one of them is due.
_ESTIMATE_MESSAGES = frozenset(
    {
        mavlink.MAVLINK_MSG_ID_ATTITUDE,
        mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
    }
)


def _centidegrees(angle_rad: float) -> int:
    """A heading or course as MAVLink's uint16 centidegrees, 0..35999."""
    return int(round(math.degrees(angle_rad) % 360.0 * 100)) % 36000


def _int(value: float) -> int:
    """MAVLink params are floats and may be NaN ("unset"): those read as 0."""
    return int(value) if math.isfinite(value) else 0


class _Sink:
    """pymavlink writes packed messages here; they go out as one datagram each."""

    def __init__(self) -> None:
        self.transport: asyncio.DatagramTransport | None = None
        self.peer: tuple[str, int] | None = None
        self.muted: Callable[[], bool] = lambda: False
        self.sent = 0

    def write(self, buf: bytes) -> None:
        if self.transport is not None and self.peer is not None and not self.muted():
            self.transport.sendto(buf, self.peer)
            self.sent += 1


class OdometryReceived(NamedTuple):
    time_s: float  # the fake's sim time
    velocity_frame: int  # child_frame_id
    velocity: tuple[float, float, float]
    pose_frame: int  # frame_id
    position: tuple[float, float, float]
    position_var_x: float  # pose_covariance[0]


@dataclass
class WireStats:
    received: dict[str, int] = field(default_factory=dict)
    mode_announced: list[tuple[float, str]] = field(default_factory=list)  # first HEARTBEAT of each mode
    setpoint_times_s: list[float] = field(default_factory=list)
    mode_requests: list[tuple[float, str, str]] = field(default_factory=list)  # (time, mode, result)
    landing_targets: list[tuple[float, int, int]] = field(default_factory=list)  # (time, frame, valid)
    # ODOMETRY received (delegate mode's vision aids); the fake's estimator does not fuse them
    # (PX4's EKF2 does: docs/delegate.md)
    odometry: list[OdometryReceived] = field(default_factory=list)
    # every PARAM_SET: (time, name, value, whether it was taken)
    param_sets: list[tuple[float, str, float, bool]] = field(default_factory=list)


class FakeVehicle(asyncio.DatagramProtocol):
    """A simulated PX4 multicopter that the real MAVSDK library connects to."""

    def __init__(self, mission: MissionConfig, peer: tuple[str, int], seed: int | None = None) -> None:
        self.px4 = FakePx4(mission, seed)
        self.lock = threading.Lock()
        self._peer = peer
        self._sink = _Sink()
        self._sink.muted = self.px4.link_down
        self._mav = mavlink.MAVLink(self._sink, srcSystem=_SYSTEM_ID, srcComponent=_COMPONENT_ID)
        self._mav.robust_parsing = True
        self._rates_hz = dict(_DEFAULT_RATES_HZ)
        self._next_send_s: dict[int, float] = {}
        self._t0_monotonic = time.monotonic()
        self.stats = WireStats()
        self.stopped = asyncio.Event()
        self.local_port: int | None = None
        self._last_logged_event = 0

    # ------------------------------------------------------------------ lifecycle
    async def start(self, bind_host: str = "127.0.0.1", bind_port: int = 0) -> None:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(lambda: self, local_addr=(bind_host, bind_port))
        sock = transport.get_extra_info("sockname")
        self.local_port = int(sock[1])
        self._sink.transport = transport
        self._sink.peer = self._peer
        self._t0_monotonic = time.monotonic()

    def close(self) -> None:
        if self._sink.transport is not None:
            self._sink.transport.close()
        self.stopped.set()

    @property
    def sim_time_s(self) -> float:
        return self.px4.time_s

    def camera_view(self) -> CameraView:
        with self.lock:
            return self.px4.world.camera_view()

    async def run(self) -> None:
        """Step physics on real time and stream telemetry until :meth:`close`."""
        dt = 1.0 / self.px4.sim.physics_rate_hz
        while not self.stopped.is_set():
            now_sim = time.monotonic() - self._t0_monotonic
            steps = 0
            with self.lock:
                while self.px4.time_s + dt <= now_sim and steps < 50:
                    self.px4.step(dt)
                    steps += 1
            if steps == 50:
                # far behind (a debugger, a stalled machine): jump rather than fast-forward
                self._t0_monotonic = time.monotonic() - self.px4.time_s
            self._stream()
            self._log_events()
            next_step_wall = self._t0_monotonic + self.px4.time_s + dt
            await asyncio.sleep(max(0.0, next_step_wall - time.monotonic()))

    def _log_events(self) -> None:
        for event in self.px4.events[self._last_logged_event :]:
            log.info("fake autopilot", sim_time_s=round(event.time_s, 3), what=event.text)
        self._last_logged_event = len(self.px4.events)

    # ------------------------------------------------------------------ receiving
    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.px4.link_down():
            return  # the radio is out: nothing arrives
        try:
            messages = self._mav.parse_buffer(data)
        except mavlink.MAVError:
            return
        for msg in messages or []:
            try:
                self._handle(msg)
            except Exception as exc:  # a bad message must never stop the vehicle
                log.warning("fake autopilot ignored a message", kind=msg.get_type(), error=repr(exc))

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        self.stats.received[kind] = self.stats.received.get(kind, 0) + 1
        with self.lock:
            if kind in ("COMMAND_LONG", "COMMAND_INT"):
                self._command(msg)
            elif kind == "SET_POSITION_TARGET_LOCAL_NED":
                self._setpoint(msg)
            elif kind == "SET_MODE":
                main = (msg.custom_mode >> 16) & 0xFF
                sub = (msg.custom_mode >> 24) & 0xFF
                self._mode_request(main, sub)
            elif kind == "PARAM_REQUEST_READ":
                self._param_value(msg.param_id)
            elif kind == "PARAM_SET":
                self._param_set(msg.param_id, msg.param_value)
            elif kind == "PARAM_REQUEST_LIST":
                for name in self.px4.params():
                    self._param_value(name)
            elif kind == "LANDING_TARGET":
                self._landing_target(msg)
            elif kind == "ODOMETRY":
                self.stats.odometry.append(
                    OdometryReceived(
                        self.px4.time_s,
                        int(msg.child_frame_id),
                        (float(msg.vx), float(msg.vy), float(msg.vz)),
                        int(msg.frame_id),
                        (float(msg.x), float(msg.y), float(msg.z)),
                        float(msg.pose_covariance[0]),
                    )
                )
            elif kind == "TIMESYNC" and msg.tc1 == 0:
                self._mav.timesync_send(int(self.px4.time_s * 1e9), msg.ts1)

    def _setpoint(self, msg: Any) -> None:
        if msg.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:
            return
        yaw = None if msg.type_mask & _YAW_IGNORE else float(msg.yaw)
        self.px4.velocity_setpoint((float(msg.vx), float(msg.vy), float(msg.vz)), yaw)
        self.stats.setpoint_times_s.append(self.px4.time_s)

    def _landing_target(self, msg: Any) -> None:
        # as PX4 v1.17's receiver: a position only in MAV_FRAME_LOCAL_NED; angles would go to
        # landing_target_estimator, which SIH's airframe does not start: dropped
        self.stats.landing_targets.append((self.px4.time_s, int(msg.frame), int(msg.position_valid)))
        if msg.position_valid and msg.frame == mavlink.MAV_FRAME_LOCAL_NED:
            self.px4.landing_target((float(msg.x), float(msg.y), float(msg.z)))
        elif msg.position_valid:
            note = f"landing target: coordinate frame {msg.frame} unsupported"
            self.px4.events.append(AutopilotEvent(self.px4.time_s, note))

    def _mode_request(self, main: int, sub: int) -> Result:
        mode = Px4Mode.from_main_sub(main, sub)
        result = Result.UNSUPPORTED if mode is None else self.px4.request_mode(mode)
        self.stats.mode_requests.append(
            (self.px4.time_s, mode.name if mode else f"{main}/{sub}", result.name)
        )
        return result

    def _command(self, msg: Any) -> None:
        cmd = int(msg.command)
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if msg.get_type() == "COMMAND_LONG":
            p += [msg.param5, msg.param6, msg.param7]
        else:
            p += [float(msg.x), float(msg.y), float(msg.z)]
        result = Result.UNSUPPORTED
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            result = self.px4.arm(p[0] > 0.5, force=_int(p[1]) == _FORCE_MAGIC)
        elif cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
            result = self.px4.takeoff(p[6] if math.isfinite(p[6]) else None)
        elif cmd == mavlink.MAV_CMD_NAV_LAND:
            result = self.px4.land()
        elif cmd == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            result = self.px4.request_mode(Px4Mode.RTL)
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            result = self._mode_request(_int(p[1]), _int(p[2]))
        elif cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(_int(p[0]), p[1])
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            result = self._send_once(_int(p[0]))
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = self._send_once(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        self._mav.command_ack_send(
            cmd, result.value, 0, 0, getattr(msg, "srcSystem", 0) or 0, getattr(msg, "srcComponent", 0) or 0
        )

    def _set_interval(self, msg_id: int, interval_us: float) -> Result:
        if interval_us < 0:
            self._rates_hz[msg_id] = 0.0
        elif interval_us == 0:
            self._rates_hz[msg_id] = _DEFAULT_RATES_HZ.get(msg_id, 0.0)
        else:
            self._rates_hz[msg_id] = 1e6 / interval_us
        self._next_send_s.pop(msg_id, None)
        return Result.ACCEPTED

    def _send_once(self, msg_id: int) -> Result:
        return Result.ACCEPTED if self._send(msg_id) else Result.UNSUPPORTED

    # ------------------------------------------------------------------ parameters
    def _param_value(self, raw_id: bytes | str) -> None:
        name = raw_id.decode() if isinstance(raw_id, bytes) else raw_id
        name = name.rstrip("\x00")
        params = self.px4.params()
        if name in params:
            names = list(params)
            self._mav.param_value_send(
                name.encode(),
                float(params[name]),
                mavlink.MAV_PARAM_TYPE_REAL32,
                len(names),
                names.index(name),
            )

    def _param_set(self, raw_id: bytes | str, value: float) -> None:
        name = (raw_id.decode() if isinstance(raw_id, bytes) else raw_id).rstrip("\x00")
        taken = self.px4.set_param(name, value)
        self.stats.param_sets.append((self.px4.time_s, name, float(value), taken))
        self._param_value(name)  # PX4 answers a PARAM_SET with the value it now has

    # ------------------------------------------------------------------ sending
    def _stream(self) -> None:
        now = self.px4.time_s
        with self.lock:
            due = [
                msg_id
                for msg_id, rate in self._rates_hz.items()
                if rate > 0.0 and now + 1e-9 >= self._next_send_s.get(msg_id, 0.0)
            ]
            if any(msg_id in _ESTIMATE_MESSAGES for msg_id in due):
                self.px4.sample_telemetry()
            for msg_id in due:
                self._send(msg_id)
                self._next_send_s[msg_id] = max(
                    self._next_send_s.get(msg_id, 0.0) + 1.0 / self._rates_hz[msg_id], now
                )

    def _send(self, msg_id: int) -> bool:
        px4 = self.px4
        tel = px4.telemetry_state
        boot_ms = int(px4.time_s * 1000) & 0xFFFFFFFF
        mav = self._mav
        origin = self.px4.cfg.origin_lat_lon_alt
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
            if px4.armed:
                base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            status = mavlink.MAV_STATE_ACTIVE if px4.armed else mavlink.MAV_STATE_STANDBY
            announced = self.stats.mode_announced
            if (not announced or announced[-1][1] != px4.mode.name) and not px4.link_down():
                announced.append((px4.time_s, px4.mode.name))
            mav.heartbeat_send(
                mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base, px4.mode.custom_mode, status
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            health = _SENSORS | (mavlink.MAV_SYS_STATUS_PREARM_CHECK if px4.estimator_ready else 0)
            present = _SENSORS | mavlink.MAV_SYS_STATUS_PREARM_CHECK
            battery_pct = int(round(100 * px4.world.battery))
            mav.sys_status_send(present, present, health, 200, 16000, 1000, battery_pct, 0, 0, 0, 0, 0, 0)
        elif msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE:
            a = tel.attitude
            mav.attitude_send(boot_ms, a.roll_rad, a.pitch_rad, a.yaw_rad, 0.0, 0.0, 0.0)
        elif msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            a = tel.attitude
            w, x, y, z = quaternion_from_rpy(a.roll_rad, a.pitch_rad, a.yaw_rad)
            mav.attitude_quaternion_send(boot_ms, w, x, y, z, 0.0, 0.0, 0.0)
        elif msg_id == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            p, v = tel.position_ned_m, tel.velocity_ned_mps
            mav.local_position_ned_send(boot_ms, p[0], p[1], p[2], v[0], v[1], v[2])
        elif msg_id == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            p, v = tel.position_ned_m, tel.velocity_ned_mps
            lat, lon, alt = ned_to_geodetic(p, origin)
            hdg = _centidegrees(tel.attitude.yaw_rad)
            mav.global_position_int_send(
                boot_ms,
                int(lat * 1e7),
                int(lon * 1e7),
                int(alt * 1000),
                int(-p[2] * 1000),
                int(v[0] * 100),
                int(v[1] * 100),
                int(v[2] * 100),
                hdg,
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_GPS_RAW_INT:
            lat, lon, alt = ned_to_geodetic(tel.position_ned_m, origin)
            # the receiver's own fix: its velocity as speed and course, stamped when it was taken
            fix_s = px4.time_s if tel.gnss_time_s is None else tel.gnss_time_s
            vn, ve = tel.gnss_velocity_ne_mps or (0.0, 0.0)
            cog_cdeg = _centidegrees(math.atan2(ve, vn))
            mav.gps_raw_int_send(
                int(fix_s * 1e6),
                mavlink.GPS_FIX_TYPE_3D_FIX,
                int(lat * 1e7),
                int(lon * 1e7),
                int(alt * 1000),
                80,
                120,
                min(int(round(math.hypot(vn, ve) * 100)), 65534),
                cog_cdeg,
                12,
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            mav.extended_sys_state_send(mavlink.MAV_VTOL_STATE_UNDEFINED, self._landed_state())
        elif msg_id == mavlink.MAVLINK_MSG_ID_BATTERY_STATUS:
            pct = int(round(100 * px4.world.battery))
            cells = [4000] + [65535] * 9
            mav.battery_status_send(
                0,
                mavlink.MAV_BATTERY_FUNCTION_ALL,
                mavlink.MAV_BATTERY_TYPE_LIPO,
                2500,
                cells,
                1000,
                -1,
                -1,
                pct,
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            lat, lon, alt = ned_to_geodetic((0.0, 0.0, 0.0), origin)
            mav.home_position_send(
                int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0, 0, 0
            )
        elif msg_id == mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            self._send_truth()
        elif msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            caps = (
                mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            )
            version = (1 << 24) | (15 << 16) | (0 << 8) | 255  # "1.15.0 release"
            mav.autopilot_version_send(caps, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x1A4D)
        else:
            return False
        return True

    def _send_truth(self) -> None:
        q = self.px4.world.quad.state
        roll, pitch = q.tilt()
        w, x, y, z = quaternion_from_rpy(roll, pitch, q.yaw_rad)
        p = q.position_ned_m
        lat, lon, alt = ned_to_geodetic(
            (float(p[0]), float(p[1]), float(p[2])), self.px4.cfg.origin_lat_lon_alt
        )
        v = q.velocity_ned_mps
        self._mav.hil_state_quaternion_send(
            int(self.px4.time_s * 1e6),
            [w, x, y, z],
            0.0,
            0.0,
            0.0,
            int(lat * 1e7),
            int(lon * 1e7),
            int(alt * 1000),
            int(v[0] * 100),
            int(v[1] * 100),
            int(v[2] * 100),
            0,
            0,
            0,
            0,
            0,
        )

    def _landed_state(self) -> int:
        return _MAV_LANDED_STATE[self.px4.landed_state]


async def serve_standalone(mission: MissionConfig, stop: asyncio.Event) -> FakeVehicle:
    """`lander sim-vehicle`: the fake vehicle alone, sending to 127.0.0.1:<api_port> like PX4 SITL."""
    assert mission.sim is not None
    vehicle = FakeVehicle(mission, ("127.0.0.1", mission.sim.autopilot.api_port))
    await vehicle.start("0.0.0.0", 0)
    log.info("fake PX4 up", sends_to=f"127.0.0.1:{mission.sim.autopilot.api_port}", bound=vehicle.local_port)
    runner = asyncio.create_task(vehicle.run())
    await stop.wait()
    vehicle.close()
    await runner
    return vehicle
