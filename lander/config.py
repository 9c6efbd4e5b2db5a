"""The mission configuration: one pydantic model tree, its YAML loader and its error messages.

Every setting lander reads lives here, with its unit in its name and physically sensible bounds.
Files a mission refers to (a pad file, a camera calibration) are resolved relative to the mission
file and inlined by :func:`load_mission` before validation, so the models themselves do no I/O.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Vec2 = tuple[FiniteFloat, FiniteFloat]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# ---------------------------------------------------------------------------------------------
# Landing pad


class MarkerConfig(_Model):
    """One square ArUco marker on the pad."""

    id: Annotated[int, Field(ge=0, description="the marker's id in the pad's ArUco dictionary")]
    side_m: Annotated[float, Field(gt=0.0, le=5.0, description="black square side length, m")]
    center_xy_m: Vec2 = Field(description="marker centre in the pad frame (x right, y up on the print), m")
    yaw_deg: Annotated[
        float,
        Field(
            ge=-180.0,
            le=180.0,
            description="the marker's rotation in the pad frame, degrees (counter-clockwise on the print)",
        ),
    ] = 0.0


def _thesis_markers() -> list[MarkerConfig]:
    # Castelo 2021, section 4.3 and eq. 4.2 (offsets negated: eq. 4.2 is marker→centre).
    return [
        MarkerConfig(id=55, side_m=0.0599, center_xy_m=(0.06175, -0.06175)),
        MarkerConfig(id=168, side_m=0.0840, center_xy_m=(0.0738, -0.1367)),
        MarkerConfig(id=227, side_m=0.1470, center_xy_m=(-0.0735, -0.1053)),
        MarkerConfig(id=946, side_m=0.2069, center_xy_m=(0.0, 0.10345)),
    ]


ARUCO_DICTIONARIES = (
    "DICT_4X4_50",
    "DICT_4X4_100",
    "DICT_4X4_250",
    "DICT_4X4_1000",
    "DICT_5X5_50",
    "DICT_5X5_100",
    "DICT_5X5_250",
    "DICT_5X5_1000",
    "DICT_6X6_50",
    "DICT_6X6_100",
    "DICT_6X6_250",
    "DICT_6X6_1000",
    "DICT_7X7_50",
    "DICT_7X7_100",
    "DICT_7X7_250",
    "DICT_7X7_1000",
    "DICT_ARUCO_ORIGINAL",
    "DICT_APRILTAG_16h5",
    "DICT_APRILTAG_25h9",
    "DICT_APRILTAG_36h10",
    "DICT_APRILTAG_36h11",
)
_DICT_SIZES = {"50": 50, "100": 100, "250": 250, "1000": 1000, "ORIGINAL": 1024}


class PadConfig(_Model):
    """The marker layout printed on the robot's roof."""

    name: str = Field("thesis", description="a name for the layout, shown in logs and on the print")
    dictionary: str = Field(
        "DICT_4X4_1000",
        description="the ArUco (or AprilTag) dictionary the markers are from, as OpenCV names it",
    )
    markers: list[MarkerConfig] = Field(
        default_factory=_thesis_markers,
        min_length=1,
        description="the markers, each with its id, side and centre in the pad frame",
    )
    print_margin_m: NonNegFloat = Field(0.05, description="white border around the layout when printed, m")

    @field_validator("dictionary")
    @classmethod
    def _known_dictionary(cls, value: str) -> str:
        if value not in ARUCO_DICTIONARIES:
            raise ValueError(f"unknown ArUco dictionary {value!r}; one of: {', '.join(ARUCO_DICTIONARIES)}")
        return value

    @model_validator(mode="after")
    def _layout_is_sane(self) -> PadConfig:
        ids = [m.id for m in self.markers]
        if len(set(ids)) != len(ids):
            raise ValueError(f"marker ids must be unique, got {ids}")
        size = _DICT_SIZES.get(self.dictionary.rsplit("_", 1)[-1])
        for m in self.markers:
            if size is not None and m.id >= size:
                raise ValueError(f"marker id {m.id} does not exist in {self.dictionary} (ids 0..{size - 1})")
        for i, a in enumerate(self.markers):
            for b in self.markers[i + 1 :]:
                gap = math.dist(a.center_xy_m, b.center_xy_m)
                # Circumscribed circles only overlap-check loosely: rotated markers are allowed.
                if gap < (a.side_m + b.side_m) / 2.0 * 0.999 and a.yaw_deg == b.yaw_deg == 0.0:
                    dx = abs(a.center_xy_m[0] - b.center_xy_m[0])
                    dy = abs(a.center_xy_m[1] - b.center_xy_m[1])
                    half = (a.side_m + b.side_m) / 2.0
                    if dx < half * 0.999 and dy < half * 0.999:
                        raise ValueError(f"markers {a.id} and {b.id} overlap")
        return self


# ---------------------------------------------------------------------------------------------
# Camera


class IntrinsicsConfig(_Model):
    """Pinhole intrinsics in pixels plus OpenCV distortion coefficients."""

    width_px: Annotated[int, Field(gt=0, le=20000, description="image width the calibration is for, pixels")]
    height_px: Annotated[
        int, Field(gt=0, le=20000, description="image height the calibration is for, pixels")
    ]
    fx_px: PositiveFloat = Field(description="focal length along the image x axis, pixels")
    fy_px: PositiveFloat = Field(description="focal length along the image y axis, pixels")
    cx_px: FiniteFloat = Field(description="principal point x, pixels from the left edge")
    cy_px: FiniteFloat = Field(description="principal point y, pixels from the top edge")
    distortion: list[FiniteFloat] = Field(default_factory=list, description="k1 k2 p1 p2 [k3 ...] (OpenCV)")

    @field_validator("distortion")
    @classmethod
    def _distortion_length(cls, value: list[float]) -> list[float]:
        if len(value) not in (0, 4, 5, 8, 12, 14):
            raise ValueError(f"OpenCV takes 0, 4, 5, 8, 12 or 14 distortion coefficients, got {len(value)}")
        return value

    def scaled_to(self, width_px: int, height_px: int) -> IntrinsicsConfig:
        """The same camera delivering ``width_px`` × ``height_px`` (a resized stream of the same
        field of view); ValueError when the aspect ratio differs (a crop: not the same camera)."""
        sx, sy = width_px / self.width_px, height_px / self.height_px
        if abs(sx / sy - 1.0) > 0.01:
            raise ValueError(
                f"the image is {width_px}x{height_px} but the calibration is "
                f"{self.width_px}x{self.height_px}: a different aspect ratio is a crop, not a resize; "
                "calibrate at this resolution"
            )
        # pixel centres sit at integer coordinates, so the image's edge at -0.5 stays there
        return self.model_copy(
            update={
                "width_px": width_px,
                "height_px": height_px,
                "fx_px": self.fx_px * sx,
                "fy_px": self.fy_px * sy,
                "cx_px": (self.cx_px + 0.5) * sx - 0.5,
                "cy_px": (self.cy_px + 0.5) * sy - 0.5,
            }
        )

    @model_validator(mode="after")
    def _principal_point_inside(self) -> IntrinsicsConfig:
        if not (0.0 <= self.cx_px <= self.width_px and 0.0 <= self.cy_px <= self.height_px):
            raise ValueError(
                f"principal point ({self.cx_px}, {self.cy_px}) lies outside the "
                f"{self.width_px}x{self.height_px} image"
            )
        return self


def _default_intrinsics() -> IntrinsicsConfig:
    # A RealSense-like colour camera at 848x480 (about 69°x43° field of view), as in the thesis.
    return IntrinsicsConfig(width_px=848, height_px=480, fx_px=615.0, fy_px=615.0, cx_px=424.0, cy_px=240.0)


