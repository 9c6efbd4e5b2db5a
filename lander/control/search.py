"""The search pattern flown at the search waypoint while no pad is in view.

The pattern is sized from the camera's ground footprint at the search altitude: neighbouring
tracks are one footprint apart, less the configured overlap (the short side of the footprint, so
the spacing holds whatever the heading).  It stays inside ``max_radius_m`` of the waypoint and
inside the geofence (points beyond are pulled onto the boundary), and repeats when it ends; the
search time limit is the state machine's.  A lost moving pad is first searched along its
predicted track; :func:`pursuit_sweep_offset_m` sweeps across that track as far as the
uncertainty of the pad's velocity lets it drift.  Pure: positions and times come in as arguments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lander.config import IntrinsicsConfig, SearchConfig, SearchPattern

Point = tuple[float, float]  # north, east, metres


def footprint_m(intrinsics: IntrinsicsConfig, height_m: float) -> tuple[float, float]:
    """Ground covered by the (straight-down) camera from ``height_m``: (image width, image height)."""
    h = max(height_m, 0.0)
    return (h * intrinsics.width_px / intrinsics.fx_px, h * intrinsics.height_px / intrinsics.fy_px)


def track_spacing_m(cfg: SearchConfig, intrinsics: IntrinsicsConfig, height_m: float) -> float:
    return max(min(footprint_m(intrinsics, height_m)) * (1.0 - cfg.track_overlap), 0.5)


def pursuit_sweep_offset_m(
    time_in_search_s: float,
    age_s: float,
    cross_velocity_std_mps: float,
    footprint_half_m: float,
    period_s: float,
    max_offset_m: float,
) -> float:
    """Signed offset across a lost pad's predicted track (right of its course positive) while
    searching along it: a sine of ``period_s`` whose amplitude is how far the pad may have drifted
    across the track since its last fix (3σ of the cross-track velocity × the age) beyond what
    the footprint's half-width already covers, at most ``max_offset_m``; nought until it does."""
    amplitude_m = max(3.0 * cross_velocity_std_mps * max(age_s, 0.0) - footprint_half_m, 0.0)
    if not math.isfinite(amplitude_m):
        return 0.0
    amplitude_m = min(amplitude_m, max_offset_m)
    return amplitude_m * math.sin(2.0 * math.pi * time_in_search_s / period_s)


def _expanding_square(spacing_m: float, radius_m: float) -> list[Point]:
    """Legs of 1, 1, 2, 2, 3, 3 … spacings turning clockwise (N, E, S, W), out to ``radius_m``."""
    points: list[Point] = [(0.0, 0.0)]
    directions = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
    n = e = 0.0
    leg = 0
    while True:
        length = spacing_m * (leg // 2 + 1)
        dn, de = directions[leg % 4]
        n, e = n + dn * length, e + de * length
        if max(abs(n), abs(e)) > radius_m:
            points.append((max(-radius_m, min(radius_m, n)), max(-radius_m, min(radius_m, e))))
            return points
        points.append((n, e))
        leg += 1


def _spiral(spacing_m: float, radius_m: float) -> list[Point]:
    """An Archimedean spiral, one spacing further out per turn, sampled every half spacing."""
    points: list[Point] = [(0.0, 0.0)]
    theta = 0.0
    b = spacing_m / (2.0 * math.pi)
    while True:
        # step the angle so that consecutive points are about half a spacing apart
        theta += (0.5 * spacing_m) / max(math.hypot(b * theta, b), 1e-6)
        r = b * theta
        if r > radius_m:
            return points
        points.append((r * math.cos(theta), r * math.sin(theta)))


def pattern_points(
    cfg: SearchConfig,
    intrinsics: IntrinsicsConfig,
    height_m: float,
    waypoint_ne_m: Point,
    fence_center_ne_m: Point,
    fence_radius_m: float,
) -> list[Point]:
    """The pattern's points in NED north/east, in flying order (just the waypoint for ``none``)."""
    if cfg.pattern is SearchPattern.NONE:
        return [waypoint_ne_m]
    spacing = track_spacing_m(cfg, intrinsics, height_m)
    shape = _expanding_square if cfg.pattern is SearchPattern.EXPANDING_SQUARE else _spiral
    # keep the camera's whole footprint inside the fence: its centre stays half a spacing in
    inner_m = max(fence_radius_m - spacing, 0.0)
    out: list[Point] = []
    for dn, de in shape(spacing, cfg.max_radius_m):
        n, e = waypoint_ne_m[0] + dn, waypoint_ne_m[1] + de
        rn, re = n - fence_center_ne_m[0], e - fence_center_ne_m[1]
        r = math.hypot(rn, re)
        if r > inner_m:
            scale = inner_m / r
            n, e = fence_center_ne_m[0] + rn * scale, fence_center_ne_m[1] + re * scale
        if not out or math.hypot(n - out[-1][0], e - out[-1][1]) > 1e-6:
            out.append((n, e))
    return out


@dataclass
class SearchFollower:
    """Walks the pattern: the current point, advanced when the vehicle is near it; repeats."""

    points: list[Point]
    reach_m: float
    index: int = 0
    laps: int = 0

    def target(self, position_ne_m: Point) -> Point:
        p = self.points[self.index]
        if math.hypot(position_ne_m[0] - p[0], position_ne_m[1] - p[1]) <= self.reach_m:
            self.index += 1
            if self.index >= len(self.points):
                self.index = 0
                self.laps += 1
            p = self.points[self.index]
        return p
