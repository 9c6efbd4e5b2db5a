"""The calibration's files: OpenCV's YAML (``cv::FileStorage``) and ROS's ``camera_info`` YAML,
both of which ``camera.calibration_file`` loads (``lander.config.load_calibration``)."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np
import yaml

from lander.calibration.board import BoardSpec
from lander.calibration.solve import Calibration


def write_opencv(path: Path, cal: Calibration, spec: BoardSpec) -> None:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("calibration_time", datetime.now(UTC).isoformat(timespec="seconds"))
        fs.write("image_width", cal.size_px[0])
        fs.write("image_height", cal.size_px[1])
        fs.write("board", spec.describe())
        fs.write("camera_matrix", cal.camera_matrix)
        fs.write("distortion_coefficients", cal.distortion.reshape(1, -1))
        fs.write("rms_reprojection_error_px", cal.rms_px)
        fs.write("views", len(cal.per_view_px))
    finally:
        fs.release()


def write_ros(path: Path, cal: Calibration, camera_name: str) -> None:
    k = cal.camera_matrix
    projection = np.hstack([k, np.zeros((3, 1))])
    data = {
        "image_width": cal.size_px[0],
        "image_height": cal.size_px[1],
        "camera_name": camera_name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in k.ravel()]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": [float(v) for v in cal.distortion]},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in projection.ravel()]},
    }
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