class MountConfig(_Model):
    """Body→camera extrinsics. Default: the thesis's camera 0.07 m ahead of centre, looking down."""

    position_frd_m: Vec3 = Field(
        (0.07, 0.0, 0.0),
        description="camera position in the body frame (forward, right, down from the vehicle's reported "
        "position), m: measure it on the airframe",
    )
    tilt_rpy_deg: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description="rotation about body axes away from 'straight down, image top to the nose', degrees",
    )

    @field_validator("tilt_rpy_deg")
    @classmethod
    def _bounded(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if any(abs(a) > 180.0 for a in value):
            raise ValueError("each tilt angle must be within ±180°")
        return value


class CameraConfig(_Model):
    """The downward camera: intrinsics (inline, or from ``calibration_file``), mount and source."""

    intrinsics: IntrinsicsConfig = Field(
        default_factory=_default_intrinsics,
        description="pinhole intrinsics and distortion (ignored when calibration_file is given)",
    )
    calibration_file: str | None = Field(
        None, description="OpenCV YAML or ROS camera_info YAML; replaces `intrinsics` when given"
    )
    mount: MountConfig = Field(
        default_factory=MountConfig, description="where the camera sits on the body, and its tilt"
    )
    frame_rate_hz: Annotated[
        float,
        Field(
            gt=0.0,
            le=1000.0,
            description="frame rate asked of the camera (and the simulated camera's rate), Hz",
        ),
    ] = 30.0
    source: str = Field(
        "sim", description="'sim', a device index, /dev/videoN, a video file or a GStreamer pipeline"
    )
    pixel_format: Literal["grey", "mjpeg"] = Field(
        "grey",
        description="mjpeg: ask the camera for MJPEG and keep its JPEG bytes, so recording stores "
        "them instead of encoding every frame again (and replay from frames is exact); the simulated "
        "camera then encodes at sim.camera.mjpeg_quality",
    )


# ---------------------------------------------------------------------------------------------
# Perception, estimation, control, state machine


class PerceptionConfig(_Model):
    adaptive_window_px: Annotated[
        int, Field(ge=3, le=99, description="OpenCV's adaptive-threshold window (odd), pixels")
    ] = 15
    min_marker_perimeter_rate: Annotated[
        float,
        Field(
            gt=0.0,
            lt=1.0,
            description="smallest marker perimeter detected, as a share of the image's larger side (OpenCV's "
            "minMarkerPerimeterRate, dimensionless)",
        ),
    ] = 0.02
    corner_refinement: Literal["none", "subpix", "contour", "edges"] = Field(
        "edges",
        description="`edges`: `contour`, then our edge-profile fit from those corners (most accurate); "
        "`contour`: OpenCV's line fit inside detectMarkers plus `corner_bias_px` (~0.15 ms less per frame)",
    )
    corner_bias_px: Annotated[float, Field(ge=0.0, le=2.0)] = Field(
        0.4,
        description="outward correction of OpenCV's corners (they sit inside the square); "
        "`edges` starts from the corrected corners, pixels",
    )
    max_corrected_bits: Annotated[int, Field(ge=0, le=3)] = Field(
        1,
        description="wrong bits a marker may have and still decode; never more than the pad's codes "
        "keep unambiguous (the thesis pad: 1)",
    )
    polygon_approx_rate: Annotated[float, Field(gt=0.0, le=0.2)] = Field(
        0.05,
        description="contour-to-quad tolerance (OpenCV default 0.03 lost blurred 17-20 px markers at 6-8 m)",
    )
    max_reprojection_error_px: PositiveFloat = Field(
        2.5, description="a pad pose whose RMS reprojection error is above this is rejected, pixels"
    )
    min_pose_marker_px: NonNegFloat = Field(
        13.0, description="markers smaller than this join the PnP only alone, pixels"
    )
    pixel_noise_floor_px: PositiveFloat = Field(
        0.3, description="minimum corner noise assumed in covariance, pixels"
    )
    max_flip_error_ratio: Annotated[float, Field(ge=1.0)] = Field(
        3.0, description="a flip candidate is kept while its error is within this ratio of the best"
    )
    opencv_threads: Annotated[int, Field(ge=1, le=64)] = Field(
        1,
        description="OpenCV's worker threads in `lander fly`; a frame's detection (~0.5 ms at 848x480) is "
        "too short to share: OpenCV's default of one per core cost 16 % more CPU per tick on 2 cores and "
        "raised frame-to-setpoint p95 from 3.8 to 5.1 ms",
    )

    @field_validator("adaptive_window_px")
    @classmethod
    def _odd(cls, value: int) -> int:
        if value % 2 == 0:
            raise ValueError("the adaptive-threshold window must be odd")
        return value


class MotionModel(StrEnum):
    CONSTANT_VELOCITY = "constant_velocity"
    CONSTANT_ACCELERATION = "constant_acceleration"
    SINGER = "singer"
    TURNING = "turning"
    STATIONARY = "stationary"


class VelocityErrorConfig(_Model):
    """The autopilot's velocity error, observed from its velocity against its position or against
    the GNSS receiver's own velocity (estimation/velocity_error.py): taken out of the frame the pad
    lives in and added to every horizontal setpoint, since the autopilot flies its setpoint minus
    that error."""

    enabled: bool = Field(False, description="observe the error and correct for it")
    source: Literal["position", "gnss"] = Field(
        "position",
        description="position: the velocity against the position's rate (any autopilot); gnss: the "
        "velocity against the receiver's velocity in GPS_RAW_INT, low-passed (closer, where the "
        "receiver's velocity is good: PX4 SIH 0.07 m/s white, docs/results.md)",
    )
    gnss_time_constant_s: PositiveFloat = Field(
        0.25, description="gnss: the low-pass on velocity less receiver velocity, s"
    )
    gnss_max_age_s: PositiveFloat = Field(
        1.0, description="gnss: with no receiver velocity newer than this the estimate decays to zero, s"
    )
    natural_frequency_rad_s: PositiveFloat = Field(
        3.0, description="how fast the observer follows the error (its natural frequency), rad/s"
    )
    damping: PositiveFloat = Field(0.7, description="the observer's damping ratio")
    max_mps: PositiveFloat = Field(0.6, description="the error is taken as at most this, m/s")
    reset_jump_m: PositiveFloat = Field(
        1.0, description="a position that jumps more than this off the integral restarts it, m"
    )


class EstimatorConfig(_Model):
    models: list[MotionModel] = Field(
        default_factory=lambda: [MotionModel.SINGER],
        min_length=1,
        description="the interacting multiple model bank (estimation/models.py); one model is a plain "
        "Kalman filter.  [constant_velocity, constant_acceleration, singer] estimates better on the "
        "robot's motion but landed stop-and-go less often in closed loop; [turning] follows a circling "
        "robot closest (hard_circle_3mps flies it) (docs/results.md)",
    )
    model_sojourn_s: PositiveFloat = Field(
        4.0, description="mean time the robot keeps one motion model before switching, seconds"
    )
    cv_accel_std_mps2: PositiveFloat = Field(
        0.15, description="constant-velocity and constant-acceleration models: white acceleration, m/s²"
    )
    stationary_drift_std_mps: PositiveFloat = Field(
        0.02,
        description="stationary model: the pad's horizontal position wanders as a white velocity of "
        "this density (a parked robot rocks a little), m/s",
    )
    ca_jerk_std_mps3: PositiveFloat = Field(
        4.0, description="constant-acceleration model: white jerk (how fast braking starts), m/s³"
    )
    process_accel_std_mps2: PositiveFloat = Field(0.5, description="unmodelled (white) acceleration, m/s²")
    process_jerk_std_mps3: NonNegFloat = Field(
        1.5, description="how fast the pad's acceleration changes, m/s³"
    )
    turning_jerk_std_mps3: NonNegFloat = Field(
        0.3, description="turning model: how fast the pad's turn and its braking change (white jerk), m/s³"
    )
    accel_time_constant_s: PositiveFloat = Field(
        1.5,
        description="the estimated acceleration decays over this time when not observed, s (a robot "
        "that keeps turning: longer, as hard_circle_2mps's 4 s)",
    )
    accel_horizon_s: PositiveFloat | None = Field(
        None,
        description="predicting this long past the last fix, hold the velocity reached and drop the "
        "acceleration (a long chase of a pad out of view), s; null carries the model's acceleration",
    )
    coast_turning_after_s: PositiveFloat | None = Field(
        None,
        description="predicting longer than this past the last fix, the mean drives as a ground robot "
        "does: its speed along the track, its heading turning at the rate its acceleration across the "
        "track says (a linear model flies a circling robot out along a tangent, ever faster), s; null "
        "keeps each model's own prediction",
    )
    max_turn_rate_deg_s: PositiveFloat = Field(
        60.0, description="that prediction turns at most this fast, degrees per second"
    )
    initial_accel_std_mps2: PositiveFloat = Field(
        1.0, description="the pad's acceleration uncertainty when a track starts, m/s²"
    )
    vertical_accel_std_mps2: PositiveFloat = Field(
        0.2, description="white acceleration of the pad's height (a roof hardly moves up or down), m/s²"
    )
    gate_chi2: PositiveFloat = Field(16.27, description="Mahalanobis² gate (3 dof; 16.27 ≈ 99.9 %)")
    reset_after_rejects: Annotated[
        int, Field(ge=1, description="restart the track after this many fixes in a row fail the gate")
    ] = 5
    initial_velocity_std_mps: PositiveFloat = Field(
        3.0, description="the pad's velocity uncertainty when a track starts, m/s"
    )
    measurement_std_floor_m: PositiveFloat = Field(
        0.01, description="smallest position noise assumed for a fix, m (added to perception's covariance)"
    )
    attitude_std_deg: NonNegFloat = Field(
        0.3, description="attitude error at capture, adds range×σ to R, degrees"
    )
    vehicle_position_std_m: NonNegFloat = Field(0.03, description="telemetry position noise, adds to R, m")
    feedforward_full_below_mps: PositiveFloat = Field(
        0.4, description="velocity σ under which feed-forward is full, m/s"
    )
    feedforward_zero_above_mps: PositiveFloat = Field(
        1.5, description="velocity σ over which feed-forward is off, m/s"
    )
    autopilot_velocity_error: VelocityErrorConfig = Field(
        default_factory=VelocityErrorConfig,
        description="the autopilot's own velocity error, observed and corrected for",
    )


class PidConfig(_Model):
    """Per-axis PID on the horizontal position error; output is a velocity (m/s)."""

    kp_per_s: NonNegFloat = Field(1.6, description="velocity per metre of horizontal error, (m/s)/m = 1/s")
    # Only a steady offset low over the pad is integrated (the zone below, and
    # controller.integrate_below_height_m): the autopilot's velocity lag in a turn left 0.2-0.3 m
    # on a 1 m/s circle on PX4 SITL, too far off to commit, hovering until the pad was lost.
    ki_per_s2: NonNegFloat = Field(
        0.6,
        description="integral gain, (m/s) per (m·s) = 1/s²; active only inside integral_zone_m and below "
        "controller.integrate_below_height_m",
    )
    kd: Annotated[
        float, Field(ge=0.0, allow_inf_nan=False, description="dimensionless ((m/s) per (m/s))")
    ] = 0.1
    integral_limit_mps: NonNegFloat = Field(
        1.0, description="the integral term's magnitude is capped here, m/s"
    )
    integral_zone_m: PositiveFloat = Field(
        0.4,
        description="integrate only while the horizontal error is within this (a steady offset "
        "over the pad, e.g. the lag in a turn; never the approach), m",
    )
    integral_frame: Literal["north_east", "pad_path"] = Field(
        "pad_path",
        description="the frame the integral is kept in: pad_path turns it with the pad's heading, so "
        "the lag behind a turning robot it removes turns with it (control/pid.py); north_east is fixed",
    )
    path_frame_min_speed_mps: PositiveFloat = Field(
        0.5, description="the pad's heading turns the integral only above this speed (below, it holds), m/s"
    )
    output_limit_mps: PositiveFloat = Field(
        4.0, description="the PID's velocity output is capped here (before the feed-forward), m/s"
    )


class DelegateConfig(_Model):
    """Delegate mode (``controller.mode: delegate``): the autopilot's own precision landing flies
    the descent, fed with lander's target (docs/delegate.md)."""

    frame: Literal["auto", "local_ned", "body_frd", "angles"] = Field(
        "auto",
        description="how LANDING_TARGET carries the pad: auto picks what the autopilot takes (PX4 "
        "v1.17: local_ned; ArduPilot: body_frd); angles is the irlock form",
    )
    source: Literal["estimate", "fix"] = Field(
        "estimate",
        description="what the target carries: the filter's estimate of the pad now (latency taken out, "
        "noise filtered), or each raw fix placed where the vehicle was at capture",
    )
    hand_over_radius_m: PositiveFloat = Field(
        0.25,
        description="hand over once the pad is this close horizontally on a fresh fix, m: lander "
        "centres first, so the autopilot's approach has little left to do",
    )
    feed_before_hand_over_s: NonNegFloat = Field(
        0.0,
        description="send the targets this long before handing over, while lander still flies, and hand "
        "over only after that much unbroken feeding, s: ArduPilot's AC_PrecLand acts on a target only "
        "2 s after it first sees one (its EKF_INIT_TIME_MS), and a robot at 2 m/s leaves the view "
        "in that time; 0: from the hand-over on",
    )
    hand_over_height_m: PositiveFloat | None = Field(
        None,
        description="descend in offboard first and hand over at or below this height over the pad, m "
        "(null: hand over at the search altitude)",
    )
    lead_s: NonNegFloat = Field(
        0.0,
        description="lead the target by the horizontal velocity the autopilot must fly to stay over "
        "the pad (the pad's estimated velocity plus the autopilot's observed velocity error) times "
        "this, s: a proportional position loop settles that velocity ÷ its gain beside its setpoint "
        "(PX4: 1 / MPC_XY_P); 0: off",
    )
    trim_rate_per_s: NonNegFloat = Field(
        0.0,
        description="add the integral of the pad's measured horizontal offset from the vehicle to the "
        "target at this rate, 1/s: what the lead leaves of a proportional loop's steady offset "
        "(the autopilot's unobserved velocity error ÷ its gain) is trimmed away, as by a PI loop "
        "around the autopilot's; 0: off",
    )
    trim_max_m: PositiveFloat = Field(0.5, description="the trim's bound, horizontal, m")
    offset_gain: Annotated[float, Field(ge=1.0, le=4.0, allow_inf_nan=False)] = Field(
        1.0,
        description="send the pad's horizontal offset from the vehicle times this: the autopilot's "
        "approach to its target (PX4: MPC_XY_TRAJ_P, at most 1/s) then closes it this much faster, the "
        "P of a PI loop around the autopilot's whose I is the trim; 1: the pad where it is",
    )
    velocity_aid: Literal["off", "standing", "always"] = Field(
        "off",
        description="also send the autopilot the vehicle's velocity over the pad as the camera sees it "
        "(the slope of the last fixes' offsets), for its estimator to fuse as external vision (PX4: "
        "ODOMETRY, body FRD, velocity only; needs EKF2_EV_CTRL 4 and EKF2_EV_DELAY, docs/delegate.md): "
        "standing, while the estimator's stationary model judges the pad standing (it must be in "
        "estimator.models); always, on every fix (a pad that never moves: over a moving one it is no "
        "ground velocity). On PX4 SIH it lowered EKF2's velocity error a little and the landings not "
        "at all (docs/results.md)",
    )
    velocity_aid_window_s: Annotated[float, Field(gt=0.05, le=2.0, allow_inf_nan=False)] = Field(
        0.2, description="the fixes the velocity aid's slope is fitted through, s"
    )
    velocity_aid_min_sd_mps: Annotated[float, Field(gt=0.0, le=2.0, allow_inf_nan=False)] = Field(
        0.05, description="the velocity aid's horizontal standard deviation is sent as at least this, m/s"
    )
    velocity_aid_sd_per_height_per_s: NonNegFloat = Field(
        0.05,
        description="and as at least this times the height over the pad, m/s per m: the offsets are "
        "tilted with the autopilot's attitude, whose error moves them by the height times it (PX4 "
        "SIH: 0.02-0.09 m/s RMS below 3 m, 0.25 at 4-6 m)",
    )
    velocity_aid_max_height_m: PositiveFloat = Field(
        2.5, description="no velocity aid from higher over the pad than this, m"
    )
    position_aid: Literal["off", "standing", "always"] = Field(
        "off",
        description="also send the autopilot the vehicle's position over the pad from each accepted "
        "fix, for its estimator to fuse as external vision position (PX4: ODOMETRY, LOCAL_NED, in a "
        "frame pinned where the pad lay at the first aid; needs EKF2_EV_CTRL 1 and EKF2_EV_DELAY, "
        "docs/delegate.md): standing, while the estimator's stationary model judges the pad standing; "
        "always, on every fix (a pad that never moves: over a moving one it would carry the vehicle's "
        "estimate along with the robot)",
    )
    position_aid_min_sd_m: Annotated[float, Field(gt=0.0, le=2.0, allow_inf_nan=False)] = Field(
        0.02, description="the position aid's horizontal standard deviation is sent as at least this, m"
    )
    position_aid_sd_per_height: NonNegFloat = Field(
        0.02,
        description="and as at least this times the height over the pad, m per m: the offsets are "
        "tilted into NED with the autopilot's attitude, whose error moves them by the height times it "
        "(PX4 SIH: about 1 degree, 0.017 m per m)",
    )
    position_aid_max_height_m: PositiveFloat = Field(
        7.0, description="no position aid from higher over the pad than this, m"
    )
    pad_reference_after_s: NonNegFloat | None = Field(
        None,
        description="navigate on the pad: once position aids have gone out this long without a break "
        "while the autopilot lands, stop its estimator's GNSS position fusion (PX4: EKF2_GPS_CTRL bit 0 "
        "cleared; its GNSS velocity and height stay), so its position follows the camera; set back "
        "when the landing ends, is left, or the aids stop while it is still high (docs/delegate.md). "
        "Needs position_aid; null: GNSS keeps the position",
    )
    pad_reference_release_height_m: PositiveFloat = Field(
        1.0,
        description="aids that stop (the pad lost, or no longer standing) above this height over the "
        "pad give the GNSS position back at once; below it the reference is kept to the ground: the "
        "camera loses the pad 0.3-0.5 m up on every landing, and a GNSS reset there would move the "
        "estimate, and the vehicle with it, by the GNSS error just before contact, m",
    )
    autopilot_params: dict[str, float] = Field(
        default_factory=dict,
        description="autopilot parameters lander sets before take-off in delegate mode, and sets back "
        "to what they were when the flight ends (PX4 SITL: MPC_XY_TRAJ_P 1.0 and MPC_JERK_AUTO 8, the "
        "approach its precision landing flies to the target, docs/delegate.md); a name the autopilot "
        "does not have, or a value it refuses, stops the flight on the ground",
    )

    @field_validator("autopilot_params")
    @classmethod
    def _finite_params(cls, value: dict[str, float]) -> dict[str, float]:
        bad = [name for name, v in value.items() if not math.isfinite(v) or not name or len(name) > 16]
        if bad:
            raise ValueError(f"not a finite value for a parameter name of 1-16 characters: {', '.join(bad)}")
        return value


class ControllerConfig(_Model):
    """The landing gates and limits every controller keeps, and the cascade's own terms."""

    mode: Literal["offboard", "delegate"] = Field(
        "offboard",
        description="offboard: lander flies the landing with velocity setpoints; delegate: lander finds "
        "and centres over the pad, then the autopilot's precision landing lands on it, fed with "
        "LANDING_TARGET at the camera rate",
    )
    delegate: DelegateConfig = Field(default_factory=DelegateConfig, description="delegate mode's settings")

    type: Literal["cascade"] = Field(
        "cascade",
        description="which controller flies (control/__init__.py): the PID + feed-forward cascade over "
        "the autopilot's velocity loop",
    )
    horizontal: PidConfig = Field(
        default_factory=PidConfig, description="the PID on the horizontal position error to the pad"
    )
    max_horizontal_speed_mps: Annotated[
        float, Field(gt=0.0, le=30.0, description="horizontal velocity setpoints are capped here, m/s")
    ] = 9.0
    max_setpoint_accel_mps2: Annotated[
        float, Field(gt=0.0, le=30.0, description="a velocity setpoint changes at most this fast, m/s²")
    ] = 6.0
    lead_time_s: NonNegFloat = Field(0.4, description="aim this far ahead of the estimated pad motion, s")
    accel_feedforward_s: NonNegFloat = Field(
        1.2, description="feed the pad's velocity this far ahead (its estimated acceleration × this)"
    )
    uncertain_position_gain: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        0.5,
        description="share of the position term while the pad's velocity is unknown (rises to 1 with "
        "the same confidence as the velocity feed-forward)",
    )
    max_pad_accel_mps2: NonNegFloat = Field(3.0, description="estimated pad acceleration used, at most, m/s²")
    compensate_shortfall: bool = Field(
        True,
        description="add the autopilot's observed velocity shortfall (setpoint sent minus velocity "
        "reported) while following the pad (control/tracking.py)",
    )
    pad_accel_deadband_mps2: NonNegFloat = Field(
        0.3, description="estimated pad acceleration below this is treated as noise (soft dead band), m/s²"
    )
    view_keeping: bool = Field(
        False,
        description="aim ahead of a moving pad by where the lean its speed needs points the body-fixed "
        "camera (control/view.py), above the commit height",
    )
    keep_in_view: bool = Field(
        False,
        description="bound the velocity setpoint while following so that the lean it asks for keeps the "
        "pad inside the camera's footprint (control/view.py)",
    )
    view_margin: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.8, description="share of the footprint's half size the pad may use before the bound acts"
    )
    autopilot_velocity_gain_per_s: PositiveFloat = Field(
        1.8,
        description="the autopilot's velocity loop: acceleration per m/s of error (PX4 MPC_XY_VEL_P_ACC)",
    )
    integrate_below_height_m: NonNegFloat = Field(
        1.5, description="the position PID integrates only below this height over the pad (see its ki), m"
    )
    descent_speed_far_mps: Annotated[
        float,
        Field(
            gt=0.0,
            le=5.0,
            description="down speed while descending at the search altitude, m/s (blends to "
            "descent_speed_near_mps at the commit height; high up the footprint is wide, so the "
            "descent can be quick there: 0.8 -> 1.5 took the thesis missions' median time from "
            "6.6-8.1 to 4.9-6.5 s, docs/results.md)",
        ),
    ] = 1.5
    descent_speed_near_mps: Annotated[
        float, Field(gt=0.0, le=5.0, description="down speed while descending near the commit height, m/s")
    ] = 1.2
    descent_speed_high_mps: Annotated[float, Field(gt=0.0, le=5.0)] = Field(
        1.5, description="descent above the search altitude (after a pursuit climb), m/s"
    )
    standing_probability: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        0.8, description="the stationary model's probability from which the pad counts as standing"
    )
    standing_release_probability: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        0.5,
        description="and below which a standing pad counts as driving again (hysteresis: the "
        "probability wavers by a few tenths while it stands)",
    )
    standing_descent_speed_mps: Annotated[float, Field(gt=0.0, le=5.0)] | None = Field(
        None,
        description="while the pad stands, descend at least this fast, down to the commit height "
        "(max_descent_speed_mps still caps it; a stop lasts seconds: the landing must fit in it), m/s; "
        "null: the usual descent law",
    )
    descent_cone_ratio: Annotated[float, Field(gt=0.0, le=5.0)] = Field(
        0.35, description="horizontal error allowed per metre of height for descending"
    )
    descent_cone_min_m: PositiveFloat = Field(
        0.12, description="the descent cone's radius is never below this, m (low over the pad)"
    )
    commit_height_m: PositiveFloat = Field(0.70, description="thesis gate: height over pad to commit, m")
    commit_radius_m: PositiveFloat = Field(0.10, description="thesis gate: horizontal alignment to commit, m")
    commit_speed_mps: Annotated[float, Field(gt=0.0, le=5.0)] = Field(
        1.2, description="thesis gate: down speed at the commit height, where the final descent starts, m/s"
    )
    contact_speed_mps: Annotated[float, Field(gt=0.0, le=5.0)] = Field(
        0.5,
        description="down speed the final descent slows to for the feet to meet the roof, m/s (at least "
        "fsm.guards.contact_push_min_mps, the push down by which contact is recognised; the commit "
        "speed here gives the thesis's constant-speed descent)",
    )
    final_deceleration_mps2: PositiveFloat = Field(
        3.0,
        description="the final descent slows from the commit speed to the contact speed at this rate, "
        "m/s² (late and quick: every 0.1 s more in the final descent is 0.1 s more for a moving pad "
        "to drift)",
    )
    landing_gear_height_m: NonNegFloat = Field(
        0.10,
        description="height of the vehicle's reported position over its feet, m (measure it on the "
        "airframe): contact happens this high over the pad",
    )
    vertical_response_s: PositiveFloat = Field(
        0.25,
        description="time constant of the autopilot's vertical velocity loop, s (1 / PX4 "
        "MPC_Z_VEL_P_ACC): the final descent's setpoint leads the vehicle by this much",
    )
    pad_radius_m: PositiveFloat = Field(0.10, description="predicted miss allowed at touchdown")
    max_touchdown_speed_mps: PositiveFloat = Field(
        0.35, description="predicted horizontal speed relative to the pad at touchdown allowed to commit, m/s"
    )
    max_climb_speed_mps: Annotated[
        float, Field(gt=0.0, le=10.0, description="up speed setpoints are capped here, m/s")
    ] = 2.0
    max_descent_speed_mps: Annotated[
        float, Field(gt=0.0, le=10.0, description="down speed setpoints are capped here, m/s")
    ] = 2.0
    altitude_kp_per_s: PositiveFloat = Field(
        1.0, description="up/down speed per metre of height error when holding an altitude, 1/s"
    )
    waypoint_kp_per_s: PositiveFloat = Field(
        0.8, description="speed per metre of distance when flying to a waypoint, 1/s"
    )
    yaw_align: bool = Field(
        False, description="turn the vehicle to the pad's yaw while tracking (the thesis does not)"
    )
    yaw_wide_axis_along_path: bool = Field(
        False,
        description="while tracking a moving pad, turn the vehicle so the image's wide axis lies along "
        "the pad's path (where brakes, starts and the lean move it): instead of yaw_align",
    )
    yaw_kp_per_s: PositiveFloat = Field(
        1.0, description="yaw rate per degree of yaw error when aligning, 1/s"
    )
    max_yaw_rate_deg_s: Annotated[
        float, Field(gt=0.0, le=360.0, description="yaw rate setpoints are capped here, degrees per second")
    ] = 45.0

    @model_validator(mode="after")
    def _consistent(self) -> ControllerConfig:
        if self.commit_radius_m > self.pad_radius_m:
            raise ValueError("commit_radius_m must not exceed pad_radius_m")
        if self.contact_speed_mps > self.commit_speed_mps:
            raise ValueError("contact_speed_mps must not exceed commit_speed_mps")
        if self.standing_release_probability > self.standing_probability:
            raise ValueError("standing_release_probability must not exceed standing_probability")
        return self


