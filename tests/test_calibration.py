"""Camera calibration end to end: the board's print read back through PDFium, views rendered
through a known distorted lens calibrated back to that lens, the quality gate, the files and
`lander calibrate` on a video that `lander config check` then accepts."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from lander.calibration.board import BoardSpec, write_board
from lander.calibration.solve import Limits, calibrate, problems
from lander.calibration.views import ViewCollector
from lander.cli import main
from lander.config import load_calibration
from lander.printout import Paper
from tests.calibration_scenes import TRUE_LENS, board_views

SIZE = TRUE_LENS.size_px


@pytest.fixture(scope="module")
def views() -> list[np.ndarray]:
    return board_views(16, seed=3)


def _collect(images: list[np.ndarray]) -> ViewCollector:
    c = ViewCollector(BoardSpec(), SIZE)
    for i, img in enumerate(images):
        c.offer(i, img)
    return c


def test_the_board_pdf_reads_back_to_its_geometry(tmp_path: Path) -> None:
    sheet, check = write_board(BoardSpec(), tmp_path / "board.pdf", 200.0, Paper.A4)
    assert check.ok, check.lines
    assert len(sheet.pages) == 1
    page = sheet.pages[0]
    assert (page.width_m, page.height_m) == pytest.approx((0.297, 0.210), abs=1e-3)  # A4 landscape


def test_a_board_larger_than_the_paper_is_tiled_and_reads_back(tmp_path: Path) -> None:
    big = BoardSpec(squares_x=10, squares_y=7, square_m=0.040, marker_m=0.030)  # 400 x 280 mm
    sheet, check = write_board(big, tmp_path / "big.pdf", 100.0, Paper.LETTER)
    assert len(sheet.pages) == 4 and sheet.grid == (2, 2)
    assert check.ok, check.lines  # the four pages put back together by their geometry


def test_calibration_recovers_the_lens_it_was_rendered_through(views: list[np.ndarray]) -> None:
    collector = _collect(views)
    assert len(collector.views) >= 14
    cal = calibrate(collector)
    k, d = TRUE_LENS.camera_matrix, TRUE_LENS.distortion
    assert cal.rms_px < 0.3
    assert cal.fx_px == pytest.approx(k[0, 0], rel=0.005)
    assert cal.fy_px == pytest.approx(k[1, 1], rel=0.005)
    assert cal.camera_matrix[0, 2] == pytest.approx(k[0, 2], abs=3.0)
    assert cal.camera_matrix[1, 2] == pytest.approx(k[1, 2], abs=3.0)
    assert cal.distortion[0] == pytest.approx(d[0], abs=0.01)  # k1
    assert cal.distortion[1] == pytest.approx(d[1], abs=0.03)  # k2
    assert cal.distortion[2:4] == pytest.approx(d[2:4], abs=0.002)  # p1 p2
    assert problems(cal, Limits()) == []


def test_frames_are_rejected_with_their_reason(views: list[np.ndarray]) -> None:
    c = ViewCollector(BoardSpec(), SIZE)
    assert c.offer(0, views[0]).kept
    assert "too like" in c.offer(1, views[0]).reason
    assert c.offer(2, np.full(views[0].shape, 128, np.uint8)).reason.startswith("no board")
    assert "image is 424x240" in c.offer(3, cv2.resize(views[1], (424, 240))).reason
    assert c.offer(4, views[2]).kept and c.offer(5, views[3]).kept
    streak = np.zeros((5, 5))
    streak[2, :] = 1 / 5  # the board moved 5 px during the exposure
    assert "blurred" in c.offer(6, cv2.filter2D(views[1], -1, streak)).reason
    edge = views[5].copy()
    edge[:, : SIZE[0] * 3 // 4] = 128  # most of the board outside the image
    verdict = c.offer(7, edge)
    assert not verdict.kept and ("corners" in verdict.reason or verdict.reason.startswith("no board"))


def test_a_poor_calibration_is_refused_with_its_reasons(views: list[np.ndarray]) -> None:
    facing = [img for i, img in enumerate(views) if i % 3 == 0]  # the near-frontal views only
    cal = calibrate(_collect(facing))
    reasons = problems(cal, Limits())
    assert any("views used" in r for r in reasons)
    assert any("tilted" in r for r in reasons)


def _video(path: Path, images: list[np.ndarray]) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, SIZE)
    assert writer.isOpened()
    for img in images:
        for _ in range(2):  # each view held for two frames, as a hand would
            writer.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    writer.release()


def test_calibrate_a_video_then_config_check_accepts_the_files(
    views: list[np.ndarray], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _video(tmp_path / "board.avi", views)
    out = tmp_path / "calib"
    code = main(
        [
            "calibrate",
            "camera",
            "--video",
            str(tmp_path / "board.avi"),
            "--out",
            str(out),
            "--every",
            "1",
            "--views",
            "0",
        ]
    )
    text = capsys.readouterr()
    assert code == 0, text.err
    assert "too like" not in text.out  # only kept frames are printed without --verbose
    assert "RMS reprojection error" in text.out
    for name in ("camera.yaml", "camera_info.yaml"):
        intr = load_calibration(out / name)
        assert (intr.width_px, intr.height_px) == SIZE
        assert intr.fx_px == pytest.approx(TRUE_LENS.camera_matrix[0, 0], rel=0.01)
        assert intr.distortion[0] == pytest.approx(TRUE_LENS.distortion[0], abs=0.02)
    mission = tmp_path / "mission.yaml"
    video = tmp_path / "board.avi"  # the camera: the same 848x480 frames the calibration is for
    mission.write_text(
        f"name: calibrated\ncamera:\n  calibration_file: calib/camera_info.yaml\n  source: {video}\n",
        encoding="utf-8",
    )
    assert main(["config", "check", str(mission)]) == 0
    assert capsys.readouterr().out.strip() == "ok"


def test_a_refused_calibration_writes_nothing(
    views: list[np.ndarray], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, img in enumerate(views[:6]):
        cv2.imwrite(str(folder / f"{i:02d}.png"), img)
    code = main(["calibrate", "camera", "--images", str(folder), "--out", str(tmp_path / "calib")])
    err = capsys.readouterr().err
    assert code == 1
    assert "refused: 6 views used, 10 needed" in err and "nothing written" in err
    assert not (tmp_path / "calib").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--video", "missing.avi"], "no such video file"),
        (["--images", "nowhere"], "is not a folder of images"),
        ([], "give --video FILE, --images DIR, or --config MISSION"),
    ],
)
def test_bad_sources_get_a_clear_message(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["calibrate", "camera", *argv, "--out", str(tmp_path / "c")]) == 2
    assert message in capsys.readouterr().err
