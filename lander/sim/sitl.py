"""Real autopilots in software: boot PX4 SITL (SIH) or ArduCopter SITL, fresh, on ports of their own.

Where the autopilot lives comes from the environment: ``PX4_SITL`` names a folder with
``bin/px4`` and ``etc/`` (``../shared/sitl/px4``, or PX4's own ``build/px4_sitl_default``);
``ARDUPILOT_SITL`` one with ``bin/arducopter`` (and ``defaults/copter.parm``, else ArduPilot's
defaults are its own).  Every boot gets an empty working directory and free ports, so flights can
run beside each other and beside anything else that uses the standard 14540/5760.  PX4 boots with
EKF2 told the noise of SIH's IMU (:data:`SIH_EKF2_PARAMS`).

PX4's module commands (``px4-param``, ``px4-commander``…) are symlinks to ``px4`` in a build; a
copied tree may hold them as plain files (a read-only copy that flattened the links), so the boot
lays a private ``bin/`` of real links beside the working directory.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from lander.config import merge_dotted

AutopilotKind = Literal["px4", "ardupilot"]
_ENV = {"px4": "PX4_SITL", "ardupilot": "ARDUPILOT_SITL"}
_PX4_READY = "Ready for takeoff"  # PX4's console line once it can arm

# SIH's IMU is noisy by design (sih.cpp: accelerometer 0.5 / 1.7 / 1.4 m/s², gyro 0.14 / 0.07 /
# 0.03 rad/s on x / y / z), and EKF2's defaults assume a real one (0.35 m/s², 0.015 rad/s).  Told
# what it is (each at the parameter's maximum, near SIH's noise), EKF2's horizontal velocity error
# falls from 0.11-0.16 / 0.27-0.43 to 0.03-0.06 / 0.14-0.18 m/s RMS north / east, and its roll
# bias from +1.4-1.7° to within ±0.6° (ulogs against SIH's truth; docs/results.md, 2026-12-18).
# Every PX4 boot gets these unless its own params say otherwise: a vehicle's estimator is tuned to
# its sensors, and these are SIH's.
SIH_EKF2_PARAMS: dict[str, float] = {"EKF2_ACC_NOISE": 1.0, "EKF2_GYR_NOISE": 0.1}


class SitlError(Exception):
    """The SITL cannot be found or would not boot; the message says what is missing."""


@dataclass(frozen=True, slots=True)
class SitlInstall:
    kind: AutopilotKind
    root: Path

    @property
    def binary(self) -> Path:
        return self.root / "bin" / ("px4" if self.kind == "px4" else "arducopter")


def locate(kind: AutopilotKind, environ: dict[str, str] | None = None) -> SitlInstall:
    """The install named by the environment, checked; a :class:`SitlError` says what is missing."""
    env = os.environ if environ is None else environ
    name = _ENV[kind]
    value = env.get(name)
    if not value:
        raise SitlError(f"{name} is not set: point it at a {kind} SITL folder (e.g. ../shared/sitl/{kind})")
    install = SitlInstall(kind, Path(value).resolve())
    if not install.binary.is_file() or not os.access(install.binary, os.X_OK):
        raise SitlError(f"{name}={value}: no executable {install.binary.relative_to(install.root)} there")
    if kind == "px4" and not (install.root / "etc" / "init.d-posix" / "rcS").is_file():
        raise SitlError(f"{name}={value}: no etc/init.d-posix/rcS (PX4's ROMFS) there")
    return install


def free_port() -> int:
    """A UDP port on loopback that nothing holds now (the fake vehicle's, a SITL's)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _tcp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _free_px4_instance() -> int:
    """PX4 refuses a second server on one instance (a lock per instance in /tmp); instance N also
    shifts its fixed payload/gimbal ports and makes its MAV_SYS_ID N+1."""
    import fcntl

    for instance in range(1 + os.getpid() % 20, 60):
        lock = Path(f"/tmp/px4_lock-{instance}")
        try:
            with lock.open("a") as f:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                fcntl.flock(f, fcntl.LOCK_UN)
            return instance
        except OSError:
            continue
    raise SitlError("no free PX4 SITL instance (its /tmp/px4_lock-N are all held)")


def _px4_bin(install: SitlInstall, into: Path) -> Path:
    """A private bin/ whose module commands are real links to px4 (see the module docstring)."""
    src = install.root / "bin"
    into.mkdir(parents=True)
    (into / "px4").symlink_to(install.binary)
    for entry in src.iterdir():
        if not entry.name.startswith("px4-"):
            continue
        if entry.is_symlink() or entry.stat().st_size <= 8:
            (into / entry.name).symlink_to("px4")  # a module command: px4 dispatches on argv[0]
        else:
            (into / entry.name).symlink_to(entry)  # px4-alias.sh and the like
    return into / "px4"