class AbortAction(StrEnum):
    LAND = "land"
    HOLD = "hold"


class GuardConfig(_Model):
    """Hysteresis and dwell of the state machine's guards (lander/fsm.py, ``Guards``)."""

    aligned_dwell_s: NonNegFloat = Field(
        0.0, description="inside the descent cone this long before descending, seconds"
    )
    misaligned_cone_ratio: Annotated[float, Field(ge=1.0, le=10.0)] = Field(
        1.6, description="stop descending only outside this multiple of the descent cone (hysteresis)"
    )
    misaligned_dwell_s: NonNegFloat = Field(
        0.2, description="outside that widened cone this long before returning to track, seconds"
    )
    lost_after_s: PositiveFloat = Field(
        0.25,
        description="no accepted detection for this long: the pad is lost, seconds (at least "
        "fsm.fresh_fix_max_age_s; between the two the fix is neither fresh nor lost)",
    )
    commit_dwell_s: NonNegFloat = Field(
        0.0, description="commit conditions held this long before committing, seconds"
    )
    go_around_after_s: PositiveFloat = Field(
        1.5, description="below the commit height yet unable to commit this long: go around, seconds"
    )
    lift_off_m: PositiveFloat = Field(
        0.3,
        description="after touchdown, climbing this far above where it touched down means the vehicle "
        "is flying: no disarm, go around (delegate mode: back to the autopilot's landing), m",
    )
    resting_max_sink_mps: PositiveFloat = Field(
        0.15,
        description="on the roof, a position estimate that sinks or climbs slower than this is resting "
        "(a forced disarm may follow); the reported velocity is not used: PX4's EKF2 reads a descent "
        "for seconds after contact, m/s",
    )
    resting_window_s: PositiveFloat = Field(
        1.0, description="that rate is the mean over this trailing window, seconds"
    )
    contact_push_min_mps: PositiveFloat = Field(
        0.4,
        description="first contact counts only while the setpoint pushes down at least this hard, m/s "
        "(controller.contact_speed_mps may not be lower)",
    )
    contact_sink_max_mps: PositiveFloat = Field(
        0.15, description="and the vehicle, so pushed, sinks slower than this, m/s"
    )
    contact_height_max_m: PositiveFloat = Field(
        0.4, description="and is within this height over the pad (its estimate), when known, m"
    )
    contact_confirm_s: NonNegFloat = Field(0.2, description="all three held this long: contact, seconds")
    on_roof_push_mps: NonNegFloat = Field(
        0.3,
        description="on the roof, until disarmed, the setpoint presses down this gently (and follows the "
        "vehicle's own horizontal velocity, so it demands no tilt), m/s",
    )


