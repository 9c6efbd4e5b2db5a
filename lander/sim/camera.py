"""A pinhole camera that renders the pad (on the robot's roof) and the ground from a true pose.

Cheap by design, so the simulator outruns real time: the ground is warped at quarter resolution
(it is blurry at these heights anyway) and upscaled; the roof and pad are warped only inside their
bounding box; sensor noise comes from a small bank of pre-drawn noise frames.  Lens distortion is
not rendered (the simulated camera is ideal; its intrinsics carry no distortion).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from lander.camera.base import decode_jpeg_grey
from lander.config import IntrinsicsConfig, MissionConfig, PadConfig
from lander.frames import CameraMount
from lander.perception.layout import PadImage, PadLayout, render_pad
from lander.sim.robot import ROOF_SIZE_M

Vec = NDArray[np.float64]
Mat = NDArray[np.float64]

_GROUND_PX_PER_M = 20.0
_GROUND_HALF_M = 40.0
_GROUND_SCALE = 4  # ground rendered at 1/4 resolution
_NOISE_SHIFT_ROWS = 48
_NOISE_BANK = 8
_SCENERY_SEED = 20211


def rot_ned_pad(heading_rad: float) -> Mat:
    """Pad axes in NED for a robot heading: x = robot right, y = robot forward, z = up."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([[-s, c, 0.0], [c, s, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True, slots=True)
class CameraView:
    """The true state a camera frame is rendered from (copies: safe to hand to another thread)."""

    position_ned_m: Vec
    rot_ned_frd: NDArray[np.float64]
    velocity_ned_mps: Vec
    pad_ned_m: Vec
    pad_heading_rad: float
    robot_velocity_ne_mps: Vec


@dataclass(frozen=True, slots=True)
class CameraPose:
    position_ned_m: Vec
    rot_ned_cam: Mat


@functools.lru_cache(maxsize=4)
def _roof_pyramid(pad_json: str, px_per_m: float, roof_size_m: tuple[float, float]) -> list[PadImage]:
    """A mip pyramid of the roof: warping a big texture down to a few pixels aliases badly."""
    layout = PadLayout.from_config(PadConfig.model_validate_json(pad_json))
    textures = [PadRenderer.roof_texture(layout, px_per_m, roof_size_m)]
    while textures[-1].px_per_m > 100.0:
        t = textures[-1]
        img = np.asarray(cv2.pyrDown(t.image), np.uint8)
        # pyrDown keeps the parent's even pixels (child j is parent 2j): same origin, half scale.
        textures.append(PadImage(img, t.px_per_m / 2.0, t.x_min_m, t.y_max_m))
    return textures


