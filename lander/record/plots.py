"""`lander plot`: a flight log's figures, drawn with matplotlib (off-screen) as PNGs, and a
one-page summary of the flight (PNG and PDF).

Top view of both tracks (equal axes, fitted to them, start and touchdown marked), altitude
against the pad's height, horizontal error over time (the estimate after touchdown shown as the
prediction it is), the estimator's motion-model probabilities, the state machine's timeline, and
setpoints against the achieved velocity.  Time is from lander's first tick; a log cut short (a
SIGKILL) is drawn as far as it goes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lander.fsm import Phase
from lander.record.reader import FlightLog, LogError

Vec = NDArray[np.float64]
DRONE, ROBOT, ESTIMATE, TRUTH, SETPOINT, GREY = (
    "#1f5fa8",
    "#e08a2c",
    "#2a9d5c",
    "#c0392b",
    "#d35400",
    "#7f8c8d",
)


@dataclass
class Flight:
    """What the figures need, taken out of the log once; times in seconds from the first tick."""

    name: str
    t_s: Vec
    position_ned_m: Vec  # (N, 3), telemetry
    velocity_ned_mps: Vec
    phases: list[str]
    setpoints: list[tuple[float, float, float] | None]
    estimate_t_s: Vec
    estimate_ned_m: Vec  # placed in the autopilot's frame (it lives in the dead-reckoned one)
    estimate_offset_m: Vec  # horizontal, estimate − drone, as lander judged it
    models: list[tuple[float, dict[str, float]]]
    uav_t_s: Vec
    uav_ned_m: Vec
    ugv_t_s: Vec
    ugv_ned_m: Vec
    transitions: list[dict[str, Any]]
    truncated: str | None
    touchdown_s: float | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def outcome(self) -> str:
        final = self.phases[-1] if self.phases else "no ticks"
        if self.touchdown_s is not None:
            return "landed" if final in ("touchdown", "disarm", "done") else f"touched down, then {final}"
        last = self.transitions[-1] if self.transitions else None
        if last is not None and last.get("to") in ("abort", "released"):
            return f"{last['to']}: {last.get('reason', '')}"
        return f"ended in {final}" + (" (log cut short)" if self.truncated else "")


def _start_s(log: FlightLog) -> float:
    """The run's start, or (a log killed before its run record) its first tick or sample."""
    try:
        return log.start_time_s
    except LogError:
        for topic in ("/tick", "/telemetry"):
            bodies = log.topic(topic)
            if bodies:
                return min(float(b["time_s"]) for b in bodies)
    return 0.0


def _poses(bodies: list[dict[str, Any]], start: float, offset_ns: int) -> tuple[Vec, Vec]:
    """Truth poses, their wall-clock stamps taken back to lander's clock."""
    if not bodies:
        return np.zeros(0), np.zeros((0, 3))
    ns = np.array(
        [b["timestamp"]["sec"] * 1_000_000_000 + b["timestamp"]["nsec"] - offset_ns for b in bodies]
    )
    t = ns * 1e-9 - start
    xyz = np.array([[b["pose"]["position"][k] for k in ("x", "y", "z")] for b in bodies], np.float64)
    return t, xyz


