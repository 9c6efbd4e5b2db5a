"""The fake PX4's behaviour (the part MAVSDK cannot see locally): stepped on sim time, no wire."""

from __future__ import annotations

from lander.config import MissionConfig, SimConfig, SimUavConfig
from lander.sim.autopilot import FakePx4, Px4Mode, Result


def _px4() -> FakePx4:
    return FakePx4(MissionConfig(sim=SimConfig(uav=SimUavConfig(start_ned_m=(0.0, 0.0, 0.0)))))


def _run(px4: FakePx4, seconds: float, setpoint: tuple[float, float, float] | None = None) -> None:
    dt = 1.0 / px4.sim.physics_rate_hz
    for _ in range(int(round(seconds / dt))):
        if setpoint is not None:
            px4.velocity_setpoint(setpoint, 0.0)
        px4.step(dt)


def test_arming_is_refused_until_the_estimator_is_ready() -> None:
    px4 = _px4()
    assert px4.arm(True) is Result.TEMPORARILY_REJECTED
    _run(px4, px4.cfg.estimator_ready_after_s + 0.1)
    assert px4.arm(True) is Result.ACCEPTED and px4.armed


def test_takeoff_then_offboard_only_with_streaming_setpoints_then_failsafe() -> None:
    px4 = _px4()
    _run(px4, px4.cfg.estimator_ready_after_s + 0.1)
    px4.arm(True)
    assert px4.takeoff() is Result.ACCEPTED and px4.mode is Px4Mode.TAKEOFF
    _run(px4, 6.0)
    assert px4.mode is Px4Mode.HOLD  # takeoff complete
    height = -px4.world.quad.state.position_ned_m[2] - px4.sim.uav.leg_height_m
    assert abs(height - px4.cfg.takeoff_altitude_m) < 0.2
    assert px4.request_mode(Px4Mode.OFFBOARD) is Result.DENIED  # no setpoints yet
    _run(px4, 0.2, (0.0, 0.0, 0.0))
    assert px4.request_mode(Px4Mode.OFFBOARD) is Result.ACCEPTED
    _run(px4, 1.0, (1.0, 0.0, 0.0))
    assert px4.world.quad.state.velocity_ned_mps[0] > 0.5  # it flies the setpoint
    _run(px4, px4.cfg.offboard_loss_timeout_s + 0.05)  # setpoints stop
    assert px4.mode is Px4Mode.HOLD
    _run(px4, px4.cfg.failsafe_hold_s + 0.05)
    assert px4.mode is Px4Mode.LAND
    _run(px4, 8.0)
    assert px4.on_ground
    _run(px4, px4.cfg.disarm_after_land_s + 0.1)
    assert not px4.armed  # auto-disarmed after touchdown, as PX4's COM_DISARM_LAND


def test_disarm_in_the_air_is_refused_and_a_pilot_takes_position_mode() -> None:
    px4 = _px4()
    _run(px4, px4.cfg.estimator_ready_after_s + 0.1)
    px4.arm(True)
    px4.takeoff()
    _run(px4, 3.0)
    assert px4.arm(False) is Result.DENIED and px4.armed
    px4.inject_pilot_takeover()
    assert px4.mode is Px4Mode.POSCTL
    assert px4.mode_changes[-1][2] == "pilot took over"


def test_custom_modes_round_trip() -> None:
    for mode in Px4Mode:
        custom = mode.custom_mode
        main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
        assert Px4Mode.from_main_sub(main, sub) is mode
    assert Px4Mode.from_main_sub(9, 0) is None


def test_parameters_are_set_as_px4_would_take_them() -> None:
    px4 = _px4()
    assert px4.params()["MPC_XY_TRAJ_P"] == 0.5 and px4.params()["MPC_JERK_AUTO"] == 4.0  # PX4's defaults
    assert px4.set_param("MPC_XY_TRAJ_P", 1.0) and px4.cfg.precland_kp_per_s == 1.0  # modelled
    assert px4.set_param("MPC_JERK_AUTO", 8.0) and px4.params()["MPC_JERK_AUTO"] == 8.0  # kept, unmodelled
    assert px4.set_param("PLD_MAX_SRCH", 2.0) and px4.cfg.precland_max_searches == 2  # an integer stays one
    assert not px4.set_param("MPC_NOT_THERE", 1.0)  # no such parameter
    assert not px4.set_param("MPC_XY_TRAJ_P", float("nan")) and px4.cfg.precland_kp_per_s == 1.0
    assert not px4.set_param("MPC_XY_TRAJ_P", -1.0) and px4.cfg.precland_kp_per_s == 1.0