class SearchPattern(StrEnum):
    NONE = "none"  # hover at the waypoint (the thesis)
    EXPANDING_SQUARE = "expanding_square"
    SPIRAL = "spiral"


class SearchConfig(_Model):
    """How the pad is looked for around the search waypoint (lander/control/search.py)."""

    pattern: SearchPattern = Field(
        SearchPattern.EXPANDING_SQUARE,
        description="the path flown at the search waypoint while no pad is seen",
    )
    track_overlap: Annotated[float, Field(ge=0.0, lt=0.9)] = Field(
        0.3, description="share of the camera's ground footprint that neighbouring tracks overlap"
    )
    speed_mps: Annotated[float, Field(gt=0.0, le=15.0)] = Field(
        2.0, description="speed along the pattern, m/s"
    )
    dwell_at_waypoint_s: NonNegFloat = Field(
        5.0,
        description="look from the search waypoint this long before flying the pattern, seconds (a "
        "robot driving into view is met from there: flying out early costs it time to land)",
    )
    pursuit_climb_mps: NonNegFloat = Field(
        1.0,
        description="while searching along a lost pad's predicted track, climb this fast to widen the "
        "camera's footprint as the prediction's drift grows, m/s",
    )
    pursuit_max_altitude_m: PositiveFloat = Field(
        15.0, description="that climb stops here (and 1 m under the geofence's ceiling), metres"
    )
    pursuit_sweep_period_s: PositiveFloat | None = Field(
        None,
        description="while searching along a lost pad's predicted track, sweep across it with this "
        "period, as far as the velocity's cross-track uncertainty (3σ) since the last fix reaches "
        "beyond the footprint (at most max_radius_m), seconds; while sweeping, the pursuit judges the "
        "velocity by the best this track has had (a glimpse does not end it); null flies the predicted "
        "track itself",
    )
    max_radius_m: PositiveFloat = Field(
        30.0,
        description="the pattern stays this close to the waypoint (and inside the geofence), metres",
    )


