"""The shipped 6-joint arm (models/arm6): every hinge planned, lazily, by HD-I; its start
and goal certified at the default resolution; continuous joints in MuJoCo scenes; and
goals whose unplanned joints the hold pose overrides."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import hdplan
from conftest import HELD_ARM, fresh_contacts
from hdplan.errors import InvalidProblem, SceneError
from hdplan.mujoco.between import check_between
from hdplan.mujoco.cellmode import default_certify_depth
from hdplan.mujoco.scene import Scene
from hdplan.targets import DEFAULT_RESOLUTION, load_target

ARM6 = Path(__file__).resolve().parents[1] / "models" / "arm6" / "scene.xml"
JOINTS6 = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")


def test_arm6_needs_all_six_joints() -> None:
    """Start and goal differ in every joint, and the straight joint-space line collides,
    with all six joints planned and with the first three (the wrist held at the start)."""
    scene = Scene.from_file(ARM6, joints="all")
    assert scene.joint_names == JOINTS6
    assert scene.periodic == (False,) * 6  # +-360 deg is wider than a turn: lines
    start, goal = scene.keyframe("start"), scene.keyframe("goal")
    assert np.all(np.abs(goal - start) > math.radians(5))
    for k in ("home", "start", "goal"):
        assert not scene.in_collision(scene.keyframe(k)), k
    line = np.linspace(start, goal, 200)
    assert scene.in_collision_many(line).any()
    three = Scene.from_file(ARM6)
    line3 = np.linspace(three.keyframe("start"), three.keyframe("goal"), 200)
    assert three.in_collision_many(line3).any()


@pytest.mark.parametrize("joints", [None, "all"], ids=["3 joints", "6 joints"])
def test_start_and_goal_certify_at_the_default_resolution(joints: str | None) -> None:
    """The keyframes' cells at l = 7 (5.6 deg per joint, the elbow 2.8 deg) are certified
    Free at the default refinement depth, with three and with six planning joints (issue
    #24; scripts/find_keyframes.py chose them). The reference: 2,000 seeded
    configurations inside each cell, a quarter of them at its corners, are collision free
    by plain MuJoCo (conftest.fresh_contacts)."""
    target = load_target(ARM6, joints=joints, cells="certified")  # refuses if not
    scene, grid = target.scene, target.grid
    assert scene is not None and grid is not None
    assert target.resolution == DEFAULT_RESOLUTION == 7
    half = grid.cell_size / 2
    ends = grid.centres([target.start, target.goal])
    depth = default_certify_depth(scene.ndim)
    centre, obs = scene.certifier().classify(ends, half, depth=depth)
    assert not centre.any() and not obs.any()
    rng = np.random.default_rng(24)
    for c in ends:
        u = rng.uniform(-1.0, 1.0, size=(2000, scene.ndim))
        u[:500] = np.sign(u[:500])
        assert not fresh_contacts(ARM6, scene.joint_names, c + u * half).any()


@pytest.mark.parametrize("joints", [None, "all"], ids=["3 joints", "6 joints"])
def test_hdi_plans_certified_at_the_default_resolution(joints: str | None) -> None:
    """HD-I plans arm6 in certified cells at l = 7; the motion between the cells and to
    the exact start and goal is clean, by check_between and by plain MuJoCo."""
    target = load_target(ARM6, joints=joints, cells="certified")
    r = hdplan.plan(target.world, target.start, target.goal, planner="hdi", time_limit=300)
    assert r.success, r.status
    found = check_between(target, r)
    assert found.colliding == 0 and found.samples + found.certified_segments > 0
    assert target.scene is not None
    q = np.asarray(target.path_q_rad(r.path))
    t = np.linspace(0.0, 1.0, 17)[:, None, None]
    seg = (q[:-1] * (1 - t) + q[1:] * t).reshape(-1, q.shape[1])
    assert not fresh_contacts(ARM6, target.scene.joint_names, seg).any()


def test_hdi_plans_all_six_joints_lazily() -> None:
    """HD-I at 32^6 reaches the goal; every path cell is collision free (fresh check)."""
    target = load_target(ARM6, resolution=5, joints="all")
    assert target.warnings == ()
    r = hdplan.plan(target.world, target.start, target.goal, planner="hdi", refine=True)
    assert r.success and r.shape == (32,) * 6
    assert r.checks < 32**6 // 1000  # lazy: a sliver of the 10^9 cells
    assert r.P_refined is not None and r.P_refined <= r.P + 1e-9
    fresh = Scene.from_file(ARM6, joints="all")
    for path in (r.path, r.refined_path):
        q = fresh.configs(np.asarray(path), 5)
        assert not fresh.in_collision_many(q).any()


def test_goal_keyframe_with_unplanned_joints_warns() -> None:
    """Planning 3 of 6 joints: the goal keyframe's wrist values are not reached; say which."""
    target = load_target(ARM6, resolution=5)
    assert len(target.warnings) == 1
    w = target.warnings[0]
    assert "'goal'" in w and "wrist_1, wrist_2, wrist_3" in w and "keyframe 'start'" in w


def test_collision_caused_by_the_hold_pose_names_it(tmp_path: Path) -> None:
    path = tmp_path / "held.xml"
    path.write_text(HELD_ARM.format(j1='range="-3 3"'))
    with pytest.raises(InvalidProblem) as e:
        load_target(path, resolution=4, joints=["j1", "j2"])
    msg = str(e.value)
    assert "goal" in msg and "held at keyframe 'start'" in msg
    assert "Keyframe 'goal' itself is collision free" in msg and "j3" in msg
    # Planning the third joint too, the goal is reachable.
    assert load_target(path, resolution=4, joints="all").goal is not None


def test_unlimited_hinge_plans_across_the_seam(tmp_path: Path) -> None:
    """170 deg -> -170 deg on a continuous joint is 20 deg, across the seam; a wall at
    0 deg blocks the way through 0 so that with the joint as a line there is none."""
    path = tmp_path / "turn.xml"
    path.write_text(HELD_ARM.format(j1="").replace('pos="0.7 0 0.5"', 'pos="0.2 0 0.5"'))
    q = {"start": "170, 0", "goal": "-170, 0"}
    circ = load_target(path, resolution=6, joints=["j1", "j2"], **q)
    assert circ.scene is not None and circ.scene.periodic == (True, False)
    r = hdplan.plan(circ.world, circ.start, circ.goal, planner="hdi")
    assert r.success
    assert r.P == pytest.approx(math.radians(20) / circ.scene.cell_size(6)[0], abs=1.01)
    scene = Scene.from_file(path, joints=["j1", "j2"], ranges_rad={"j1": (-math.pi, math.pi)})
    assert scene.periodic == (False, False)
    world = scene.world(6)
    s, g = scene.parse_cell(q["start"], 6), scene.parse_cell(q["goal"], 6, what="goal")
    assert hdplan.plan(world, s, g, planner="hdi").status is hdplan.Status.NO_PATH
    assert hdplan.plan(world, s, g, planner="astar").status is hdplan.Status.NO_PATH


def test_wrap_declares_a_full_turn_continuous(tmp_path: Path) -> None:
    path = tmp_path / "w.xml"
    path.write_text(HELD_ARM.format(j1=f'range="0 {2 * math.pi}"'))
    scene = Scene.from_file(path, joints=["j1", "j2"], wrap=["j1"])
    assert scene.periodic == (True, False)
    # -10 deg is 350 deg on the circle: in range, in the last cells
    assert scene.cell(np.radians([-10.0, 0.0]), 4)[0] == 15
    assert scene.display_deg(np.radians([350.0, 10.0])) == pytest.approx([-10.0, 10.0])
    with pytest.raises(SceneError, match="not one full turn"):
        Scene.from_file(path, joints=["j2", "j3"], wrap=["j2"])


# -- the command line ------------------------------------------------------------------


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    from hdplan.cli import main

    rc = main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_plans_all_joints_with_the_learned_path(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import json

    doc_path = tmp_path / "hdi.json"
    rc, out, err = run_cli(
        capsys, "plan", str(ARM6), "-l", "5", "--joints", "all", "--refine", f"--json={doc_path}"
    )
    assert rc == 0
    assert "joints shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2, wrist_3" in out
    doc = json.loads(doc_path.read_text())
    # nothing on stderr but the between-cells line, there exactly when a segment collides
    warned = [line for line in err.splitlines() if "segments between cells collide" in line]
    assert err.splitlines() == warned and len(warned) <= 1
    assert bool(warned) == (doc["between_cells"]["colliding"] > 0)
    assert doc["P_refined"] <= doc["P"] and doc["refined_path"][0] == doc["start"]
    assert len(doc["refined_path_q_rad"]) == len(doc["refined_path"])


def test_cli_warns_about_unplanned_goal_joints(capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = run_cli(capsys, "plan", str(ARM6), "-l", "5")
    assert rc == 0
    assert err.startswith("hdplan plan: warning: the goal keyframe 'goal' sets joint(s) wrist_1")


def test_cli_show_refined_needs_refine(capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = run_cli(capsys, "plan", str(ARM6), "-l", "5", "--video=x.mp4", "--show",
                         "refined")  # fmt: skip
    assert rc == 2 and "add --refine" in err


def test_cli_scenes_describes_a_file(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run_cli(capsys, "scenes", str(ARM6), "--joints", "shoulder_pan,elbow")
    assert rc == 0
    lines = out.splitlines()
    assert "planning 2 joint(s), the others held at keyframe 'start'" in lines[0]
    pan = next(x for x in lines if x.strip().startswith("shoulder_pan"))
    assert "[-360.0, 360.0] deg" in pan and "planned (axis 1)" in pan
    assert "held" in next(x for x in lines if x.strip().startswith("wrist_2"))
    assert any(x.strip().startswith("goal") and "-36.0, 99.0" in x for x in lines)
    rc, out, _ = run_cli(capsys, "scenes")
    assert rc == 0 and "arm6" in out and "models/arm6/scene.xml" in out


def test_replay_turns_the_short_way_across_the_seam(tmp_path: Path) -> None:
    """A path across the seam of a continuous joint replays as a small turn, not 340 deg."""
    from hdplan.render import scene_trajectory

    path = tmp_path / "turn.xml"
    path.write_text(HELD_ARM.format(j1="").replace('pos="0.7 0 0.5"', 'pos="0.2 0 0.5"'))
    t = load_target(path, resolution=6, joints=["j1", "j2"], start="170, 0", goal="-170, 0")
    r = hdplan.plan(t.world, t.start, t.goal, planner="hdi")
    assert t.scene is not None and r.success
    traj = scene_trajectory(t.scene, r.path, resolution=6, joint_speed=1.0, fps=30.0,
                            q_start_rad=t.q_start_rad, q_goal_rad=t.q_goal_rad)  # fmt: skip
    turned = np.abs(np.diff(traj.q_rad[:, 0])).sum()
    assert turned == pytest.approx(math.radians(20), abs=math.radians(6))


def test_compare_table_shows_p_refined_only_when_asked() -> None:
    from hdplan.sweeps import compare as tables

    occ = np.zeros((12, 12), dtype=bool)
    occ[2:10, 6] = True
    entries = tables.default_entries(2)
    plain = tables.format_text(tables.compare(occ, (6, 1), (6, 11), entries))
    refined = tables.format_text(tables.compare(occ, (6, 1), (6, 11), entries, refine=True))
    assert "P_refined" not in plain
    head = refined.splitlines()[0].split()
    assert head[head.index("P") + 1] == "P_refined"
