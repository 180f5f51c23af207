"""The simulated execution (hdplan.motion.trajectory, hdplan.motion.simulate): limits, contact stop,
held joints, the shortcut's cells, the CLI's options and files."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hdplan import cli
from hdplan.motion.simulate import (
    SimStatus,
    check_simulation_output,
    execute,
    load_simulation_npz,
    npz_path_for,
    sim_model,
)
from hdplan.motion.trajectory import segment_cells
from hdplan.targets import SceneTarget, load_target

RNG = np.random.default_rng(27)


def _scene(name: str = "scene", **kw: object) -> SceneTarget:
    t = load_target(name, resolution=4, **kw)  # type: ignore[arg-type]
    assert isinstance(t, SceneTarget)
    return t


def _dense_free(target: SceneTarget, wp: np.ndarray, spacing_deg: float = 0.25) -> bool:
    """Reference: plain MuJoCo collision, one configuration at a time."""
    for a, b in itertools.pairwise(wp):
        n = max(1, math.ceil(np.degrees(np.abs(b - a)).max() / spacing_deg))
        for s in np.linspace(0, 1, n + 1):
            if target.scene.in_collision(a + s * (b - a)):
                return False
    return True


def _free_motion(target: SceneTarget, offsets_deg: list[list[float]]) -> np.ndarray:
    """A pose, then the pose + each offset, the offsets' signs flipped (seeded order)
    until the reference dense check calls the motion free."""
    off = np.radians(np.asarray(offsets_deg))
    flips = [[a, b, c] for a in (1, -1) for b in (1, -1) for c in (1, -1)]
    for q0 in (np.radians([90.0, 0.0, 0.0]), target.q_start_rad):  # open space first
        for signs in RNG.permutation(flips):
            wp = np.vstack([q0, q0 + off * signs])
            if _dense_free(target, wp):
                return wp
    raise AssertionError("no free motion of these offsets from the start")


def _rest_to_rest(d: float, v: float, a: float) -> float:
    """Time-optimal rest-to-rest time over distance d with speed v and acceleration a."""
    return d / v + v / a if d >= v * v / a else 2 * math.sqrt(d / a)


def test_limits_pinned_by_the_recorded_motion() -> None:
    target = _scene()
    # A free two-segment motion from the start (the reference dense check says so).
    wp = _free_motion(target, [[-30.0, 0.0, 0.0], [-30.0, -8.0, 5.0]])
    vmax, amax = 40.0, 90.0
    sim = execute(target, sim_model(target), wp, vmax_deg_s=vmax, amax_deg_s2=amax)
    assert sim.status is SimStatus.SUCCESS, sim.info["message"]
    i = sim.info
    assert i["vmax_deg_s"] == vmax and i["amax_deg_s2"] == amax
    speed = np.degrees(np.abs(sim.qvel)).max()
    assert speed <= vmax * 1.02
    assert speed >= vmax * 0.95  # the 30 deg run is long enough to reach the limit
    # Accelerations from the recorded velocities: the servo's correction after each
    # jump of the reference acceleration adds a few per cent for a step or two.
    acc = np.degrees(np.abs(np.diff(sim.qvel, axis=0))).max() / i["dt"]
    assert acc <= amax * 1.10
    # The timing is the time-optimal rest-to-rest timing of each segment.
    dist = np.degrees(np.abs(np.diff(wp, axis=0)).max(axis=1))
    best = sum(_rest_to_rest(d, vmax, amax) for d in dist)
    assert i["duration_s"] == pytest.approx(best, rel=0.02)
    assert i["max_tracking_error_deg"] <= 1.0
    assert i["final_error_deg"] <= 1.0
    assert i["contacts"] == 0 and i["max_penetration_m"] == 0.0
    assert len(sim.t) == len(sim.qpos) == len(sim.ctrl) == len(sim.force)


def test_a_colliding_path_stops_with_status_contact() -> None:
    target = _scene()
    wp = np.array([target.q_start_rad, target.q_goal_rad])  # straight through the bin wall
    assert not _dense_free(target, wp)
    sim = execute(target, sim_model(target), wp, vmax_deg_s=90.0, amax_deg_s2=180.0)
    assert sim.status is SimStatus.CONTACT
    assert sim.info["contacts"] >= 1 and sim.info["contact_pairs"]
    assert sim.info["max_penetration_m"] > 0
    assert sim.info["stopped_at_s"] < sim.info["duration_s"]
    # The recorded pose at the stop collides (the reference check agrees).
    assert target.scene.in_collision(sim.qpos[-1])


def test_held_joints_stay_at_the_hold_pose() -> None:
    target = _scene("arm6")  # first three joints planned, three held; no actuators
    sm = sim_model(target)
    assert sm.added.all() and len(sm.joint_ids) == 6 and (sm.kp > 0).all()
    wp = _free_motion(target, [[20.0, -10.0, 10.0]])
    sim = execute(target, sm, wp, vmax_deg_s=90.0, amax_deg_s2=180.0)
    assert sim.status is SimStatus.SUCCESS, sim.info["message"]
    held = sm.qpos_ids[sm.planned :]
    err = np.degrees(np.abs(sim.qpos_full[:, held] - target.scene.hold_qpos[held])).max()
    assert err <= 0.5
    assert sim.info["max_hold_error_deg"] == pytest.approx(err, abs=1e-9)
    assert sim.info["max_tracking_error_deg"] <= 1.0
    assert all(s["added"] for s in sim.info["servos"])


def test_segment_cells_match_dense_samples() -> None:
    shape = (8, 8, 8)
    for _ in range(100):
        a, b = RNG.uniform(0, 8, 3), RNG.uniform(0, 8, 3)
        got = {tuple(c) for c in segment_cells(a, b, shape, (False,) * 3).tolist()}
        s = np.linspace(0, 1, 20001)[:, None]
        hit = np.unique(np.floor(a + s * (b - a)).astype(int).clip(0, 7), axis=0)
        ref = {tuple(c) for c in hit.tolist()}
        assert ref <= got  # every cell a sample lies in is found
        # Cells found that no sample hit: slivers shorter than the sample spacing only.
        assert len(got - ref) <= 2


def test_segment_cells_wrap_on_circular_axes() -> None:
    cells = segment_cells(np.array([7.5, 0.5]), np.array([8.5, 0.5]), (8, 8), (True, False))
    assert cells.tolist() == [[7, 0], [0, 0]]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["plan", "scene", "--simulate", "--vmax", "0"], "--vmax must be a number > 0"),
        (["plan", "scene", "--simulate", "--vmax", "nan"], "--vmax must be a number > 0"),
        (["plan", "scene", "--simulate", "--amax", "-5"], "--amax must be a number > 0"),
        (["plan", "scene", "--vmax", "30"], "add --simulate"),
        (["plan", "scene", "--simulate", "--tracking-tol", "0"], "--tracking-tol"),
        (["plan", "arena", "--start", "1,1", "--goal", "2,2", "--simulate"], "MJCF scene"),
    ],
)
def test_bad_simulation_options_exit_2_in_one_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert cli.main([*argv, f"--json={tmp_path / 'r.json'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "r.json").exists()  # refused before any work


def test_never_replaces_a_file_hdplan_did_not_make(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.json"
    foreign = npz_path_for(out)
    foreign.write_bytes(b"mine")
    assert cli.main(["plan", "scene", "-l", "4", "--simulate", f"--json={out}"]) == 2
    assert "refusing to replace" in capsys.readouterr().err
    assert foreign.read_bytes() == b"mine" and not out.exists()
    with pytest.raises(Exception, match="refusing"):
        check_simulation_output(foreign)


def test_plan_simulate_writes_the_record_and_simulate_reruns_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.json"
    code = cli.main(["plan", "scene", "-l", "5", "--simulate", f"--json={out}", "--vmax", "120"])
    assert code in (0, 1)
    doc = json.loads(out.read_text())
    sim = doc["simulation"]
    for key in ("status", "duration_s", "dt", "vmax_deg_s", "amax_deg_s2",
                "max_tracking_error_deg", "rms_tracking_error_deg", "max_force_ratio",
                "contacts", "max_penetration_m"):  # fmt: skip
        assert key in sim
    assert sim["vmax_deg_s"] == 120.0 and sim["trajectory_file"] == "r.sim.npz"
    data = load_simulation_npz(npz_path_for(out))
    m = len(doc["grid"]["joint_names"])
    assert data["qpos"].shape == data["qvel"].shape == data["ctrl"].shape == (len(data["t"]), m)
    np.testing.assert_allclose(np.diff(data["t"]), sim["dt"])
    capsys.readouterr()
    # Rerun on the saved result: the whole motion this time, over its own files.
    code = cli.main(["simulate", str(out), "--show", "motion", "--plot"])
    assert code in (0, 1)
    text = capsys.readouterr().out
    assert "simulation:" in text and (tmp_path / "r_sim.png").is_file()
    assert json.loads(out.read_text())["simulation"]["show"] == "motion"


_LIMITED = """
<mujoco model="two-link with force limits">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <worldbody>
    <body name="l1" pos="0 0 0.5">
      <joint name="j1" axis="0 1 0" range="-2 2" damping="0.5"/>
      <geom name="g1" type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="2"/>
      <body name="l2" pos="0.4 0 0">
        <joint name="j2" axis="0 1 0" range="-2 2" damping="0.5"/>
        <geom name="g2" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="a1" joint="j1" kp="400" kv="20" forcerange="-14 14"/>
    <position name="a2" joint="j2" kp="200" kv="10" forcerange="-5 5"/>
  </actuator>
  <keyframe>
    <key name="start" qpos="-1 0"/>
    <key name="goal" qpos="1 0.5"/>
  </keyframe>
