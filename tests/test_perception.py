from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from lander.cli import main
from lander.config import MissionConfig
from lander.frames import Attitude
from lander.perception.detector import MarkerDetection
from lander.perception.edges import refine_corners
from lander.perception.frame import Perception
from lander.perception.layout import PadLayout, render_pad
from lander.perception.pose_kernels import ippe
from tests.perception_scenes import make_scenes

MISSION = MissionConfig()


@pytest.fixture(scope="module")
def perception() -> Perception:
    return Perception(MISSION)


@pytest.fixture(scope="module")
def scenes(perception: Perception):  # type: ignore[no-untyped-def]
    return make_scenes(
        MISSION, perception, [0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], 12, seed=3
    )


def test_pad_found_and_accurate_from_half_a_metre_to_eight(perception: Perception, scenes) -> None:  # type: ignore[no-untyped-def]
    errors = []
    for s in scenes:
        res = perception.process(s.image, 0.0, s.attitude)
        should_find = any(px >= 15.0 for px in s.visible_marker_px.values())
        if should_find:
            assert res.fix is not None, f"pad not found at {s.distance_m:.1f} m ({s.visible_marker_px})"
        if res.fix is not None:
            errors.append(float(np.linalg.norm(res.fix.offset_ned_m - s.true_offset_ned_m)) / s.distance_m)
    assert len(errors) >= 0.9 * len(scenes)
    assert float(np.median(errors)) <= 0.01
    assert max(errors) <= 0.03


def test_foreign_ids_are_never_reported(perception: Perception) -> None:
    # A board of foreign DICT_4X4_1000 markers at many sizes: every code two bits from one of ours
    # in some rotation (none is one bit away; one bit is corrected), and forty others.
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_1000)
    rng = np.random.default_rng(1)
    two_bits = [33, 371, 467, 501, 528, 612, 639, 660, 772, 781, 782, 929, 951]
    others = [i for i in range(1000) if i not in (55, 168, 227, 946, *two_bits)]
    foreign = [*two_bits, *rng.choice(others, 40, replace=False)]
    assert perception.detector._detector.getDictionary().maxCorrectionBits == 1
    reported = set()
    for size in (12, 16, 20, 30, 60):
        img = np.full((480, 848), 255, np.uint8)
        for k, mid in enumerate(foreign):
            x, y = 10 + (k % 20) * (size + 10), 10 + (k // 20) * (size + 10)
            if x + size < 848 and y + size < 480:
                img[y : y + size, x : x + size] = cv2.aruco.generateImageMarker(dictionary, int(mid), size)
        img = cv2.GaussianBlur(img, (3, 3), 0.8)
        reported |= {m.id for m in perception.detector.detect(img)}
    assert reported <= set(perception.layout.ids)
    assert not reported


def test_single_marker_gives_a_pose(perception: Perception, scenes) -> None:  # type: ignore[no-untyped-def]
    s = next(s for s in scenes if 2.0 <= s.distance_m <= 3.1)
    markers = perception.detector.detect(s.image)
    for m in markers:
        res = perception.from_markers([m], 0.0, s.attitude)
        assert res.fix is not None and res.fix.markers_used == 1
        assert np.linalg.norm(res.fix.offset_ned_m - s.true_offset_ned_m) < 0.03 * s.distance_m


def test_switching_markers_does_not_jump(perception: Perception, scenes) -> None:  # type: ignore[no-untyped-def]
    # The same frame estimated from every subset of its markers: the pad centre must agree.
    steps = []
    for s in scenes:
        if not 1.0 <= s.distance_m <= 3.5:
            continue
        markers = perception.detector.detect(s.image)
        if len(markers) < 3:
            continue
        full = perception.from_markers(markers, 0.0, s.attitude).fix
        assert full is not None
        for drop in markers:
            subset = [m for m in markers if m is not drop]
            part = perception.from_markers(subset, 0.0, s.attitude).fix
            assert part is not None
            steps.append(float(np.linalg.norm(part.offset_ned_m - full.offset_ned_m)) / s.distance_m)
    assert steps, "no frame with three or more markers"
    assert max(steps) < 0.01  # a marker leaving or joining moves the estimate by < 1 % of range


def test_flip_resolved_by_gravity(perception: Perception) -> None:
    # Straight above at 3 m, 40 noisy frames: the pad's normal must always face up in NED.
    scenes = make_scenes(MISSION, perception, [3.0], 40, seed=9, max_tilt_deg=2.0)
    for s in scenes:
        res = perception.process(s.image, 0.0, s.attitude)
        assert res.fix is not None
        rot_ned_cam = s.attitude.rot_ned_frd() @ perception.mount.rot_frd_cam
        normal_ned = rot_ned_cam @ res.fix.rot_cam_pad[:, 2]
        assert normal_ned[2] < -0.97  # within ~14° of straight up, never flipped


def test_covariance_grows_with_range(perception: Perception) -> None:
    near = make_scenes(MISSION, perception, [1.0], 5, seed=4)
    far = make_scenes(MISSION, perception, [6.0], 5, seed=4)

    def mean_std(scs) -> float:  # type: ignore[no-untyped-def]
        stds = []
        for s in scs:
            fix = perception.process(s.image, 0.0, s.attitude).fix
            assert fix is not None
            stds.append(math.sqrt(np.trace(fix.covariance_ned_m2)))
        return float(np.mean(stds))

    assert mean_std(far) > 5 * mean_std(near)


def test_rejects_bad_geometry(perception: Perception) -> None:
    # The corners of marker 946 scrambled: no pose may come out of it
    bad = MarkerDetection(946, np.array([[100.0, 100.0], [300.0, 110.0], [120.0, 300.0], [310.0, 290.0]]))
    res = perception.from_markers([bad], 0.0, Attitude())
    assert res.fix is None and res.rejection is not None
    unknown = MarkerDetection(7, np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]))
    assert perception.from_markers([unknown], 0.0, None).fix is None