class FsmConfig(_Model):
    search_altitude_m: Annotated[
        float, Field(gt=0.5, le=120.0, description="height above home at which the pad is searched for, m")
    ] = 6.0
    search_waypoint_ned_m: Vec2 = Field(
        (0.0, 0.0), description="where the search starts, north and east of home, m"
    )
    waypoint_radius_m: PositiveFloat = Field(
        0.5, description="within this of the search waypoint it counts as reached, m"
    )
    takeoff_tolerance_m: PositiveFloat = Field(
        0.3, description="within this of the search altitude (or a climb's target) it counts as reached, m"
    )
    lost_timeout_s: PositiveFloat = Field(
        2.5, description="predict through a dropout this long, then climb, s"
    )
    search_pursuit_s: NonNegFloat = Field(
        15.0,
        description="after losing a pad whose motion was well known, search along its predicted track "
        "this long before returning to the search waypoint",
    )
    max_retries: Annotated[
        int,
        Field(
            ge=0,
            le=100,
            description="reacquisitions and go-arounds allowed; one more needed ends the landing in an abort",
        ),
    ] = 3
    abort_action: AbortAction = Field(
        AbortAction.LAND,
        description="what the autopilot is told on an abort: land where it is, or hold (loiter)",
    )
    battery_abort_fraction: Annotated[
        float,
        Field(
            ge=0.0,
            le=1.0,
            description="abort when the battery's remaining share falls below this (0-1; 0 never)",
        ),
    ] = 0.15
    geofence_radius_m: PositiveFloat = Field(
        60.0, description="abort when farther than this from home horizontally, m"
    )
    geofence_max_altitude_m: PositiveFloat = Field(
        30.0, description="abort when higher than this above home, m"
    )
    mission_timeout_s: PositiveFloat = Field(
        180.0, description="abort when not landed this long after lander starts commanding, s"
    )
    search_timeout_s: PositiveFloat = Field(
        60.0, description="abort when the pad has not been seen this long in search, s"
    )
    fresh_fix_max_age_s: PositiveFloat = Field(0.25, description="descend only on a detection this recent, s")
    disarm_delay_s: NonNegFloat = Field(
        0.5, description="on the pad this long after touchdown before disarming, s"
    )
    force_disarm_after_s: PositiveFloat | None = Field(
        3.0,
        description="on the pad, normal disarms refused this long while the vehicle presses down yet "
        "does not move vertically: force the disarm (ArduPilot's land detector can stay blocked after "
        "a landing on a moving pad); null never forces",
    )
    disarm_timeout_s: PositiveFloat = Field(
        15.0,
        description="after touchdown, hand over to the autopilot's land if it has not disarmed by then, s",
    )
    go_around_climb_m: PositiveFloat = Field(
        1.0, description="a go-around (below the commit height yet unable to commit) climbs this much, m"
    )
    guards: GuardConfig = Field(
        default_factory=GuardConfig, description="hysteresis and dwell times of the state machine's guards"
    )
    search: SearchConfig = Field(
        default_factory=SearchConfig, description="the search pattern flown at the search waypoint"
    )
    lost_min_height_m: NonNegFloat = Field(
        1.0,
        description="with the pad out of view, hold no lower than this over its last estimate: the "
        "autopilot's altitude can be decimetres off (PX4 SITL: 0.2 m), and one hold sank onto the ground",
    )

    @model_validator(mode="after")
    def _consistent(self) -> FsmConfig:
        if self.guards.lost_after_s < self.fresh_fix_max_age_s:
            raise ValueError("guards.lost_after_s must be at least fresh_fix_max_age_s")
        return self


# ---------------------------------------------------------------------------------------------
# Simulation


class UgvPath(StrEnum):
    STATIONARY = "stationary"
    STRAIGHT = "straight"
    CIRCLE = "circle"
    FIGURE8 = "figure8"
    STOP_AND_GO = "stop_and_go"


class SimUavConfig(_Model):
    start_ned_m: Vec3 = Field(
        (0.0, 0.0, -6.0),
        description="where the simulated vehicle starts: north, east, down from home, m (three numbers; down "
        "is negative above the ground)",
    )
    start_yaw_deg: Annotated[
        float, Field(ge=-180.0, le=180.0, description="its heading at the start, degrees from north")
    ] = 0.0
    mass_kg: PositiveFloat = Field(1.5, description="vehicle mass, kg")
    max_tilt_deg: Annotated[
        float, Field(gt=0.0, le=80.0, description="the simulated attitude loop's tilt limit, degrees")
    ] = 35.0
    max_accel_horizontal_mps2: PositiveFloat = Field(5.0, description="horizontal acceleration limit, m/s²")
    max_accel_up_mps2: PositiveFloat = Field(4.0, description="upward acceleration limit, m/s²")
    max_accel_down_mps2: PositiveFloat = Field(3.0, description="downward acceleration limit, m/s²")
    attitude_time_constant_s: PositiveFloat = Field(
        0.08, description="time constant of the attitude response, s"
    )
    velocity_p_per_s: PositiveFloat = Field(
        1.8, description="horizontal velocity loop: acceleration per m/s of error, 1/s (PX4 MPC_XY_VEL_P_ACC)"
    )  # PX4 MPC_XY_VEL_P_ACC
    # PX4's MPC_XY_VEL_I_ACC is 0.4, but measured on PX4 v1.17 SITL in offboard the vehicle flew
    # 0.2-0.4 m/s short of a 1.3 m/s setpoint for over 10 s: a weak integrator against drag
    # reproduces that (docs/results.md, "the fake against PX4 SITL")
    velocity_i_per_s2: NonNegFloat = Field(
        0.1,
        description="horizontal velocity loop integral gain, 1/s² (weaker than PX4's MPC_XY_VEL_I_ACC 0.4: "
        "it reproduces the shortfall measured on PX4 SITL)",
    )
    velocity_d: NonNegFloat = Field(
        0.2, description="horizontal velocity loop derivative gain, dimensionless (PX4 MPC_XY_VEL_D_ACC)"
    )  # PX4 MPC_XY_VEL_D_ACC
    vertical_p_per_s: PositiveFloat = Field(
        4.0, description="vertical velocity loop: acceleration per m/s of error, 1/s (PX4 MPC_Z_VEL_P_ACC)"
    )  # PX4 MPC_Z_VEL_P_ACC
    vertical_i_per_s2: NonNegFloat = Field(
        2.0, description="vertical velocity loop integral gain, 1/s² (PX4 MPC_Z_VEL_I_ACC)"
    )
    drag_per_s: NonNegFloat = Field(0.5, description="linear drag on airspeed, per second")
    leg_height_m: NonNegFloat = Field(0.10, description="body centre to feet, m")


