"""A GNSS receiver for PX4 SIH that reports its own accuracy, for experiments only.

SIH's own receiver (``sensor_gps_sim``) reports a fixed ``eph`` of 0.9 m and a speed accuracy of
0.4 m/s whatever its noise, and EKF2 weighs it by them.  This one is SIH's truth
(HIL_STATE_QUATERNION, asked for on the boot's ground-station link) with a receiver's noise, sent
as HIL_GPS at 8 Hz, its sample ``delay_s`` old (EKF2's ``EKF2_GPS_DELAY`` default) and its
``eph`` what its noise is.  PX4 v1.17 takes HIL_GPS only with ``MAV_USEHILGPS`` 1 and only from
its own system id (instance + 1, not 1), and fixes the speed accuracy of every HIL_GPS at 0.25 m/s:
that part stays dishonest.  :func:`replace_sih_receiver` feeds it and stops SIH's own.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from typing import Any

import numpy as np

from lander.frames import ned_to_geodetic
from lander.vehicle.profiles import HIL_STATE_QUATERNION

BOOT_PARAMS = {"MAV_USEHILGPS": 1.0}


class HonestGnss:
    """A thread sending HIL_GPS built from SIH's truth plus a receiver's noise."""

    def __init__(
        self,
        url: str,
        rate_hz: float = 8.0,
        vel_sd_mps: float = 0.07,
        pos_sd_m: float = 0.2,
        pos_correlation_s: float = 30.0,
        delay_s: float = 0.11,
        seed: int = 0,
    ) -> None:
        self.url, self.rate_hz, self.delay_s = url, rate_hz, delay_s
        self.vel_sd_mps, self.pos_sd_m, self.pos_correlation_s = vel_sd_mps, pos_sd_m, pos_correlation_s
        self.rng = np.random.default_rng(seed)
        self.stopping = threading.Event()
        self.sent = 0
        self.error = ""
        self.sysid = 0
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self.stopping.set()
        self._thread.join(2.0)

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # an experiment's helper: say why it stopped, keep the flight
            self.error = f"{type(exc).__name__}: {exc}"

    def _loop(self) -> None:
        from pymavlink import mavutil

        link: Any = mavutil.mavlink_connection(self.url, source_system=255, source_component=220)
        if link.wait_heartbeat(timeout=30) is None:
            self.error = "no heartbeat on the ground-station link"
            return
        self.sysid = int(link.target_system)
        link.mav.srcSystem = self.sysid  # PX4 takes HIL_GPS only from its own system id
        for _ in range(3):  # MAV_CMD_SET_MESSAGE_INTERVAL: the truth at 50 Hz
            link.mav.command_long_send(self.sysid, 1, 511, 0, HIL_STATE_QUATERNION, 20000, 0, 0, 0, 0, 0)
        truths: collections.deque[tuple[float, Any]] = collections.deque(maxlen=200)
        period_s = 1.0 / self.rate_hz
        keep = math.exp(-period_s / self.pos_correlation_s)
        pos_noise_m = self.pos_sd_m * self.rng.standard_normal(3)
        due = time.monotonic()
        while not self.stopping.is_set():
            msg = link.recv_match(type="HIL_STATE_QUATERNION", blocking=True, timeout=0.02)
            now = time.monotonic()
            if msg is not None:
                truths.append((now, msg))
            if now < due or not truths:
                continue
            due += period_s
            # the sample the receiver measured delay_s ago
            sample = next((m for t, m in reversed(truths) if t <= now - self.delay_s), truths[0][1])
            pos_noise_m = keep * pos_noise_m + math.sqrt(
                1 - keep**2
            ) * self.pos_sd_m * self.rng.standard_normal(3)
            vel_mps = np.array([sample.vx, sample.vy, sample.vz]) / 100.0
            vel_mps = vel_mps + self.vel_sd_mps * self.rng.standard_normal(3)
            noise_ned_m = (pos_noise_m[0], pos_noise_m[1], 1.5 * pos_noise_m[2])  # vertical 1.5x
            lat_deg, lon_deg, alt_m = ned_to_geodetic(
                noise_ned_m, (sample.lat * 1e-7, sample.lon * 1e-7, sample.alt / 1e3)
            )
            speed_mps = float(np.hypot(vel_mps[0], vel_mps[1]))
            cog_cdeg = int(round(math.degrees(math.atan2(vel_mps[1], vel_mps[0])) % 360 * 100))
            eph_cm = int(round(self.pos_sd_m * 100))
            link.mav.hil_gps_send(
                int(time.time() * 1e6),
                3,  # 3D fix
                int(round(lat_deg * 1e7)),
                int(round(lon_deg * 1e7)),
                int(round(alt_m * 1e3)),  # mm
                eph_cm,
                int(eph_cm * 1.5),
                int(round(speed_mps * 100)),
                *(int(round(v * 100)) for v in vel_mps),
                cog_cdeg if speed_mps > 0.2 else 65535,
                12,
            )
            self.sent += 1


def replace_sih_receiver(
    autopilot: Any, seed: int = 0, timeout_s: float = 30.0, **settings: float
) -> HonestGnss:
    """Feed a booted PX4 SIH (booted with :data:`BOOT_PARAMS`) this receiver (``settings``: its
    noise, :class:`HonestGnss`) and stop its own, once PX4 selects ours.  RuntimeError when it
    does not."""
    gnss = HonestGnss(autopilot.gcs_url, seed=seed, **settings)  # type: ignore[arg-type]
    gnss.start()
    try:
        deadline = time.monotonic() + timeout_s
        while gnss.sent < 16:
            if gnss.error or time.monotonic() > deadline:
                raise RuntimeError(f"honest GNSS: {gnss.error or 'nothing sent'}")
            time.sleep(0.2)
        autopilot.px4_command("sensor_gps_sim", "stop")
        while time.monotonic() < deadline:
            if "MAVLINK" in autopilot.px4_command("listener", "vehicle_gps_position", "-n", "1"):
                return gnss
            time.sleep(1.0)
        raise RuntimeError("honest GNSS: PX4 did not select it")
    except Exception as exc:  # SitlError from a PX4 command as well: no flight without the receiver
        gnss.stop()
        if isinstance(exc, RuntimeError):
            raise
        raise RuntimeError(f"honest GNSS: {exc}") from exc