def test_rendered_pad_detects_back_at_true_scale() -> None:
    from lander.perception.verify import verify_printed_pad

    layout = PadLayout.from_config(MISSION.pad)
    img = render_pad(layout, 300 / 0.0254)
    report = verify_printed_pad(layout, img)
    assert report.ok, report.lines
    for mid, size in report.sizes_m.items():
        assert size == pytest.approx(layout.side_m[mid], rel=0.005)


def test_pad_pdf_tiled_on_a4_reads_back_through_pdfium(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["pad", "--out", str(tmp_path / "pad.pdf"), "--paper", "a4", "--dpi", "100"]) == 0
    out = capsys.readouterr().out
    assert "on 6 pages (3 rows x 2 columns" in out  # 36 x 49 cm over A4 portrait sheets
    assert out.count("read back: marker") == 4 and "MISMATCH" not in out and "NOT" not in out


def test_pad_print_refuses_a_zero_dpi_and_a_tiled_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["pad", "--out", str(tmp_path / "pad.png"), "--dpi", "0"]) == 2
    err = capsys.readouterr().err
    assert "--dpi must be between 50 and 2400" in err and "Traceback" not in err
    assert main(["pad", "--out", str(tmp_path / "pad.png"), "--paper", "a4", "--dpi", "100"]) == 2
    assert "needs 6 pages at this paper size: write a .pdf" in capsys.readouterr().err