def flight_of(log: FlightLog) -> Flight:
    start = _start_s(log)
    ticks = log.ticks
    tel = [k["telemetry"] for k in ticks]
    est = log.topic("/estimator/state")
    uav_t, uav = _poses(log.topic("/truth/uav"), start, log.clock_offset_ns)
    ugv_t, ugv = _poses(log.topic("/truth/ugv"), start, log.clock_offset_ns)
    transitions = [{**tr, "t_s": float(tr["time_s"]) - start} for tr in log.topic("/fsm/transition") if tr]
    sent = [k.get("sent") or k.get("setpoint") for k in ticks]
    tel_t = np.array([float(k["time_s"]) for k in ticks])
    tel_pos = np.array([x["position_ned_m"] for x in tel], np.float64).reshape(-1, 3)
    nav_at = {
        float(i["time_s"]): i["dead_reckoned_ned_m"]
        for i in log.topic("/control/internals")
        if i.get("dead_reckoned_ned_m") is not None
    }
    est_t = np.array([float(e["time_s"]) for e in est])
    est_pos = np.array([e["position_ned_m"] for e in est], np.float64).reshape(-1, 3)
    # the drone where lander placed the pad from: dead-reckoned when the log says so
    drone = np.array(
        [nav_at[t] if t in nav_at else [np.interp(t, tel_t, tel_pos[:, k]) for k in range(3)] for t in est_t],
        np.float64,
    ).reshape(-1, 3)
    drone_tel = np.array([[np.interp(t, tel_t, tel_pos[:, k]) for k in range(3)] for t in est_t]).reshape(
        -1, 3
    )
    flight = Flight(
        name=_mission_name(log),
        t_s=tel_t - start,
        position_ned_m=tel_pos,
        velocity_ned_mps=np.array([x["velocity_ned_mps"] for x in tel], np.float64).reshape(-1, 3),
        phases=[str(k["phase"]) for k in ticks],
        setpoints=[tuple(s["velocity_ned_mps"]) if s else None for s in sent],
        estimate_t_s=est_t - start,
        estimate_ned_m=est_pos - drone + drone_tel,
        estimate_offset_m=np.hypot(*(est_pos[:, :2] - drone[:, :2]).T) if len(est_pos) else np.zeros(0),
        models=[
            (float(e["time_s"]) - start, dict(e["model_probabilities"]))
            for e in est
            if e.get("model_probabilities")
        ],
        uav_t_s=uav_t,
        uav_ned_m=uav,
        ugv_t_s=ugv_t,
        ugv_ned_m=ugv,
        transitions=transitions,
        truncated=log.truncated,
    )
    flight.touchdown_s = next((tr["t_s"] for tr in transitions if tr.get("to") == "touchdown"), None)
    if log.truncated:
        flight.notes.append(f"log cut short ({log.truncated}): drawn as far as it goes")
    return flight


def _mission_name(log: FlightLog) -> str:
    import json

    raw = log.metadata.get("mission", {})
    try:
        return str(json.loads(raw.get("json", "{}")).get("name") or log.path.stem)
    except (ValueError, AttributeError):
        return log.path.stem


# ---------------------------------------------------------------------------------------------
# One function per figure, each drawing on the axes it is given (so the summary page reuses them)


