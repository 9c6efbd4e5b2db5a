"""Rendered test scenes of the thesis pad with known ground truth (shared by tests and bench)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lander.config import MissionConfig
from lander.frames import Attitude
from lander.perception.frame import Perception
from lander.sim.camera import PadRenderer, rot_ned_pad


@dataclass
class Scene:
    image: NDArray[np.uint8]
    attitude: Attitude
    true_offset_ned_m: NDArray[np.float64]
    distance_m: float
    visible_marker_px: dict[int, float]  # fully visible markers and their side in pixels


def make_scenes(
    mission: MissionConfig,
    perception: Perception,
    distances_m: list[float],
    per_distance: int,
    seed: int = 0,
    max_tilt_deg: float = 10.0,
    noise_std: float = 3.0,
    max_blur_px: float = 2.0,
) -> list[Scene]:
    intr = mission.camera.intrinsics
    renderer = PadRenderer(intr, perception.mount, perception.layout, seed=seed, noise_std=noise_std)
    rng = np.random.default_rng(seed)
    scenes = []
    for dist in distances_m:
        for _ in range(per_distance):
            att = Attitude(
                math.radians(rng.uniform(-max_tilt_deg, max_tilt_deg)),
                math.radians(rng.uniform(-max_tilt_deg, max_tilt_deg)),
                rng.uniform(-math.pi, math.pi),
            )
            rot = att.rot_ned_frd()
            pad = np.array([0.0, 0.0, -0.28])
            heading = rng.uniform(-math.pi, math.pi)
            lateral = rng.uniform(-0.25, 0.25, 2) * dist
            uav = (
                pad
                + np.array([lateral[0], lateral[1], -dist])
                - rot @ np.asarray(perception.mount.position_frd_m)
            )
            blur = (rng.uniform(0, max_blur_px), rng.uniform(0, max_blur_px))
            img = renderer.render(uav, rot, pad, heading, rng, blur)
            cam = renderer.camera_pose(uav, rot)
            h = renderer._plane_homography(cam, pad, rot_ned_pad(heading))
            visible = {}
            for mid, corners in perception.layout.corners_pad_m.items():
                p = h @ np.c_[corners[:, :2], np.ones(4)].T
                if np.any(p[2] <= 0):
                    continue
                uv = (p[:2] / p[2]).T
                inside = np.all(
                    (uv[:, 0] >= 2)
                    & (uv[:, 0] <= intr.width_px - 3)
                    & (uv[:, 1] >= 2)
                    & (uv[:, 1] <= intr.height_px - 3)
                )
                if inside:
                    visible[mid] = float(np.mean(np.linalg.norm(uv - np.roll(uv, -1, axis=0), axis=1)))
            scenes.append(Scene(img, att, pad - uav, float(np.linalg.norm(pad - uav)), visible))
    return scenes
