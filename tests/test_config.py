from __future__ import annotations

import json
from pathlib import Path

import pytest

from lander.cli import main
from lander.config import ConfigError, MissionConfig, load_calibration, load_mission, load_pad

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_shipped_mission_is_valid() -> None:
    missions = sorted((ROOT / "missions").glob("*.yaml"))
    assert len(missions) >= 19
    for path in missions:
        m = load_mission(path)
        # every mission simulates, except those that fly a real vehicle with a real camera
        assert m.sim is not None or m.camera.source != "sim", path.name
        assert [mk.id for mk in m.pad.markers] == [55, 168, 227, 946]


def test_thesis_pad_file_matches_builtin_default() -> None:
    pad = load_pad(ROOT / "missions/pads/thesis.yaml")
    default = MissionConfig().pad
    assert pad.markers == default.markers
    assert pad.dictionary == "DICT_4X4_1000"


def test_unknown_key_reports_path_and_line(tmp_path: Path) -> None:
    p = _write(tmp_path, "name: x\ncontroller:\n  horizontal:\n    kp_per_s: 1.0\n    kq: 3\n")
    with pytest.raises(ConfigError) as exc:
        load_mission(p)
    [issue] = exc.value.issues
    assert issue.path == "controller.horizontal.kq"
    assert issue.line == 5
    assert "unknown key" in issue.message


def test_every_error_is_reported_at_once(tmp_path: Path) -> None:
    text = (
        "camera:\n  intrinsics:\n    width_px: 848\n    height_px: 480\n    fx_px: -615\n"
        "    fy_px: 615\n    cx_px: 424\n    cy_px: 240\nfsm:\n  max_retries: lots\n"
    )
    with pytest.raises(ConfigError) as exc:
        load_mission(_write(tmp_path, text))
    by_path = {i.path: i for i in exc.value.issues}
    assert by_path["camera.intrinsics.fx_px"].line == 5
    assert "greater than 0" in by_path["camera.intrinsics.fx_px"].message
    assert by_path["fsm.max_retries"].line == 10


def test_a_delegate_parameter_that_is_not_a_number_is_refused(tmp_path: Path) -> None:
    text = "controller:\n  delegate:\n    autopilot_params:\n      MPC_XY_TRAJ_P: .nan\n"
    with pytest.raises(ConfigError) as exc:
        load_mission(_write(tmp_path, text))
    [issue] = exc.value.issues
    assert issue.path == "controller.delegate.autopilot_params"
    assert "MPC_XY_TRAJ_P" in issue.message


def test_missing_pad_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as exc:
        load_mission(_write(tmp_path, "pad: nowhere.yaml\n"))
    [issue] = exc.value.issues  # said once (not again as "a valid dictionary" for the file's name)
    assert "pad file not found" in issue.message
    assert issue.line == 1


def test_a_list_of_the_wrong_length_says_how_many_numbers(tmp_path: Path) -> None:
    text = "sim:\n  uav:\n    start_ned_m: [1, 2]\n  ugv:\n    start_ned_m: [1, 2, 3]\n"
    with pytest.raises(ConfigError) as exc:
        load_mission(_write(tmp_path, text))
    assert [(i.path, i.line, i.message) for i in exc.value.issues] == [
        ("sim.uav.start_ned_m", 3, "needs 3 numbers, got 2 ([1, 2])"),
        ("sim.ugv.start_ned_m", 5, "needs 2 numbers, got 3 ([1, 2, 3])"),
    ]


def test_errors_come_in_the_order_of_the_file(tmp_path: Path) -> None:
    text = "sim:\n  ugv: {speed_mps: -3}\nfsm:\n  max_retries: -1\ncamera:\n  frame_rate_hz: 0\nname: 3\n"
    with pytest.raises(ConfigError) as exc:
        load_mission(_write(tmp_path, text))
    assert [i.line for i in exc.value.issues] == [2, 4, 6, 7]


def test_missing_mission_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="mission file not found"):
        load_mission(tmp_path / "none.yaml")
    with pytest.raises(ConfigError, match="not valid YAML") as exc:
        load_mission(_write(tmp_path, "a: [1, 2\nb: 3\n"))
    assert exc.value.issues[0].line is not None


def test_bad_pad_layout_rejected(tmp_path: Path) -> None:
    text = (
        "markers:\n  - {id: 5, side_m: 0.1, center_xy_m: [0, 0]}\n"
        "  - {id: 5, side_m: 0.1, center_xy_m: [1, 0]}\n"
    )
    with pytest.raises(ConfigError, match="unique"):
        load_pad(_write(tmp_path, text, "pad.yaml"))
    text = "dictionary: DICT_4X4_50\nmarkers:\n  - {id: 55, side_m: 0.1, center_xy_m: [0, 0]}\n"
    with pytest.raises(ConfigError, match="does not exist"):
        load_pad(_write(tmp_path, text, "pad.yaml"))


def test_opencv_and_ros_calibration_files(tmp_path: Path) -> None:
    import cv2
    import numpy as np

    path = tmp_path / "cal.yaml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", np.array([[910.0, 0, 640.0], [0, 905.0, 360.0], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[0.1, -0.2, 0.0, 0.0, 0.05]]))
    fs.release()
    intr = load_calibration(path)
    assert (intr.width_px, intr.fx_px, intr.fy_px, intr.cy_px) == (1280, 910.0, 905.0, 360.0)
    assert intr.distortion == pytest.approx([0.1, -0.2, 0.0, 0.0, 0.05])

    ros = tmp_path / "ros.yaml"
    ros.write_text(
        "image_width: 640\nimage_height: 480\ncamera_name: cam\n"
        "camera_matrix: {rows: 3, cols: 3, data: [500, 0, 320, 0, 501, 240, 0, 0, 1]}\n"
        "distortion_model: plumb_bob\n"
        "distortion_coefficients: {rows: 1, cols: 5, data: [0.01, 0.02, 0, 0, 0]}\n"
    )
    intr = load_calibration(ros)
    assert (intr.width_px, intr.fx_px, intr.fy_px) == (640, 500.0, 501.0)
    mission = _write(tmp_path, f"camera:\n  calibration_file: {ros.name}\n")
    assert load_mission(mission).camera.intrinsics.fx_px == 500.0