class SitlAutopilot:
    """One fresh boot of a SITL autopilot.  ``start()``, fly against :attr:`url`, ``stop()``."""

    def __init__(
        self,
        install: SitlInstall,
        root: Path,
        instance: int = 0,
        params: dict[str, float] | None = None,
    ) -> None:
        self.install = install
        self.root = root.resolve()  # the autopilot runs in root/work: every path it is given is absolute
        self.instance = instance
        self.params = params or {}
        self.log_path = root / "autopilot.log"
        self._proc: subprocess.Popen[bytes] | None = None
        self.url = ""
        self.gcs_url = ""  # a second MAVLink link, as a ground station has (pymavlink form)

    @property
    def kind(self) -> AutopilotKind:
        return self.install.kind

    def start(self, ready_timeout_s: float = 30.0) -> None:
        if self.root.exists() and any(self.root.iterdir()):
            raise SitlError(f"{self.root} is not empty: a fresh boot needs an empty directory")
        self.root.mkdir(parents=True, exist_ok=True)
        work = self.root / "work"
        work.mkdir()
        env = dict(os.environ)
        if self.kind == "px4":
            api_remote = free_port()
            gcs_remote = free_port()
            env.update(
                PX4_SIM_MODEL="sihsim_quadx",
                PX4_SIMULATOR="sihsim",
                PX4_SIM_SPEED_FACTOR="1",
                PX4_API_REMOTE_PORT=str(api_remote),
                PX4_API_LOCAL_PORT=str(free_port()),
                PX4_GCS_LOCAL_PORT=str(free_port()),
                PX4_GCS_REMOTE_PORT=str(gcs_remote),
            )
            boot_params = {**SIH_EKF2_PARAMS, **self.params}
            env.update({f"PX4_PARAM_{k}": str(v) for k, v in boot_params.items()})
            binary = _px4_bin(self.install, self.root / "bin")
            self.instance = self.instance or _free_px4_instance()
            argv = [
                str(binary),
                "-d",
                "-w",
                str(work),
                "-i",
                str(self.instance),
                str(self.install.root / "etc"),
            ]
            self.url = f"udpin://127.0.0.1:{api_remote}"
            self.gcs_url = f"udpin:127.0.0.1:{gcs_remote}"
        else:
            instance = self.instance or self._free_ardupilot_instance()
            self.instance = instance
            defaults = self.install.root / "defaults" / "copter.parm"
            argv = [str(self.install.binary), "--model", "quad", "-w", "-I", str(instance)]
            extra = self.root / "extra.parm"
            files = [str(defaults)] if defaults.is_file() else []
            if self.params:
                extra.write_text("".join(f"{k} {v}\n" for k, v in self.params.items()))
                files.append(str(extra))
            if files:
                argv += ["--defaults", ",".join(files)]
            self.url = f"tcpout://127.0.0.1:{5760 + 10 * instance}"
            self.gcs_url = f"tcp:127.0.0.1:{5762 + 10 * instance}"  # SERIAL1
        log = self.log_path.open("wb")
        self._proc = subprocess.Popen(
            argv,
            cwd=work,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        log.close()
        self._wait_booted(ready_timeout_s)

    def _free_ardupilot_instance(self) -> int:
        # SERIAL0..2 are TCP 5760/5762/5763 + 10·I; start above the standard instance 0
        for instance in range(1 + os.getpid() % 40, 200):
            base = 5760 + 10 * instance
            if all(_tcp_free(base + k) for k in (0, 2, 3)):
                return instance
        raise SitlError("no free ArduPilot SITL instance (TCP 5760 + 10·I) found")

    def _wait_booted(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            assert self._proc is not None
            if self._proc.poll() is not None:
                raise SitlError(
                    f"{self.kind} SITL exited at boot ({self._proc.returncode}): see {self.log_path}"
                )
            text = self.log_path.read_bytes().decode(errors="replace")
            if self.kind == "px4" and _PX4_READY in text:
                return
            if self.kind == "ardupilot" and not _tcp_free(5760 + 10 * self.instance):
                return  # SERIAL0 waits for lander: the simulation starts when it connects
            time.sleep(0.2)
        self.stop()
        raise SitlError(f"{self.kind} SITL not booted within {timeout_s:.0f} s: see {self.log_path}")

    def stop(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None or proc.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5.0)

    def px4_command(self, module: str, *args: str, timeout_s: float = 20.0) -> str:
        """One of PX4's module commands on this boot, as its console would run it
        (``px4_command("landing_target_estimator", "start")``): its output.  SitlError when it
        fails or this is not a running PX4."""
        if self.kind != "px4" or not self.alive():
            raise SitlError(f"{module} {' '.join(args)}: no PX4 running here")
        # a module command is the px4 binary under the module's name, talking to this instance
        argv = [str(self.root / "bin" / f"px4-{module}"), "--instance", str(self.instance), *args]
        try:
            done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise SitlError(f"{module} {' '.join(args)}: {exc}") from exc
        output = (done.stdout + done.stderr).strip()
        if done.returncode != 0:
            raise SitlError(f"{module} {' '.join(args)} failed ({done.returncode}): {output}")
        return output

    def kill(self) -> None:
        """SIGKILL, as a crash would: no goodbye on the link."""
        if self._proc is not None and self._proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self._proc.pid, signal.SIGKILL)

    def alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def __enter__(self) -> SitlAutopilot:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def fly(
    install: SitlInstall,
    mission_path: Path,
    out_dir: Path,
    overrides: dict[str, object] | None = None,
    during: Callable[[SitlAutopilot, Path], None] | None = None,
    timeout_s: float = 400.0,
    params: dict[str, float] | None = None,
    before: Callable[[SitlAutopilot], None] | None = None,
) -> dict[str, object]:
    """One whole `lander fly` against a fresh boot: its JSON summary, with its exit code.

    ``overrides`` are dotted mission keys (``sim.ugv.speed_mps``); the connection url is the
    boot's; ``params`` are the autopilot's parameters at boot (ArduPilot's PLND_* take effect only
    at boot).  ``during(autopilot, lander_log)`` runs in a thread beside the flight (a pilot's
    takeover, killing the autopilot); ``before(autopilot)`` runs once it is up, before lander starts
    (a sensor fed to it that must be in place before arming).  The autopilot's log, lander's log and
    the flight's MCAP stay in ``out_dir``.
    """
    import json
    import sys
    import threading

    import yaml

    out_dir.mkdir(parents=True, exist_ok=True)
    base = yaml.safe_load(mission_path.read_text())
    pad = base.get("pad")
    if isinstance(pad, str) and not Path(pad).is_absolute():
        base["pad"] = str((mission_path.parent / pad).resolve())
    wanted = merge_dotted(base, dict(overrides or {}))
    # the mission's own boot parameters (sim.sitl_boot_params), under the caller's
    sim_section = wanted.get("sim")
    asked = sim_section.get("sitl_boot_params") if isinstance(sim_section, dict) else None
    boot = {str(k): float(v) for k, v in asked.items()} if isinstance(asked, dict) else {}
    autopilot = SitlAutopilot(install, out_dir / "sitl", params={**boot, **(params or {})} or None)
    autopilot.start()
    try:
        if before is not None:
            before(autopilot)
        mission = merge_dotted(wanted, {"connection.url": autopilot.url})
        mission_file = out_dir / "mission.yaml"
        mission_file.write_text(yaml.safe_dump(mission, sort_keys=False))
        argv = [sys.executable, "-m", "lander", "fly", "--config", str(mission_file)]
        argv += ["--record", str(out_dir / "flight.mcap"), "--json", "--json-logs"]
        log_path = out_dir / "lander.log"
        with log_path.open("wb") as err:
            proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL)
            helper = None
            if during is not None:
                helper = threading.Thread(target=during, args=(autopilot, log_path), daemon=True)
                helper.start()
            try:
                stdout, _ = proc.communicate(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
                return {"outcome": "harness_timeout", "exit_code": None, "autopilot": install.kind}
        lines = [ln for ln in stdout.decode(errors="replace").splitlines() if ln.startswith("{")]
        summary: dict[str, object] = json.loads(lines[-1]) if lines else {"outcome": "no_summary"}
        summary["exit_code"] = proc.returncode
        summary["autopilot"] = install.kind
        summary["autopilot_alive"] = autopilot.alive()
        return summary
    finally:
        autopilot.stop()


def wait_for_log(log_path: Path, text: str, timeout_s: float) -> bool:
    """Until ``text`` appears in a log being written (for a ``during`` hook); False on timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log_path.exists() and text in log_path.read_text(errors="replace"):
            return True
        time.sleep(0.1)
    return False
