"""`lander plot`: the thesis-style figures (5.6-5.11) of a flight log, drawn with OpenCV as PNGs.

Top view of both paths, altitude against the pad's height, horizontal error over time, the
estimator's motion model probabilities, the state machine's timeline, and setpoints against the
achieved velocity.  A small line-plot helper on
OpenCV keeps matplotlib (and its dependencies) out of the install.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.fsm import Phase
from lander.record.reader import FlightLog

Color = tuple[int, int, int]
_BLUE: Color = (200, 90, 30)
_ORANGE: Color = (30, 130, 240)
_GREEN: Color = (60, 160, 60)
_RED: Color = (50, 50, 210)
_GREY: Color = (120, 120, 120)
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _nice_ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    span = hi - lo
    if span <= 0:
        return [lo]
    raw = span / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 5, 10) if m * mag >= raw), default=raw)
    start = math.ceil(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step) + 1)]


@dataclass
class _Series:
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    color: Color
    label: str
    step: bool = False


@dataclass
class Figure:
    title: str
    xlabel: str
    ylabel: str
    width_px: int = 960
    height_px: int = 540
    equal_axes: bool = False
    series: list[_Series] = field(default_factory=list)
    y_labels: dict[float, str] | None = None

    def line(self, x: list[float], y: list[float], color: Color, label: str, step: bool = False) -> None:
        xs, ys = np.asarray(x, np.float64), np.asarray(y, np.float64)
        ok = np.isfinite(xs) & np.isfinite(ys)
        if ok.any():
            self.series.append(_Series(xs[ok], ys[ok], color, label, step))

    def render(self) -> NDArray[np.uint8]:
        img = np.full((self.height_px, self.width_px, 3), 255, np.uint8)
        left, right, top, bottom = 90, 30, 50, 60
        w, h = self.width_px - left - right, self.height_px - top - bottom
        cv2.putText(img, self.title, (left, 32), _FONT, 0.7, (0, 0, 0), 2, cv2.LINE_AA)
        if not self.series:
            cv2.putText(img, "no data", (left + w // 2 - 40, top + h // 2), _FONT, 0.7, _GREY, 1, cv2.LINE_AA)
            return img
        xs = np.concatenate([s.x for s in self.series])
        ys = np.concatenate([s.y for s in self.series])
        x0, x1, y0, y1 = float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max())
        if x1 - x0 < 1e-9:
            x0, x1 = x0 - 1, x1 + 1
        if y1 - y0 < 1e-9:
            y0, y1 = y0 - 1, y1 + 1
        pad_y = 0.05 * (y1 - y0)
        y0, y1 = y0 - pad_y, y1 + pad_y
        if self.equal_axes:
            scale = max((x1 - x0) / w, (y1 - y0) / h)
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            x0, x1 = cx - scale * w / 2, cx + scale * w / 2
            y0, y1 = cy - scale * h / 2, cy + scale * h / 2

        def px(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.int32]:
            u = left + (x - x0) / (x1 - x0) * w
            v = top + h - (y - y0) / (y1 - y0) * h
            return np.stack([u, v], axis=1).round().astype(np.int32)

        cv2.rectangle(img, (left, top), (left + w, top + h), (0, 0, 0), 1)
        for t in _nice_ticks(x0, x1):
            u = int(round(left + (t - x0) / (x1 - x0) * w))
            cv2.line(img, (u, top), (u, top + h), (235, 235, 235), 1)
            cv2.putText(img, f"{t:g}", (u - 12, top + h + 20), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        y_ticks = sorted(self.y_labels) if self.y_labels else _nice_ticks(y0, y1)
        for t in y_ticks:
            v = int(round(top + h - (t - y0) / (y1 - y0) * h))
            cv2.line(img, (left, v), (left + w, v), (235, 235, 235), 1)
            text = self.y_labels[t] if self.y_labels else f"{t:g}"
            cv2.putText(
                img, text, (4 if self.y_labels else left - 60, v + 5), _FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA
            )
        cv2.putText(
            img,
            self.xlabel,
            (left + w // 2 - 40, self.height_px - 15),
            _FONT,
            0.55,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        if not self.y_labels:
            cv2.putText(img, self.ylabel, (8, top - 12), _FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        for i, s in enumerate(self.series):
            x, y = s.x, s.y
            if s.step and len(x) > 1:
                x = np.repeat(x, 2)[1:]
                y = np.repeat(y, 2)[:-1]
            cv2.polylines(img, [px(x, y).reshape(-1, 1, 2)], False, s.color, 2, cv2.LINE_AA)
            ly = top + 18 + 20 * i
            cv2.line(img, (left + w - 200, ly - 5), (left + w - 175, ly - 5), s.color, 3)
            cv2.putText(img, s.label, (left + w - 168, ly), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        return img


def _xyz(bodies: list[dict[str, object]], key: str) -> NDArray[np.float64]:
    return np.asarray([b[key] for b in bodies], np.float64).reshape(-1, 3) if bodies else np.zeros((0, 3))


def figures(log: FlightLog) -> dict[str, Figure]:
    ticks = log.ticks
    start = log.start_time_s
    t = [float(k["time_s"]) - start for k in ticks]
    tel = [k["telemetry"] for k in ticks]
    pos = np.asarray([x["position_ned_m"] for x in tel], np.float64).reshape(-1, 3)
    vel = np.asarray([x["velocity_ned_mps"] for x in tel], np.float64).reshape(-1, 3)
    est = log.topic("/estimator/state")
    t_est = [float(e["time_s"]) - start for e in est]
    est_pos = _xyz(est, "position_ned_m")
    truth_uav = log.topic("/truth/uav")
    truth_ugv = log.topic("/truth/ugv")

    def pose_xyz(bodies: list[dict[str, object]]) -> tuple[list[float], NDArray[np.float64]]:
        ts = [b["timestamp"]["sec"] + b["timestamp"]["nsec"] * 1e-9 - start for b in bodies]  # type: ignore[index]
        xyz = np.asarray(
            [[b["pose"]["position"][k] for k in ("x", "y", "z")] for b in bodies],  # type: ignore[index]
            np.float64,
        ).reshape(-1, 3)
        return ts, xyz

    out: dict[str, Figure] = {}
    top = Figure("Top view", "east [m]", "north [m]", equal_axes=True)
    top.line(list(pos[:, 1]), list(pos[:, 0]), _BLUE, "drone (telemetry)")
    if truth_ugv:
        _, ugv = pose_xyz(truth_ugv)
        top.line(list(ugv[:, 1]), list(ugv[:, 0]), _ORANGE, "robot (truth)")
    if len(est_pos):
        top.line(list(est_pos[:, 1]), list(est_pos[:, 0]), _GREEN, "pad (estimate)")
    out["top_view"] = top

    side = Figure("Altitude", "time [s]", "height [m]")
    side.line(t, list(-pos[:, 2]), _BLUE, "drone (telemetry)")
    if truth_uav:
        tu, uav = pose_xyz(truth_uav)
        side.line(tu, list(-uav[:, 2]), _GREY, "drone (truth)")
    if truth_ugv:
        tg, ugv = pose_xyz(truth_ugv)
        side.line(tg, list(-ugv[:, 2]), _ORANGE, "pad height (truth)")
    elif len(est_pos):
        side.line(t_est, list(-est_pos[:, 2]), _GREEN, "pad height (estimate)")
    out["altitude"] = side

    err = Figure("Horizontal error to the pad", "time [s]", "error [m]")
    if len(est_pos):
        by_t = dict(zip(t, pos, strict=True))
        e = [
            math.hypot(*(p[:2] - by_t[te][:2])) if te in by_t else math.nan
            for te, p in zip(t_est, est_pos, strict=True)
        ]
        err.line(t_est, e, _GREEN, "estimate - drone")
    if truth_uav and truth_ugv:
        tu, uav = pose_xyz(truth_uav)
        _, ugv = pose_xyz(truth_ugv)
        err.line(tu, list(np.hypot(*(uav[:, :2] - ugv[:, :2]).T)), _RED, "truth")
    out["horizontal_error"] = err

    with_models = [e for e in est if e.get("model_probabilities")]
    if with_models:
        models = Figure("Motion model probabilities (the estimator's bank)", "time [s]", "probability")
        names = list(with_models[0]["model_probabilities"])
        t_models = [float(e["time_s"]) - start for e in with_models]
        for name, color in zip(names, (_BLUE, _ORANGE, _GREEN, _RED, _GREY), strict=False):
            values = [float(e["model_probabilities"].get(name, math.nan)) for e in with_models]
            models.line(t_models, values, color, name.replace("_", " "))
        out["model_probabilities"] = models

    phases = list(Phase)
    index = {p.value: i for i, p in enumerate(phases)}
    fsm = Figure("State machine", "time [s]", "phase")
    fsm.y_labels = {float(i): p.value for i, p in enumerate(phases)}
    fsm.line(t, [float(index[k["phase"]]) for k in ticks], _BLUE, "phase", step=True)
    out["state_machine"] = fsm

    sp = [k["sent"] or k["setpoint"] for k in ticks]
    for axis, name in enumerate(("north", "east", "down")):
        f = Figure(f"Velocity {name}: setpoint and achieved", "time [s]", "velocity [m/s]")
        f.line(
            t, [s["velocity_ned_mps"][axis] if s else math.nan for s in sp], _ORANGE, "setpoint", step=True
        )
        f.line(t, list(vel[:, axis]), _BLUE, "achieved (telemetry)")
        out[f"velocity_{name}"] = f
    return out


def write_plots(log: FlightLog, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures(log).items():
        path = out_dir / f"{name}.png"
        if not cv2.imwrite(str(path), fig.render()):
            raise OSError(f"OpenCV could not write {path}")
        written.append(path)
    return written