</mujoco>
"""


def test_force_limits_of_the_model_shape_the_timing(tmp_path: Path) -> None:
    """forcerange bounds the torque; TOPP-RA's timing respects it: the recorded actuator
    forces stay within the limits, which a plain kinematic timing would break."""
    path = tmp_path / "limited.xml"
    path.write_text(_LIMITED)
    target = load_target(str(path), resolution=4, joints=["j1", "j2"])
    assert isinstance(target, SceneTarget)
    sm = sim_model(target)
    assert not sm.added.any()
    wp = np.array([target.q_start_rad, target.q_goal_rad])
    sim = execute(target, sm, wp, vmax_deg_s=400.0, amax_deg_s2=2000.0)
    i = sim.info
    assert i["torque_limits_nm"] == [[-14.0, 14.0], [-5.0, 5.0]]
    assert i["torque_limit_sources"] == ["forcerange", "forcerange"]
    assert sim.status is SimStatus.SUCCESS, i["message"]
    assert i["max_force_ratio"] is not None and i["max_force_ratio"] <= 1.0
    assert np.all(np.abs(sim.force) <= np.array([14.0, 5.0]) + 1e-9)
    # The kinematic limits alone would allow a much shorter motion (the torque binds).
    d = math.degrees(float(np.abs(wp[1] - wp[0]).max()))
    assert i["duration_s"] > 1.5 * _rest_to_rest(d, 400.0, 2000.0)


def test_rollout_video_plot_and_viewer_playback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.json"
    assert cli.main(["plan", "scene", "-l", "5", f"--json={out}"]) == 0
    video = tmp_path / "roll.mp4"
    code = cli.main(["simulate", str(out), f"--video={video}", "--width", "64",
                     "--height", "48", "--fps", "5"])  # fmt: skip
    assert code == 0, capsys.readouterr()
    plot = tmp_path / "roll_plot.png"
    assert video.stat().st_size > 0 and plot.stat().st_size > 0
    import imageio.v3 as iio

    frames = iio.imread(video)
    data = load_simulation_npz(npz_path_for(out))
    # Real time: one frame per 1/fps of the record, its end included.
    assert len(frames) == math.floor(data["t"][-1] * 5 + 1e-9) + 1 + (data["t"][-1] * 5 % 1 > 1e-6)
    from hdplan.motion.simulate import playback_from_npz

    pb = playback_from_npz(data, fps=20.0)
    assert pb.duration == pytest.approx(float(data["t"][-1]))
    np.testing.assert_allclose(pb.qpos_at(pb.duration), data["qpos_full"][-1])


def test_compare_gains_the_execution_time_columns(capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["compare", "scene", "-l", "5", "--planners", "astar,hdi", "--simulate"])
    assert code == 0
    text = capsys.readouterr().out
    assert "T_motion_s" in text and "T_path_s" in text