class SimUgvConfig(_Model):
    start_ned_m: Vec2 = Field(
        (0.0, 0.0), description="where the robot starts: north and east of home, m (two numbers)"
    )
    heading_deg: Annotated[
        float, Field(ge=-360.0, le=360.0, description="the robot's heading at the start, degrees from north")
    ] = 0.0
    speed_mps: Annotated[float, Field(ge=0.0, le=20.0, description="the robot's cruise speed, m/s")] = 0.0
    path: UgvPath = Field(
        UgvPath.STATIONARY,
        description="the robot's path: stationary, straight, circle, figure8 or stop_and_go",
    )
    roof_height_m: NonNegFloat = Field(
        0.28, description="height of the pad (the robot's roof) above the ground, m"
    )
    circle_radius_m: PositiveFloat = Field(
        4.0, description="radius of the circle (and of each figure-eight loop), m"
    )
    stop_go_period_s: PositiveFloat = Field(
        6.0, description="stop-and-go: one cycle, s; the robot drives the first half and stands the second"
    )
    accel_mps2: PositiveFloat = Field(1.5, description="used for stop-and-go speed changes, m/s²")
    start_delay_s: NonNegFloat = Field(0.0, description="the robot stands still this long before driving, s")


class SimWindConfig(_Model):
    mean_ned_mps: Vec3 = Field((0.0, 0.0, 0.0), description="steady wind, north, east, down, m/s")
    gust_mps: NonNegFloat = Field(0.0, description="standard deviation of the gust (Gauss-Markov) speed, m/s")
    gust_time_constant_s: PositiveFloat = Field(2.0, description="correlation time of the gusts, s")


class SimCameraConfig(_Model):
    latency_s: NonNegFloat = Field(0.04, description="capture to detection available, s")
    noise_std: NonNegFloat = Field(3.0, description="pixel noise, grey levels")
    motion_blur: bool = Field(True, description="blur the image by its motion during the exposure")
    exposure_s: Annotated[float, Field(ge=0.0, le=0.1)] = Field(
        0.004, description="motion blur = image speed × exposure"
    )
    ground_texture: bool = Field(True, description="draw a textured ground (false: plain grey)")
    mjpeg_quality: Annotated[int, Field(ge=1, le=100)] = Field(
        80, description="the simulated camera's own JPEG quality, when camera.pixel_format is mjpeg"
    )


class SimTelemetryConfig(_Model):
    rate_hz: Annotated[
        float, Field(gt=0.0, le=1000.0, description="rate of the simulated autopilot's telemetry, Hz")
    ] = 50.0
    position_noise_m: NonNegFloat = Field(0.02, description="white noise on reported position, m")
    velocity_noise_mps: NonNegFloat = Field(0.03, description="white noise on reported velocity, m/s")
    drift_mps: NonNegFloat = Field(0.01, description="random-walk rate of the position drift, m/s")
    attitude_noise_deg: NonNegFloat = Field(0.2, description="white noise on reported attitude, degrees")
    # The estimator's velocity error, which the autopilot's velocity loop tracks against (so the
    # vehicle truly flies setpoint - bias), and the share of it the position estimate takes up until
    # GNSS pulls it back.  Fitted on PX4 v1.17 SITL (SIH, EKF2 told SIH's IMU as lander.sim.sitl
    # boots it), 48 flights' ulogs against the truth: 0.054 m/s std north, 0.154 east (SIH's noisiest
    # accelerometer axis), 0.117 per axis; correlated over 1.2-1.3 s; d(position error)/dt =
    # 0.35-0.49 x velocity error - position error / 1.3-1.6 s.  At EKF2's defaults it had been
    # 0.2 m/s, 2 s, 0.41, 1.8 s (tests/sim_models.py: UNTUNED_EKF).  ArduPilot SITL: 0.05 m/s, 0.02 m.
    velocity_bias_std_mps: NonNegFloat = Field(
        0.12, description="std of the estimator's horizontal velocity error (Gauss-Markov), m/s"
    )
    velocity_bias_time_constant_s: PositiveFloat = Field(1.25, description="its correlation time, s")
    velocity_bias_in_position: Annotated[
        float,
        Field(
            ge=0.0,
            le=1.0,
            description="the share of the velocity error the position estimate integrates (the rest "
            "GNSS holds off), 0..1",
        ),
    ] = 0.42
    position_correction_time_constant_s: PositiveFloat = Field(
        1.45, description="what the position estimate took up is pulled back this fast, s"
    )
    # The GNSS receiver's own velocity (GPS_RAW_INT): on PX4 v1.17 SIH 8 Hz, 0.064-0.074 m/s
    # white against the truth, no lag (docs/results.md)
    gnss_rate_hz: Annotated[float, Field(gt=0.0, le=100.0)] = Field(
        8.0, description="rate of the simulated receiver's velocity fixes, Hz"
    )
    gnss_velocity_noise_mps: NonNegFloat = Field(
        0.07, description="white noise on the receiver's horizontal velocity, m/s"
    )
    # After contact the estimator recovers from the impact: PX4 v1.17 SIH's EKF2, resting on the
    # ground, reported a descent of up to 0.25-0.38 m/s (growing from about 0.1 at contact) while its
    # position sank 0.04-0.11 m/s (9 flights of the 1 m/s SITL test, docs/results.md); its land
    # detector refused the disarm meanwhile.
    contact_velocity_error_growth_mps2: NonNegFloat = Field(
        0.06,
        description="on the ground after a landing: the reported vertical velocity's error (down "
        "positive) grows this fast from contact, m/s²",
    )
    contact_velocity_error_max_mps: NonNegFloat = Field(0.35, description="up to this, m/s")
    contact_position_sink_mps: NonNegFloat = Field(
        0.08, description="and the reported position sinks this fast while the vehicle rests, m/s"
    )


class SimFaultsConfig(_Model):
    frame_drop_prob: Annotated[
        float, Field(ge=0.0, le=1.0, description="chance that a camera frame is lost (0-1)")
    ] = 0.0
    extra_latency_s: NonNegFloat = Field(
        0.0, description="extra delay from capture to the frame's arrival, s"
    )
    camera_freeze_at_s: NonNegFloat | None = Field(
        None, description="the camera delivers no frames from this sim time on, s (null: never)"
    )
    camera_freeze_for_s: NonNegFloat = Field(0.0, description="for this long, s")
    battery_drain_per_s: Annotated[
        float, Field(ge=0.0, le=1.0, description="share of the battery used per second (0-1 per s)")
    ] = 0.0005
    pilot_takeover_at_s: NonNegFloat | None = Field(
        None, description="fake autopilot: a pilot switches to position mode at this sim time"
    )
    link_drop_at_s: NonNegFloat | None = Field(None, description="fake autopilot: MAVLink goes silent here")
    link_drop_for_s: NonNegFloat = Field(0.0, description="MAVLink stays silent this long, s")
    velocity_bias_ned_mps: Vec2 = Field(
        (0.0, 0.0), description="a constant error in the estimated velocity, which the vehicle flies, m/s"
    )
    position_reset_at_s: NonNegFloat | None = Field(
        None, description="the estimator's position jumps here (an EKF reset or lane switch)"
    )
    position_reset_ned_m: Vec3 = Field((0.0, 0.0, 0.0), description="by this much")


class SimAutopilotConfig(_Model):
    """The built-in fake autopilot's PX4-like behaviour (its parameters carry PX4's defaults)."""

    estimator_ready_after_s: NonNegFloat = Field(3.0, description="arming is refused until then, s")
    takeoff_altitude_m: PositiveFloat = Field(2.5, description="PX4 MIS_TAKEOFF_ALT")
    takeoff_speed_mps: PositiveFloat = Field(1.5, description="PX4 MPC_TKO_SPEED, m/s")
    land_speed_mps: PositiveFloat = Field(0.7, description="PX4 MPC_LAND_SPEED, m/s")
    offboard_loss_timeout_s: PositiveFloat = Field(0.5, description="no setpoint this long: leave offboard")
    failsafe_hold_s: NonNegFloat = Field(3.0, description="after offboard loss: hold this long, then land, s")
    disarm_after_land_s: NonNegFloat = Field(2.0, description="PX4 COM_DISARM_LAND, s")
    land_detect_delay_s: NonNegFloat = Field(
        3.75,
        description="first contact to the land detector's 'landed' (PX4 v1.17 SITL: p50 3.75 s, "
        "1.1-14 s over 33 flights; ArduPilot SITL 1.4 s); disarming is refused until then",
    )
    precland_target_timeout_s: PositiveFloat = Field(
        5.0, description="PX4 PLD_BTOUT: precision landing takes a target older than this as lost, s"
    )
    precland_acceptance_radius_m: PositiveFloat = Field(
        0.2, description="PX4 PLD_HACC_RAD: over the target within this, the precision landing descends, m"
    )
    precland_search_altitude_m: PositiveFloat = Field(
        10.0, description="PX4 PLD_SRCH_ALT: a lost target is searched for this high above home, m"
    )
    precland_search_timeout_s: PositiveFloat = Field(
        10.0, description="PX4 PLD_SRCH_TOUT: a search this long without a target falls back to a landing, s"
    )
    precland_max_searches: Annotated[int, Field(ge=0, le=100)] = Field(
        3, description="PX4 PLD_MAX_SRCH: searches before falling back to a landing where it is"
    )
    hold_kp_per_s: PositiveFloat = Field(
        1.0, description="fake autopilot's hold and land: velocity per metre of position error, 1/s"
    )
    precland_kp_per_s: PositiveFloat = Field(
        0.5,
        description="PX4 MPC_XY_TRAJ_P: the fake's precision landing flies to its target at this velocity "
        "per metre, 1/s (PX4 flies it through its auto-mode trajectory generator, whose gain this is; "
        "on PX4 SITL 0.48-0.60 was measured)",
    )
    max_speed_mps: PositiveFloat = Field(12.0, description="PX4 MPC_XY_VEL_MAX, m/s")
    api_port: Annotated[int, Field(ge=1, le=65535)] = Field(
        14540, description="`lander sim-vehicle` sends to 127.0.0.1 on this port, like PX4 SITL's API link"
    )
    origin_lat_lon_alt: Vec3 = Field((47.397742, 8.545594, 488.0), description="home, degrees and metres")