@pytest.mark.parametrize(("blur_px", "inward_px"), [(0.5, 0.6), (0.8, 0.3)])
def test_edge_fit_recovers_corners_from_biased_starts(blur_px: float, inward_px: float) -> None:
    # A 24 px black square on white, anti-aliased exactly (drawn 16× larger, area-averaged), then
    # blurred; the start corners sit inside it, as OpenCV's contour corners do.  The fit is exact
    # only from a centred start (its window cuts the blurred edge otherwise): hence the bias step.
    scale, size = 16, 80
    truth = np.array([[27.3, 21.8], [52.1, 23.4], [50.6, 48.0], [25.7, 46.5]])  # clockwise in the image
    big = np.full((size * scale, size * scale), 230, np.uint8)
    cv2.fillPoly(big, [np.round((truth + 0.5) * scale - 0.5).astype(np.int32)], 25)
    small = cv2.resize(big, (size, size), interpolation=cv2.INTER_AREA)
    grey = cv2.GaussianBlur(small, (0, 0), blur_px)
    out = (truth - truth.mean(axis=0)) / np.linalg.norm(truth - truth.mean(axis=0), axis=1)[:, None]
    start = truth - inward_px * math.sqrt(2.0) * out
    refined = refine_corners(grey, start[None], bits=4, bias_px=0.0)[0][0]
    assert np.abs(start - truth).max() >= inward_px - 1e-9
    assert np.abs(refined - truth).max() < 0.12


def test_our_ippe_gives_opencvs_candidates(perception: Perception, scenes) -> None:  # type: ignore[no-untyped-def]
    # lander's compiled IPPE replaces cv2.solvePnPGeneric(SOLVEPNP_IPPE): same best candidate
    k, dist = perception.pose.camera_matrix, perception.pose.distortion
    compared = 0
    for s in scenes[::3]:
        markers = perception.detector.detect(s.image)
        if not markers:
            continue
        obj = np.concatenate([perception.layout.corners_pad_m[m.id] for m in markers])
        img = np.concatenate([m.corners_px for m in markers])
        _, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, k, dist, flags=cv2.SOLVEPNP_IPPE)
        norm = cv2.undistortPoints(img.reshape(-1, 1, 2), k, dist).reshape(-1, 2)
        ok, rot, t, err_px = ippe(
            np.ascontiguousarray(obj[:, :2]),
            norm,
            k[0, 0],
            k[1, 1],
            0.0,
            0.0,
            0.0,
            np.eye(3),
            False,
            3.0,
            0.3,
        )
        assert ok and err_px < 2.0
        assert np.abs(rot - cv2.Rodrigues(rvecs[0])[0]).max() < 1e-4
        assert np.abs(t - tvecs[0].ravel()).max() < 1e-4 * np.linalg.norm(t)
        compared += 1
    assert compared >= 30


def test_cli_detect_refuses_a_missing_or_undecodable_image(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["detect", str(tmp_path / "missing.png")]) == 2
    assert "no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png")
    assert main(["detect", str(junk)]) == 2
    err = capsys.readouterr().err
    assert "not an image" in err and "Traceback" not in err


def test_cli_detect_scales_the_intrinsics_to_a_resized_image_or_refuses_a_crop(
    scenes,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],  # type: ignore[no-untyped-def]
) -> None:
    scene = next(s for s in scenes if 1.4 <= s.distance_m <= 2.1)
    cv2.imwrite(str(tmp_path / "native.png"), scene.image)
    big = cv2.resize(scene.image, (1280, 720), interpolation=cv2.INTER_CUBIC)
    cv2.imwrite(str(tmp_path / "big.png"), big)
    assert main(["detect", str(tmp_path / "native.png"), "--json"]) == 0
    native = json.loads(capsys.readouterr().out)["pad"]["position_camera_m"]
    assert main(["detect", str(tmp_path / "big.png"), "--json"]) == 0
    out = capsys.readouterr()
    assert "intrinsics scaled by 1.51" in out.err
    resized = json.loads(out.out)["pad"]["position_camera_m"]
    assert resized == pytest.approx(native, rel=0.02, abs=0.01)
    cv2.imwrite(str(tmp_path / "crop.png"), scene.image[:, :600])
    assert main(["detect", str(tmp_path / "crop.png")]) == 2
    assert "a different aspect ratio is a crop" in capsys.readouterr().err