def _time_axis(ax: Any, f: Flight) -> None:
    ax.set_xlabel("time since lander took control [s]")
    end = float(f.t_s[-1]) if len(f.t_s) else 1.0
    ax.set_xlim(left=min(0.0, float(f.t_s[0]) if len(f.t_s) else 0.0), right=max(end, 1.0))
    if f.touchdown_s is not None:
        ax.axvline(f.touchdown_s, color=GREY, lw=1, ls="--")
        ax.annotate("touchdown", (f.touchdown_s, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(3, -12), textcoords="offset points", fontsize=8, color=GREY)  # fmt: skip
    ax.grid(True, alpha=0.3)


def _legend(ax: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _at(t: Vec, xyz: Vec, when: float) -> Vec | None:
    if not len(t):
        return None
    return np.array([np.interp(when, t, xyz[:, k]) for k in range(3)])


def draw_top_view(ax: Any, f: Flight) -> None:
    ax.set_title("Top view")
    if len(f.ugv_ned_m):
        ax.plot(
            f.ugv_ned_m[:, 1],
            f.ugv_ned_m[:, 0],
            color=ROBOT,
            lw=4,
            alpha=0.45,
            label="robot (truth)",
            zorder=2,
        )
        ax.plot(f.ugv_ned_m[0, 1], f.ugv_ned_m[0, 0], "s", color=ROBOT, ms=7, label="robot start", zorder=4)
    if len(f.estimate_ned_m):
        before = f.estimate_t_s <= (f.touchdown_s if f.touchdown_s is not None else math.inf)
        e = f.estimate_ned_m[before]
        ax.plot(e[:, 1], e[:, 0], ".", color=ESTIMATE, ms=2, label="pad (estimate)", zorder=3)
    if len(f.position_ned_m):
        p = f.position_ned_m
        ax.plot(p[:, 1], p[:, 0], color=DRONE, lw=1.5, label="drone (telemetry)", zorder=5)
        ax.plot(p[0, 1], p[0, 0], "o", color=DRONE, ms=7, label="drone start", zorder=6)
        if f.touchdown_s is not None:
            td = _at(f.t_s, p, f.touchdown_s)
            if td is not None:
                ax.plot(td[1], td[0], "X", color=TRUTH, ms=10, label="touchdown", zorder=7)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")  # the short side widened, not the track squashed
    ax.grid(True, alpha=0.3)
    _legend(ax)


def draw_altitude(ax: Any, f: Flight) -> None:
    ax.set_title("Altitude")
    if len(f.position_ned_m):
        ax.plot(f.t_s, -f.position_ned_m[:, 2], color=DRONE, label="drone (telemetry)")
        ax.plot(f.t_s[0], -f.position_ned_m[0, 2], "o", color=DRONE, ms=6, label="lander takes control")
    if len(f.uav_ned_m):
        ax.plot(f.uav_t_s, -f.uav_ned_m[:, 2], color=GREY, lw=1, label="drone (truth)")
    if len(f.ugv_ned_m):
        ax.plot(f.ugv_t_s, -f.ugv_ned_m[:, 2], color=ROBOT, label="pad height (truth)")
    elif len(f.estimate_ned_m):
        ax.plot(f.estimate_t_s, -f.estimate_ned_m[:, 2], color=ESTIMATE, label="pad height (estimate)")
    ax.set_ylabel("height above home [m]")
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    _time_axis(ax, f)
    _legend(ax)


def draw_horizontal_error(ax: Any, f: Flight) -> None:
    ax.set_title("Horizontal distance, drone to pad")
    if len(f.estimate_offset_m):
        err = f.estimate_offset_m
        cut = f.touchdown_s if f.touchdown_s is not None else math.inf
        before = f.estimate_t_s <= cut
        ax.plot(
            f.estimate_t_s[before],
            err[before],
            color=ESTIMATE,
            label="estimate − drone\n(as lander judged it)",
        )
        if (~before).any():
            ax.plot(f.estimate_t_s[~before], err[~before], color=ESTIMATE, ls=":", alpha=0.6,
                    label="after touchdown: the estimator\npredicting, not measuring")  # fmt: skip
    if len(f.uav_ned_m) and len(f.ugv_ned_m):
        ugv = np.column_stack([np.interp(f.uav_t_s, f.ugv_t_s, f.ugv_ned_m[:, k]) for k in (0, 1)])
        ax.plot(f.uav_t_s, np.hypot(*(f.uav_ned_m[:, :2] - ugv).T), color=TRUTH, lw=1, label="truth")
    ax.set_ylabel("distance [m]")
    ax.set_ylim(bottom=0.0)
    _time_axis(ax, f)
    _legend(ax)


def draw_state_machine(ax: Any, f: Flight) -> None:
    phases = [p.value for p in Phase]
    index = {p: i for i, p in enumerate(phases)}
    ax.set_title("State machine")
    if f.phases:
        ax.step(f.t_s, [index.get(p, math.nan) for p in f.phases], where="post", color=DRONE, lw=2)
    ax.set_yticks(range(len(phases)), phases, fontsize=8)
    ax.set_ylim(-0.5, len(phases) - 0.5)  # every phase inside the axes, the first and last too
    ax.set_ylabel("phase")
    _time_axis(ax, f)


def draw_velocity(ax: Any, f: Flight, axis: int) -> None:
    name = ("north", "east", "down")[axis]
    ax.set_title(f"Velocity {name}: setpoint and achieved")
    if len(f.t_s):
        sp = np.array([s[axis] if s is not None else math.nan for s in f.setpoints])
        ax.plot(f.t_s, f.velocity_ned_mps[:, axis], color=DRONE, lw=1.2, label="achieved (telemetry)")
        ax.step(f.t_s, sp, where="post", color=SETPOINT, lw=1.2, label="setpoint sent", zorder=3)
    ax.set_ylabel(f"v {name} [m/s]")
    _time_axis(ax, f)
    _legend(ax)


def draw_models(ax: Any, f: Flight) -> None:
    ax.set_title("Motion-model probabilities (the estimator's bank)")
    names = list(f.models[0][1]) if f.models else []
    t = np.array([m[0] for m in f.models])
    for name in names:
        ax.plot(t, [m[1].get(name, math.nan) for m in f.models], label=name.replace("_", " "))
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("probability")
    _time_axis(ax, f)
    _legend(ax)


def _top_view_size(f: Flight) -> tuple[float, float]:
    """A figure shaped like the tracks (within reason), so a long straight run is not a sliver."""
    tracks = [a for a in (f.position_ned_m, f.ugv_ned_m) if len(a)]
    if not tracks:
        return 8.0, 6.0
    xy = np.vstack([a[:, :2] for a in tracks])
    east, north = np.ptp(xy[:, 1]) + 2.0, np.ptp(xy[:, 0]) + 2.0
    aspect = min(max(north / east, 0.45), 1.3)
    return 9.0, 2.0 + 6.0 * aspect


FIGURES: dict[str, Callable[[Any, Flight], None]] = {
    "top_view": draw_top_view,
    "altitude": draw_altitude,
    "horizontal_error": draw_horizontal_error,
    "state_machine": draw_state_machine,
    "velocity_north": lambda ax, f: draw_velocity(ax, f, 0),
    "velocity_east": lambda ax, f: draw_velocity(ax, f, 1),
    "velocity_down": lambda ax, f: draw_velocity(ax, f, 2),
    "model_probabilities": draw_models,
}


def _contact_down_mps(f: Flight) -> float | None:
    """The down speed when the feet met the roof: the last sample still sinking before the
    touchdown was confirmed (confirmation takes a few ticks after contact)."""
    if f.touchdown_s is None or not len(f.t_s):
        return None
    window = (f.t_s >= f.touchdown_s - 1.0) & (f.t_s <= f.touchdown_s)
    down = f.velocity_ned_mps[window, 2]
    sinking = np.flatnonzero(down >= 0.15)
    return float(down[sinking[-1]]) if len(sinking) else None


def _summary_lines(f: Flight) -> list[str]:
    lines = [f"{f.name}: {f.outcome}"]
    if f.touchdown_s is not None:
        uav, ugv = _at(f.uav_t_s, f.uav_ned_m, f.touchdown_s), _at(f.ugv_t_s, f.ugv_ned_m, f.touchdown_s)
        where = ""
        if uav is not None and ugv is not None:
            where = f", {math.hypot(*(uav[:2] - ugv[:2])):.3f} m from the pad centre (truth)"
        down = ""
        contact_mps = _contact_down_mps(f)
        if contact_mps is not None:
            down = f", descending at {contact_mps:.2f} m/s at contact"
        lines.append(f"touchdown {f.touchdown_s:.1f} s after lander took control{where}{down}")
    retries = sum(1 for tr in f.transitions if tr.get("to") in ("go_around", "reacquire"))
    lines.append(f"{len(f.t_s)} ticks, {len(f.transitions)} transitions, {retries} go-arounds or re-searches")
    return lines + f.notes


def write_plots(log: FlightLog, out_dir: Path) -> list[Path]:
    """Every figure as a PNG, and summary.png / summary.pdf: the flight on one page."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = flight_of(log)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw in FIGURES.items():
        if name == "model_probabilities" and not f.models:
            continue
        size = _top_view_size(f) if name == "top_view" else (9.0, 4.2)
        fig, ax = plt.subplots(figsize=size, layout="constrained")
        draw(ax, f)
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    fig = plt.figure(figsize=(11.69, 8.27), layout="constrained")  # A4 landscape
    grid = fig.add_gridspec(3, 2, height_ratios=[1.2, 1.0, 1.0])
    fig.suptitle("\n".join(_summary_lines(f)), fontsize=10, ha="left", x=0.02)
    for (r, c), name in zip(
        [(0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)],
        ["top_view", "altitude", "horizontal_error", "state_machine", "velocity_north", "velocity_down"],
        strict=True,
    ):
        FIGURES[name](fig.add_subplot(grid[r, c]), f)
    for suffix in ("png", "pdf"):
        path = out_dir / f"summary.{suffix}"
        fig.savefig(path, dpi=110)
        written.append(path)
    plt.close(fig)
    return written