@functools.lru_cache(maxsize=1)
def _ground_texture() -> NDArray[np.uint8]:
    rng = np.random.default_rng(_SCENERY_SEED)
    n = int(2 * _GROUND_HALF_M * _GROUND_PX_PER_M)
    coarse = rng.uniform(60.0, 200.0, (n // 16, n // 16)).astype(np.float32)
    base = cv2.resize(coarse, (n, n), interpolation=cv2.INTER_CUBIC)
    fine = rng.normal(0.0, 18.0, (n, n)).astype(np.float32)
    ground = np.clip(0.7 * base + fine + 30.0, 0, 255).astype(np.uint8)
    return np.asarray(cv2.GaussianBlur(ground, (3, 3), 0), np.uint8)


@functools.lru_cache(maxsize=4)
def _noise_bank(
    width: int, height: int, noise_std: float
) -> list[tuple[NDArray[np.uint8], NDArray[np.uint8]]]:
    rng = np.random.default_rng(_SCENERY_SEED + 1)
    bank = []
    for _ in range(_NOISE_BANK):
        n = rng.normal(0.0, noise_std, (height + _NOISE_SHIFT_ROWS, width))
        bank.append((np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8)))
    return bank


class PadRenderer:
    """Renders grey camera frames of the robot roof, its pad and a textured ground."""

    def __init__(
        self,
        intrinsics: IntrinsicsConfig,
        mount: CameraMount,
        layout: PadLayout,
        seed: int,
        noise_std: float = 3.0,
        ground_texture: bool = True,
        roof_size_m: tuple[float, float] = (0.7, 0.9),
        pad_px_per_m: float = 2000.0,
    ) -> None:
        self.width = intrinsics.width_px
        self.height = intrinsics.height_px
        self.k: Mat = np.array(
            [
                [intrinsics.fx_px, 0.0, intrinsics.cx_px],
                [0.0, intrinsics.fy_px, intrinsics.cy_px],
                [0.0, 0.0, 1.0],
            ]
        )
        self.mount = mount
        # The textures and the noise bank are scenery: built once per process and shared by every
        # run (they cost ~0.2 s, a fifth of a whole simulated landing); the per-frame randomness
        # (which noise, where) still comes from each run's own generator.
        self.textures = _roof_pyramid(layout.config.model_dump_json(), pad_px_per_m, roof_size_m)
        self.ground = _ground_texture() if ground_texture else None
        self.noise = _noise_bank(self.width, self.height, noise_std) if noise_std > 0.0 else []

    @staticmethod
    def roof_texture(layout: PadLayout, px_per_m: float, roof_size_m: tuple[float, float]) -> PadImage:
        pad = render_pad(layout, px_per_m)
        x_min, x_max, y_min, y_max = layout.extent_m()
        cx, cy = (x_min + x_max) / 2.0, (y_min + y_max) / 2.0
        half_w = max(roof_size_m[0], x_max - x_min) / 2.0
        half_h = max(roof_size_m[1], y_max - y_min) / 2.0
        rx_min, ry_max = cx - half_w, cy + half_h
        w = int(math.ceil(2 * half_w * px_per_m))
        h = int(math.ceil(2 * half_h * px_per_m))
        roof = np.full((h, w), 70, np.uint8)  # dark grey roof around the white print
        u0 = int(round((x_min - rx_min) * px_per_m))
        v0 = int(round((ry_max - y_max) * px_per_m))
        ph, pw = pad.image.shape
        roof[v0 : v0 + ph, u0 : u0 + pw] = pad.image[: h - v0, : w - u0]
        return PadImage(roof, px_per_m, rx_min, ry_max)

    @classmethod
    def for_mission(cls, mission: MissionConfig, seed: int) -> PadRenderer:
        """The renderer of a mission's camera, pad and simulated sensor (needs ``mission.sim``)."""
        assert mission.sim is not None
        mount = mission.camera.mount
        return cls(
            mission.camera.intrinsics,
            CameraMount.from_config(mount.position_frd_m, mount.tilt_rpy_deg),
            PadLayout.from_config(mission.pad),
            seed=seed,
            noise_std=mission.sim.camera.noise_std,
            ground_texture=mission.sim.camera.ground_texture,
            roof_size_m=ROOF_SIZE_M,
        )

    def camera_pose(self, uav_position_ned_m: Vec, rot_ned_frd: Mat) -> CameraPose:
        position = uav_position_ned_m + rot_ned_frd @ np.asarray(self.mount.position_frd_m)
        return CameraPose(position, rot_ned_frd @ self.mount.rot_frd_cam)

    def _plane_homography(self, cam: CameraPose, origin_ned: Vec, rot_ned_plane: Mat) -> Mat:
        """Image-from-plane homography for a plane with the given origin and axes (x, y in plane)."""
        rot_cam_plane = cam.rot_ned_cam.T @ rot_ned_plane
        t = cam.rot_ned_cam.T @ (origin_ned - cam.position_ned_m)
        plane: Mat = np.column_stack([rot_cam_plane[:, 0], rot_cam_plane[:, 1], t])
        return self.k @ plane

    def render(
        self,
        uav_position_ned_m: Vec,
        rot_ned_frd: Mat,
        pad_center_ned_m: Vec,
        pad_heading_rad: float,
        rng: np.random.Generator | None = None,
        blur_px: tuple[float, float] = (0.0, 0.0),
    ) -> NDArray[np.uint8]:
        cam = self.camera_pose(uav_position_ned_m, rot_ned_frd)
        frame = self._render_ground(cam)
        self._render_roof(frame, cam, pad_center_ned_m, pad_heading_rad, blur_px)
        if self.noise and rng is not None:
            # Independent bank entries and row shifts for the two halves: a static scene never
            # renders bit-identical twice (a real sensor's noise does not repeat either).
            i, j = rng.integers(len(self.noise), size=2)
            a, b = rng.integers(_NOISE_SHIFT_ROWS, size=2)
            h = self.height
            cv2.add(frame, self.noise[int(i)][0][a : a + h], dst=frame)
            cv2.subtract(frame, self.noise[int(j)][1][b : b + h], dst=frame)
        return frame

    def _render_ground(self, cam: CameraPose) -> NDArray[np.uint8]:
        if self.ground is None or cam.rot_ned_cam[2, 2] <= 0.05:
            return np.full((self.height, self.width), 120, np.uint8)
        # ground plane: origin at the texture's corner, x = north, y = east
        h_img_plane = self._plane_homography(cam, np.array([0.0, 0.0, 0.0]), np.eye(3))
        plane_from_tex = np.array(
            [
                [1.0 / _GROUND_PX_PER_M, 0.0, -_GROUND_HALF_M],
                [0.0, 1.0 / _GROUND_PX_PER_M, -_GROUND_HALF_M],
                [0.0, 0.0, 1.0],
            ]
        )
        # texture rows are north, columns east: swap to (u=east, v=north)
        swap = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        small = np.diag([1.0 / _GROUND_SCALE, 1.0 / _GROUND_SCALE, 1.0])
        warp = small @ h_img_plane @ plane_from_tex @ swap
        size = (self.width // _GROUND_SCALE, self.height // _GROUND_SCALE)
        low = cv2.warpPerspective(
            self.ground, warp, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=120
        )
        return np.asarray(
            cv2.resize(low, (self.width, self.height), interpolation=cv2.INTER_LINEAR), np.uint8
        )

    def _render_roof(
        self,
        frame: NDArray[np.uint8],
        cam: CameraPose,
        pad_center_ned_m: Vec,
        pad_heading_rad: float,
        blur_px: tuple[float, float],
    ) -> None:
        h_img_pad = self._plane_homography(cam, pad_center_ned_m, rot_ned_pad(pad_heading_rad))
        depth_m = float(cam.rot_ned_cam[:, 2] @ (pad_center_ned_m - cam.position_ned_m))
        if depth_m <= 0.0:
            return
        needed_px_per_m = 3.0 * float(self.k[0, 0]) / depth_m
        tex = self.textures[0]
        for candidate in self.textures:
            if candidate.px_per_m >= needed_px_per_m:
                tex = candidate
        h_img_tex = h_img_pad @ np.linalg.inv(tex.pad_to_px())
        th, tw = tex.image.shape
        corners_tex = np.array([[0, 0, 1], [tw, 0, 1], [tw, th, 1], [0, th, 1]], np.float64).T
        proj = h_img_tex @ corners_tex
        if np.any(proj[2] <= 1e-6):
            return  # part of the roof is behind the camera: not visible in a downward view
        uv = proj[:2] / proj[2]
        x0 = max(int(math.floor(uv[0].min())) - 1, 0)
        y0 = max(int(math.floor(uv[1].min())) - 1, 0)
        x1 = min(int(math.ceil(uv[0].max())) + 2, self.width)
        y1 = min(int(math.ceil(uv[1].max())) + 2, self.height)
        if x1 <= x0 or y1 <= y0:
            return
        shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        roi = frame[y0:y1, x0:x1]
        cv2.warpPerspective(
            tex.image,
            shift @ h_img_tex,
            (x1 - x0, y1 - y0),
            dst=roi,
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_TRANSPARENT,
        )
        bx, by = abs(blur_px[0]), abs(blur_px[1])
        if max(bx, by) >= 1.5:
            k = int(min(round(max(bx, by)), 25)) | 1
            ksize = (k, 1) if bx >= by else (1, k)
            roi[:] = cv2.blur(roi, ksize)


def as_delivered(image: NDArray[np.uint8], mission: MissionConfig) -> tuple[NDArray[np.uint8], bytes | None]:
    """A rendered frame as the mission's camera hands it over: as it is, or, for a camera that
    sends MJPEG (``camera.pixel_format``), its JPEG (the camera's own work, done in its hardware)
    and the grey image lander decodes from it (lander's work)."""
    if mission.camera.pixel_format != "mjpeg" or mission.sim is None:
        return image, None
    quality = mission.sim.camera.mjpeg_quality
    ok, buf = cv2.imencode(".jpg", image, [int(cv2.IMWRITE_JPEG_QUALITY), quality])
    data = buf.tobytes()
    decoded = decode_jpeg_grey(data) if ok else None
    if decoded is None:  # cannot happen for a grey uint8 image: then the frame as rendered, no JPEG
        return image, None
    return decoded, data