def test_cli_config_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "check", str(ROOT / "missions/thesis_moving_1mps.yaml")]) == 0
    assert capsys.readouterr().out.strip() == "ok"
    bad = _write(
        tmp_path,
        "camera:\n  intrinsics: {width_px: 10, height_px: 10, fx_px: 'a', fy_px: 1, cx_px: 5, cy_px: 5}\n",
    )
    assert main(["config", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "camera.intrinsics.fx_px" in err and "Traceback" not in err
    assert main(["config", "check", str(tmp_path / "missing.yaml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_cli_schema_lists_sim_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    defs = schema["$defs"]
    assert {"seed", "uav", "ugv", "wind", "faults"} <= set(defs["SimConfig"]["properties"])
    assert {"start_ned_m", "heading_deg", "speed_mps", "path"} <= set(defs["SimUgvConfig"]["properties"])
    assert {"frame_drop_prob", "extra_latency_s"} <= set(defs["SimFaultsConfig"]["properties"])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "the file is empty"),
        ("name: no-world\n", "camera.source: 'sim' needs a `sim:` section"),
        ("camera: {source: recordings/none.mp4}\n", "recordings/none.mp4: no such video file"),
        ("camera: {source: /dev/video97}\n", "no such camera device /dev/video97"),
        (
            "sim:\n  ugv: {path: straight, speed_mps: 8}\n",
            "2: sim.ugv: the simulated robot drives out of the 60 m geofence 7.5 s into the simulation",
        ),
        (
            "fsm: {geofence_radius_m: 20}\nsim:\n  ugv: {start_ned_m: [30, 0]}\n",
            "1: fsm.geofence_radius_m: the simulated robot starts outside the 20 m geofence",
        ),
    ],
)
def test_config_check_refuses_what_cannot_fly(
    text: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = _write(tmp_path, text)
    assert main(["config", "check", str(mission)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    # and `lander fly` refuses it before connecting to anything
    assert main(["fly", "--config", str(mission), "--no-record"]) == 2
    err = capsys.readouterr().err
    assert message in err and "nothing was connected" in err


def test_config_check_refuses_a_video_of_another_size_than_the_calibration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2
    import numpy as np

    video = tmp_path / "cam.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (640, 480))
    writer.write(np.full((480, 640, 3), 128, np.uint8))
    writer.release()
    mission = _write(tmp_path, f"camera: {{source: {video}}}\n")  # the default 848x480 intrinsics
    assert main(["config", "check", str(mission)]) == 2
    assert "has 640x480 frames but camera.intrinsics is for 848x480" in capsys.readouterr().err


def test_the_schema_validates_every_shipped_mission() -> None:
    import jsonschema
    import yaml

    from lander.config import mission_schema

    validator = jsonschema.Draft202012Validator(mission_schema())
    files = sorted((ROOT / "missions").glob("*.yaml"))
    assert len(files) >= 20
    for path in files:
        errors = [
            f"{'/'.join(map(str, e.path))}: {e.message}"
            for e in validator.iter_errors(yaml.safe_load(path.read_text()))
        ]
        assert not errors, (path.name, errors)
    # and it still refuses what the loader refuses
    assert list(validator.iter_errors({"camera": {"frame_rate_hz": -1}}))


# a property named with a unit says the unit in its description too (a person reads the schema)
_UNIT_WORDS = {
    "_m": (" m", "m ", "m,", "m)", "metre", "m:", "m;"),
    "_s": (" s", "second", "s,", "s)"),
    "_mps": ("m/s",),
    "_mps2": ("m/s²",),
    "_mps3": ("m/s³",),
    "_deg": ("degree", "°"),
    "_hz": ("hz",),
    "_px": ("pixel", "px"),
    "_kg": ("kg",),
    "_per_s": ("1/s", "per second", "/s"),
    "_per_s2": ("1/s²", "/s²"),
    "_rad_s": ("rad/s",),
}


def test_every_schema_property_is_described_with_its_unit() -> None:
    from lander.config import mission_schema

    schema = mission_schema()
    undescribed, unitless = [], []
    for owner, node in [("mission", schema), *schema["$defs"].items()]:
        for name, prop in node.get("properties", {}).items():
            text = str(prop.get("description", ""))
            if not text:
                undescribed.append(f"{owner}.{name}")
                continue
            suffix = max((s for s in _UNIT_WORDS if name.endswith(s)), key=len, default=None)
            if suffix and not any(w in text.lower() + " " for w in _UNIT_WORDS[suffix]):
                unitless.append(f"{owner}.{name}: {text}")
    assert not undescribed, undescribed
    assert not unitless, "\n".join(unitless)


def test_a_final_descent_too_slow_for_contact_to_be_recognised_is_refused(tmp_path: Path) -> None:
    """Contact counts only while pushed down at fsm.guards.contact_push_min_mps; a slower final
    descent would touch down unrecognised, so the mission says so before it flies."""
    text = "controller:\n  contact_speed_mps: 0.5\nfsm:\n  guards:\n    contact_push_min_mps: 0.6\n"
    with pytest.raises(ConfigError) as exc:
        load_mission(_write(tmp_path, text))
    [issue] = exc.value.issues
    assert "contact_push_min_mps" in issue.message and "contact_speed_mps" in issue.message