class SimConfig(_Model):
    seed: Annotated[
        int,
        Field(
            ge=0,
            description="random seed of the simulated world (noise, gusts, drops); lander sim --seeds N "
            "counts up from it",
        ),
    ] = 0
    physics_rate_hz: Annotated[
        float, Field(ge=50.0, le=2000.0, description="physics steps per second, Hz")
    ] = 120.0
    timeout_s: PositiveFloat = Field(120.0, description="end a simulated run after this much sim time, s")
    uav: SimUavConfig = Field(default_factory=SimUavConfig, description="the simulated multicopter")
    ugv: SimUgvConfig = Field(
        default_factory=SimUgvConfig, description="the simulated ground robot and its path"
    )
    wind: SimWindConfig = Field(default_factory=SimWindConfig, description="steady wind and gusts")
    camera: SimCameraConfig = Field(
        default_factory=SimCameraConfig, description="the simulated camera's rendering and latency"
    )
    telemetry: SimTelemetryConfig = Field(
        default_factory=SimTelemetryConfig, description="the simulated autopilot's telemetry and its errors"
    )
    faults: SimFaultsConfig = Field(
        default_factory=SimFaultsConfig, description="faults injected into the simulation"
    )
    autopilot: SimAutopilotConfig = Field(
        default_factory=SimAutopilotConfig, description="the built-in fake autopilot's behaviour"
    )
    vehicle: Literal["internal", "external"] = Field(
        "internal",
        description="internal: `lander fly` starts the fake autopilot in-process; external: it flies "
        "the autopilot at connection.url and only the robot and the camera are simulated",
    )
    sitl_boot_params: dict[str, float] = Field(
        default_factory=dict,
        description="with vehicle external: the parameters lander's SITL harness (lander.sim.sitl, "
        "make sitl-test, bench/) boots the autopilot's SITL with, for those only read at boot (PX4: "
        "EKF2_DELAY_MAX, the estimator's fusion horizon); ignored by `lander fly`",
    )
    landed_radius_m: PositiveFloat = Field(
        0.20, description="the judge counts a touchdown as landed within this of the pad's centre, m"
    )
    landed_max_horizontal_speed_mps: PositiveFloat = Field(
        0.5, description="and at most this horizontal speed relative to the pad, m/s"
    )
    landed_max_vertical_speed_mps: PositiveFloat = Field(
        1.5, description="and at most this vertical speed at contact, m/s"
    )


# ---------------------------------------------------------------------------------------------
# Connection, recording, the mission


class ConnectionConfig(_Model):
    url: str = Field(
        "udpin://0.0.0.0:14540",
        description="the autopilot's MAVLink link, as MAVSDK names it: udpin://HOST:PORT, "
        "tcpout://HOST:PORT, "
        "serial:///dev/ttyX:BAUD",
    )
    ready_timeout_s: PositiveFloat = Field(
        60.0, description="wait this long for the autopilot to connect and be ready to arm, s"
    )
    setpoint_rate_hz: Annotated[
        float,
        Field(
            ge=20.0,
            le=200.0,
            description="rate of the control loop and its velocity setpoints, Hz (PX4 needs at least 2, "
            "lander keeps 20 or more)",
        ),
    ] = 30.0
    link_timeout_s: PositiveFloat = Field(1.5, description="no telemetry this long: the link is lost, s")
    link_grace_s: NonNegFloat = Field(
        5.0, description="after a link loss, wait this long for it to return (to command a land), then exit"
    )
    autopilot_takeoff_altitude_m: PositiveFloat = Field(
        2.5, description="take off in the autopilot's own takeoff mode to this height, then offboard"
    )
    telemetry_rate_hz: Annotated[float, Field(gt=0.0, le=200.0)] = Field(
        50.0, description="requested rate of position and attitude (ArduPilot streams nothing unasked), Hz"
    )
    system_id: Annotated[int, Field(ge=1, le=255)] | None = Field(
        None,
        description="fly only the autopilot with this MAVLink system id (default: the first autopilot "
        "heard); on a udpin:// link every other source is ignored with a warning",
    )

    @field_validator("url")
    @classmethod
    def _scheme(cls, value: str) -> str:
        if not value.startswith(
            ("udpin://", "udpout://", "udp://", "tcpin://", "tcpout://", "tcp://", "serial://")
        ):
            raise ValueError(
                "connection url must start with udpin://, udpout://, tcpin://, tcpout:// or serial://"
            )
        return value


class RecordingConfig(_Model):
    enabled: bool = Field(
        True, description="record every flight to MCAP (lander fly --no-record turns it off once)"
    )
    directory: str = Field("runs", description="where recordings go, relative to the working directory")
    jpeg_quality: Annotated[
        int, Field(ge=1, le=100, description="JPEG quality of recorded images (1-100)")
    ] = 80
    frame_every_n: Annotated[int, Field(ge=1)] = Field(1, description="record every Nth frame's image")
    live_image_every_n: Annotated[int, Field(ge=1)] = Field(
        3,
        description="`lander fly --live`: serve every Nth recorded image to Foxglove (3: 10 Hz from a 30 Hz "
        "camera; every image costs the flight's frame-to-setpoint latency on a small computer, "
        "docs/results.md); every other channel is served in full",
    )
    lossless_frames: bool = Field(
        False,
        description="record the camera's own pixels (foxglove.RawImage, uncompressed: 12 MB/s at "
        "848x480 30 fps) instead of JPEG; replay from frames is then exact",
    )


class MissionConfig(_Model):
    """A whole mission: everything `lander` needs to fly (or simulate) one landing."""

    name: str = Field("mission", description="the mission's name, in logs, recordings and summaries")
    connection: ConnectionConfig = Field(
        default_factory=ConnectionConfig, description="the link to the autopilot"
    )
    camera: CameraConfig = Field(default_factory=CameraConfig, description="the downward camera")
    pad: PadConfig = Field(default_factory=PadConfig, description="the marker layout on the robot's roof")
    perception: PerceptionConfig = Field(
        default_factory=PerceptionConfig, description="marker detection and pad pose"
    )
    estimator: EstimatorConfig = Field(
        default_factory=EstimatorConfig, description="the pad's motion estimate"
    )
    controller: ControllerConfig = Field(
        default_factory=ControllerConfig, description="the landing controller, its gates and limits"
    )
    fsm: FsmConfig = Field(
        default_factory=FsmConfig, description="the state machine: search, retries, timeouts, geofence"
    )
    sim: SimConfig | None = Field(
        None,
        description="a simulated world: with it, lander fly flies the built-in fake vehicle (or a SITL), "
        "lander sim the lockstep simulator",
    )
    recording: RecordingConfig = Field(
        default_factory=RecordingConfig, description="what is recorded to MCAP"
    )

    @model_validator(mode="after")
    def _contact_recognisable(self) -> MissionConfig:
        # a final descent slower than the push contact needs would touch down unrecognised
        push = self.fsm.guards.contact_push_min_mps
        if self.controller.contact_speed_mps < push:
            raise ValueError(
                f"controller.contact_speed_mps ({self.controller.contact_speed_mps}) must be at least "
                f"fsm.guards.contact_push_min_mps ({push}): contact is recognised only while pushed down "
                "that hard"
            )
        d = self.controller.delegate
        for aid, mode in (("velocity_aid", d.velocity_aid), ("position_aid", d.position_aid)):
            if mode == "standing" and MotionModel.STATIONARY not in self.estimator.models:
                raise ValueError(
                    f"controller.delegate.{aid} is standing, but estimator.models has no stationary "
                    "model to judge the pad standing: add stationary to it, or use always for a pad "
                    "that never moves"
                )
        if d.pad_reference_after_s is not None and d.position_aid == "off":
            raise ValueError(
                "controller.delegate.pad_reference_after_s needs controller.delegate.position_aid: "
                "without the camera's position the autopilot's estimator would have none once GNSS "
                "position is off"
            )
        return self


# ---------------------------------------------------------------------------------------------
# Loading, with messages a person understands


@dataclass(frozen=True, slots=True)
class ConfigIssue:
    path: str
    line: int | None
    message: str
    file: str

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line is not None else self.file
        return f"{where}: {self.path}: {self.message}" if self.path else f"{where}: {self.message}"


class ConfigError(Exception):
    """A mission (or pad, or calibration) file that cannot be used; carries every problem found."""

    def __init__(self, issues: Sequence[ConfigIssue]) -> None:
        self.issues = list(issues)
        super().__init__("\n".join(str(i) for i in self.issues))


def _node_at(node: yaml.Node | None, loc: Sequence[str | int]) -> yaml.Node | None:
    """The deepest YAML node along ``loc`` (for its line number)."""
    for key in loc:
        if isinstance(node, yaml.MappingNode):
            nxt = next(
                (v for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == str(key)), None
            )
            if nxt is None:
                # an unknown key: point at the key itself
                knode = next(
                    (k for k, _ in node.value if isinstance(k, yaml.ScalarNode) and k.value == str(key)), None
                )
                return knode or node
            node = nxt
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
        else:
            return node
    return node


def _read_yaml(path: Path, what: str) -> tuple[Any, yaml.Node | None]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError([ConfigIssue("", None, f"{what} not found", str(path))]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([ConfigIssue("", None, f"cannot read {what}: {exc}", str(path))]) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError([ConfigIssue("", line, f"not valid YAML: {problem}", str(path))]) from None
    return data, node


def _format_error(err: Any) -> str:
    msg = str(err["msg"])
    kind = err["type"]
    if kind == "extra_forbidden":
        return "unknown key (check the spelling; `lander config schema` lists every key)"
    if kind == "missing":
        return "required key is missing"
    ctx = err.get("ctx") or {}
    if kind == "too_long" and ctx.get("field_type") == "Tuple":
        return f"needs {ctx['max_length']} numbers, got {ctx['actual_length']} ({err['input']!r})"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if "input" in err and kind not in ("model_type", "dict_type"):
        value = err["input"]
        if isinstance(value, str | int | float | bool) or value is None:
            msg += f" (got {value!r})"
    return msg


def _dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _validate(
    model: type[BaseModel], data: Any, node: yaml.Node | None, file: str, prefix: Sequence[str | int] = ()
) -> Any:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        issues = []
        short_lists: dict[tuple[str | int, ...], int] = {}  # a list too short: one issue, not one per item
        for err in exc.errors():
            loc = [p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
            item = loc[-1] if loc else None
            if err["type"] == "missing" and isinstance(item, int) and isinstance(err["input"], list):
                parent = tuple(loc[:-1])
                short_lists[parent] = max(short_lists.get(parent, 0), item + 1)
                continue
            target = _node_at(node, loc)
            line = target.start_mark.line + 1 if target is not None else None
            issues.append(ConfigIssue(_dotted([*prefix, *loc]), line, _format_error(err), file))
        for parent, wanted in short_lists.items():
            given = _node_at(node, list(parent))
            got = _value_at(data, parent)
            line = given.start_mark.line + 1 if given is not None else None
            message = f"needs {wanted} numbers, got {len(got) if isinstance(got, list) else '?'} ({got!r})"
            issues.append(ConfigIssue(_dotted([*prefix, *parent]), line, message, file))
        raise ConfigError(by_line(issues)) from None


def _value_at(data: Any, loc: Sequence[str | int]) -> Any:
    for key in loc:
        if isinstance(data, dict):
            data = data.get(key)
        elif isinstance(data, list) and isinstance(key, int) and key < len(data):
            data = data[key]
        else:
            return None
    return data


def by_line(issues: Sequence[ConfigIssue]) -> list[ConfigIssue]:
    """Issues in file order (those without a line first), so a person reads the file top down."""
    return sorted(issues, key=lambda i: (i.file, i.line or 0, i.path))


def load_pad(path: str | Path) -> PadConfig:
    """Load a pad file (the ``pad:`` section on its own)."""
    p = Path(path)
    data, node = _read_yaml(p, "pad file")
    if not isinstance(data, dict):
        raise ConfigError([ConfigIssue("", 1, "a pad file must be a mapping", str(p))])
    pad: PadConfig = _validate(PadConfig, data, node, str(p))
    return pad


def load_calibration(path: str | Path) -> IntrinsicsConfig:
    """Intrinsics from an OpenCV calibration YAML (``cv::FileStorage``) or a ROS ``camera_info`` YAML."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError([ConfigIssue("", None, "calibration file not found", str(p))])
    text = p.read_text(encoding="utf-8", errors="replace")
    if text.lstrip().startswith("%YAML:1.0") or "!!opencv-matrix" in text:
        return _load_opencv_calibration(p)
    data, _ = _read_yaml(p, "calibration file")
    if not isinstance(data, dict) or "camera_matrix" not in data:
        raise ConfigError([ConfigIssue("", 1, "neither an OpenCV nor a ROS camera_info calibration", str(p))])
    try:
        k = [float(v) for v in data["camera_matrix"]["data"]]
        dist = [float(v) for v in (data.get("distortion_coefficients") or {}).get("data", [])]
        raw = {
            "width_px": int(data["image_width"]),
            "height_px": int(data["image_height"]),
            "fx_px": k[0],
            "fy_px": k[4],
            "cx_px": k[2],
            "cy_px": k[5],
            "distortion": dist,
        }
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ConfigError(
            [ConfigIssue("", None, f"incomplete ROS camera_info calibration: {exc}", str(p))]
        ) from None
    intr: IntrinsicsConfig = _validate(IntrinsicsConfig, raw, None, str(p))
    return intr


def _load_opencv_calibration(p: Path) -> IntrinsicsConfig:
    import cv2  # local: config loading otherwise needs no OpenCV

    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise ConfigError([ConfigIssue("", None, "OpenCV cannot parse this calibration file", str(p))])
        k = fs.getNode("camera_matrix").mat()
        d = fs.getNode("distortion_coefficients").mat()
        w = fs.getNode("image_width").real()
        h = fs.getNode("image_height").real()
    finally:
        fs.release()
    if k is None or k.shape != (3, 3) or not w or not h:
        raise ConfigError(
            [ConfigIssue("", None, "needs camera_matrix (3x3), image_width and image_height", str(p))]
        )
    raw = {
        "width_px": int(w),
        "height_px": int(h),
        "fx_px": float(k[0, 0]),
        "fy_px": float(k[1, 1]),
        "cx_px": float(k[0, 2]),
        "cy_px": float(k[1, 2]),
        "distortion": [] if d is None else [float(v) for v in d.ravel()],
    }
    intr: IntrinsicsConfig = _validate(IntrinsicsConfig, raw, None, str(p))
    return intr


def _line_of(node: yaml.Node | None, loc: Sequence[str | int]) -> int | None:
    target = _node_at(node, loc)
    return target.start_mark.line + 1 if target is not None else None


def load_mission(path: str | Path) -> MissionConfig:
    """Load and validate a mission file; raise :class:`ConfigError` listing every problem."""
    p = Path(path)
    data, node = _read_yaml(p, "mission file")
    return mission_from_data(data, p, node)


def merge_dotted(base: dict[str, object], dotted: dict[str, object]) -> dict[str, object]:
    """``base`` with dotted keys (``sim.ugv.speed_mps``) set, nested dicts copied, not shared."""
    out = dict(base)
    for key, value in dotted.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            child = node.get(part)
            child = dict(child) if isinstance(child, dict) else {}
            node[part] = child
            node = child
        node[parts[-1]] = value
    return out


def read_yaml(path: str | Path, what: str) -> tuple[Any, yaml.Node | None]:
    """A YAML file's data and its node tree (for line numbers); :class:`ConfigError` if unreadable."""
    return _read_yaml(Path(path), what)


def line_of(node: yaml.Node | None, loc: Sequence[str | int]) -> int | None:
    """The line (1-based) of the value at ``loc`` in a node tree from :func:`read_yaml`."""
    return _line_of(node, loc)


def validate_model(model: type[BaseModel], data: Any, node: yaml.Node | None, file: str) -> Any:
    """Validate ``data`` as ``model``; :class:`ConfigError` with each problem's line."""
    return _validate(model, data, node, file)


def mission_from_data(data: Any, path: str | Path, node: yaml.Node | None = None) -> MissionConfig:
    """Validate a mission's data as read from ``path`` (files it names are relative to it)."""
    p = Path(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError([ConfigIssue("", 1, "a mission file must be a mapping of sections", str(p))])
    data = copy.deepcopy(data)
    base = p.parent
    issues: list[ConfigIssue] = []
    pad = data.get("pad")
    if isinstance(pad, str):
        try:
            data["pad"] = load_pad(base / pad).model_dump(mode="json")
        except ConfigError as exc:
            issues += [ConfigIssue("pad", _line_of(node, ["pad"]), str(i), str(p)) for i in exc.issues]
            del data["pad"]  # said once: validating the file's name as a layout would say it again
    camera = data.get("camera")
    if isinstance(camera, dict) and isinstance(camera.get("calibration_file"), str):
        if "intrinsics" in camera:
            issues.append(
                ConfigIssue(
                    "camera",
                    _line_of(node, ["camera", "calibration_file"]),
                    "give either `intrinsics` or `calibration_file`, not both",
                    str(p),
                )
            )
        else:
            try:
                camera["intrinsics"] = load_calibration(base / camera["calibration_file"]).model_dump(
                    mode="json"
                )
            except ConfigError as exc:
                line = _line_of(node, ["camera", "calibration_file"])
                issues += [ConfigIssue("camera.calibration_file", line, str(i), str(p)) for i in exc.issues]
    try:
        mission: MissionConfig = _validate(MissionConfig, data, node, str(p))
    except ConfigError as exc:
        issues += exc.issues
    if issues:
        raise ConfigError(by_line(issues))
    return mission


def mission_schema() -> dict[str, Any]:
    """The mission file's JSON Schema, as files are written: ``pad`` may name a pad file (relative
    to the mission), which loading replaces with its contents."""
    schema = MissionConfig.model_json_schema()
    pad = schema["properties"]["pad"]
    schema["properties"]["pad"] = {
        "anyOf": [{"type": "string", "description": "a pad file (YAML), relative to the mission file"}, pad],
        "description": "the marker layout on the robot's roof: a pad file, or the layout itself",
    }
    return schema
