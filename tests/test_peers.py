"""OMPL's planners with hdplan's collision check (hdplan.planners.peers), checked against MuJoCo.

Tests that plan need OMPL (the extra ``hdplan[peers]``): they skip without it,
unless HDPLAN_REQUIRE_PEERS is set (CI sets it): then they fail.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from conftest import DEFAULT_SCENE, HELD_ARM, NO_PATH_SCENE, write_mjcf
from hdplan.cli import main
from hdplan.grid import distance
from hdplan.mujoco.scene import Scene
from hdplan.planners import peers
from hdplan.result import Status

RESOLUTION = 7
SKIP_REASON = f"OMPL is not installed (the extra hdplan[peers]): {peers.INSTALL_HINT}"


@pytest.fixture
def ompl() -> None:
    """Skip without OMPL, or fail where HDPLAN_REQUIRE_PEERS asks for it."""
    if os.environ.get("HDPLAN_REQUIRE_PEERS"):
        peers.require_ompl()  # raises MissingExtra: the test fails
    else:
        pytest.importorskip("ompl", reason=SKIP_REASON)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene.from_file(DEFAULT_SCENE)


class FreshMujoco:
    """An independent collision check: a fresh model, a plain kinematics+collision loop."""

    def __init__(self, path: Path, scene: Scene) -> None:
        self.m = mujoco.MjModel.from_xml_path(str(path))
        self.d = mujoco.MjData(self.m)
        mujoco.mj_resetDataKeyframe(self.m, self.d, self.m.key("start").id)
        self.adr = [self.m.joint(n).qposadr[0] for n in scene.joint_names]

    def collides(self, q: np.ndarray) -> bool:
        self.d.qpos[self.adr] = q
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_collision(self.m, self.d)
        return bool(self.d.ncon)


def reference_samples(path: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Each straight motion cut into equal pieces no longer than step on any axis."""
    out = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, math.ceil(float(np.max(np.abs(b - a) / step))))
        out.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(out)


def test_validity_checker_agrees_with_a_fresh_mujoco_and_counts(ompl: None, scene: Scene) -> None:
    ss, checker = peers.simple_setup(scene, scene.keyframe("start"), scene.keyframe("goal"))
    si, space = ss.getSpaceInformation(), ss.getStateSpace()
    ref = FreshMujoco(DEFAULT_SCENE, scene)
    rng = np.random.default_rng(18)
    qs = rng.uniform(scene.ranges[:, 0], scene.ranges[:, 1], size=(300, scene.ndim))
    state = space.allocState()
    answers = []
    for q in qs:
        for i in range(scene.ndim):
            state[i] = float(q[i])
        answers.append(si.isValid(state))
    expected = [not ref.collides(q) for q in qs]
    assert answers == expected
    assert answers == [not scene.in_collision(q) for q in qs]
    assert 30 < sum(answers) < 270  # both kinds of configuration were asked about
    assert checker.calls == len(qs)


def test_path_runs_start_to_goal_and_its_dense_recheck_is_true(ompl: None, scene: Scene) -> None:
    q0, q1 = scene.keyframe("start"), scene.keyframe("goal")
    ref = FreshMujoco(DEFAULT_SCENE, scene)
    step = peers.DENSE_STEP_CELLS * scene.cell_size(RESOLUTION)
    verdicts = []
    for planner, seed in (("rrtconnect", 1), ("rrtconnect", 2), ("bitstar", 1)):
        r = peers.plan_peer(scene, q0, q1, planner=planner, seed=seed, time_limit=0.2)
        assert r.status is Status.SUCCESS, r.summary()
        path = np.array(r.path_rad)
        np.testing.assert_array_equal(path[0], q0)
        np.testing.assert_array_equal(path[-1], q1)
        assert all(not ref.collides(q) for q in path)  # every waypoint is free
        samples = reference_samples(path, step)
        ref_hits = sum(ref.collides(q) for q in samples)
        assert r.dense is not None
        assert r.dense.samples == len(samples)
        assert r.dense.collisions == ref_hits
        assert r.collision_free == (ref_hits == 0)
        verdicts.append(r.collision_free)
        # lengths: joint space and the grid's metric, recomputed here
        assert r.length_rad == pytest.approx(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        assert r.P >= r.length_rad / scene.cell_size(RESOLUTION).max() - 1e-9
    # seed 1's RRTConnect path is free at every dense sample: the re-check can say yes
    assert verdicts[0] is True


def test_dense_check_finds_the_collision_of_a_straight_motion_through_the_obstacle(
    scene: Scene,
) -> None:
    q0, q1 = scene.keyframe("start"), scene.keyframe("goal")
    straight = np.stack([q0, q1])
    ref = FreshMujoco(DEFAULT_SCENE, scene)
    samples = reference_samples(straight, 0.25 * scene.cell_size(RESOLUTION))
    hits = sum(ref.collides(q) for q in samples)
    assert hits > 0  # the shipped problem's straight motion crosses the obstacle
    check = peers.dense_check(scene, straight, RESOLUTION)
    assert (check.samples, check.collisions) == (len(samples), hits)
    assert not check.collision_free


def test_cell_metric_of_a_path_through_cell_centres_is_the_grid_metric(scene: Scene) -> None:
    rng = np.random.default_rng(7)
    cells = [tuple(int(v) for v in rng.integers(0, 128, size=3)) for _ in range(6)]
    q = scene.configs(np.array(cells), RESOLUTION)
    rad, length = peers.path_lengths(scene, q, RESOLUTION)
    expected = sum(distance(a, b) for a, b in itertools.pairwise(cells))
    assert length == pytest.approx(expected, rel=1e-12)
    assert rad == pytest.approx(np.linalg.norm(np.diff(q, axis=0), axis=1).sum(), rel=1e-12)


def test_checks_are_counted_planning_and_simplifying_apart(ompl: None, scene: Scene) -> None:
    calls = 0
    check = scene.in_collision

    def counted(q: np.ndarray) -> bool:
        nonlocal calls
        calls += 1
        return check(q)

    scene.in_collision = counted  # type: ignore[method-assign]
    try:
        q0, q1 = scene.keyframe("start"), scene.keyframe("goal")
        plain = peers.plan_peer(scene, q0, q1, seed=4, simplify=False, time_limit=0.5)
        assert plain.success and plain.checks == calls and plain.checks_simplify == 0
        calls = 0
        simple = peers.plan_peer(scene, q0, q1, seed=4, simplify=True, time_limit=0.5)
        assert simple.success and simple.checks + simple.checks_simplify == calls
    finally:
        del scene.in_collision
    assert simple.checks == plain.checks > 0  # the same seed plans the same
    assert simple.checks_simplify > 0
    assert simple.length_rad < plain.length_rad  # simplifying shortened the path


def test_no_path_scene_is_a_status_within_the_budget(ompl: None) -> None:
    ring = Scene.from_file(NO_PATH_SCENE)
    r = peers.plan_peer(
        ring, ring.keyframe("start"), ring.keyframe("goal"), planner="rrtconnect",
        time_limit=0.2,
    )  # fmt: skip
    assert r.status is Status.TIME_LIMIT
    assert r.path_rad == () and r.P == 0 and r.dense is None and r.collision_free is None
    assert 0.15 < r.plan_time < 2.0
    assert r.checks > 0


def test_colliding_start_is_invalid_start(ompl: None, scene: Scene) -> None:
    rng = np.random.default_rng(3)
    qs = rng.uniform(scene.ranges[:, 0], scene.ranges[:, 1], size=(200, scene.ndim))
    bad = next(q for q in qs if scene.in_collision(q))
    r = peers.plan_peer(scene, bad, scene.keyframe("goal"), time_limit=0.2)
    assert r.status is Status.INVALID_START and r.path_rad == ()


def test_seeded_runs_reproduce(ompl: None, scene: Scene) -> None:
    q0, q1 = scene.keyframe("start"), scene.keyframe("goal")
    a = peers.plan_peer(scene, q0, q1, seed=5, time_limit=0.5)
    b = peers.plan_peer(scene, q0, q1, seed=5, time_limit=0.5)
    c = peers.plan_peer(scene, q0, q1, seed=6, time_limit=0.5)
    assert a.path_rad == b.path_rad and (a.checks, a.checks_simplify) == (
        b.checks,
        b.checks_simplify,
    )
    assert a.path_rad != c.path_rad


def test_bad_options_are_clear_errors(scene: Scene) -> None:
    from hdplan.errors import InvalidOption, UnknownName

    q0, q1 = scene.keyframe("start"), scene.keyframe("goal")
    with pytest.raises(UnknownName, match="rrtconnect"):
        peers.plan_peer(scene, q0, q1, planner="rrt*")
    with pytest.raises(InvalidOption, match="seed"):
        peers.plan_peer(scene, q0, q1, seed=0)
    with pytest.raises(InvalidOption, match="time_limit"):
        peers.plan_peer(scene, q0, q1, time_limit=float("nan"))


def test_missing_ompl_names_the_extra(monkeypatch: pytest.MonkeyPatch, scene: Scene) -> None:
    monkeypatch.setitem(sys.modules, "ompl.base", None)  # import ompl.base raises ImportError
    assert not peers.have_ompl()
    with pytest.raises(peers.MissingExtra, match=r'pip install -e "\.\[peers\]"'):
        peers.plan_peer(scene, scene.keyframe("start"), scene.keyframe("goal"))


def test_cli_compare_prints_peer_rows_beside_hdplans(
    ompl: None, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_json = tmp_path / "t.json"
    rc = main(["compare", "scene", "--planners", "hdi", "--peers", "--peer-planners",
               "rrtconnect", "--peer-time", "0.5", "--json", str(out_json)])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0, text
    lines = text.splitlines()
    assert "P_rad" in lines[1] and "dense_ok" in lines[1]
    assert lines[3].startswith("HD-I") and lines[4].startswith("OMPL RRTConnect")
    import json

    table = json.loads(out_json.read_text())
    assert [r["planner"] for r in table] == ["HD-I", "OMPL RRTConnect"]
    assert table[1]["status"] == "success" and table[1]["N"] is None
    assert table[0]["dense_ok"] in (True, False) and table[0]["P_rad"] > 0


def test_cli_peers_refuses_maps_and_unknown_names(
    ompl: None, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    tiny = tmp_path / "tiny.map"
    tiny.write_text("type octile\nheight 2\nwidth 2\nmap\n..\n..\n")
    assert main(["compare", str(tiny), "--start", "0,0", "--goal", "1,1", "--peers"]) == 2
    assert "map file" in capsys.readouterr().err
    assert main(["compare", "scene", "--peers", "--peer-planners", "rrt*"]) == 2
    err = capsys.readouterr().err
    assert "unknown OMPL planner 'rrt*'" in err and "bitstar" in err


def test_side_by_side_rows_are_medians_over_seeds_one_to_n(ompl: None, tmp_path: Path) -> None:
    from hdplan.reproduce import side_by_side as sbs

    doc = sbs.run_side_by_side(
        ["scene"], seeds=3, time_limit=0.3, resolution=5, planners=["rrtconnect"],
        cache_dir=tmp_path,
    )  # fmt: skip
    rows = doc["scenes"][0]["rows"]
    assert [r["planner"] for r in rows] == [
        "hdplan A* (classified grid)", "hdplan HD-I (lazy)", "OMPL RRTConnect"
    ]  # fmt: skip
    assert rows[0]["checks"] == 32**3 and rows[0]["whole_map"] and not rows[1]["whole_map"]
    scene = Scene.from_file(DEFAULT_SCENE)
    runs = [
        peers.plan_peer(scene, scene.keyframe("start"), scene.keyframe("goal"), seed=s,
                        time_limit=0.3, resolution=5)
        for s in (1, 2, 3)
    ]  # fmt: skip
    assert rows[2]["successes"] == 3
    assert rows[2]["checks"] == sorted(r.checks for r in runs)[1]
    assert rows[2]["P"] == pytest.approx(sorted(r.P for r in runs)[1])
    assert rows[2]["dense_free"] == sum(bool(r.collision_free) for r in runs)
    text = sbs.side_by_side_markdown(doc)
    assert "| OMPL RRTConnect | yes | 3/3 |" in text
    written = sbs.write_side_by_side(doc, tmp_path)
    assert [p.name for p in written] == ["peers.md", "peers.json"]


def test_side_by_side_plans_all_six_joints_of_arm6_and_leaves_out_the_unclassifiable_grid(
    ompl: None, tmp_path: Path
) -> None:
    """arm6 beside OMPL in all six joints: 64^6 cells cannot be classified, so A*'s row
    says it did not run; HD-I (lazy) and OMPL plan the same problem."""
    from hdplan.reproduce import side_by_side as sbs

    doc = sbs.run_side_by_side(
        ["arm6"], seeds=1, time_limit=0.3, resolution=6, planners=["rrtconnect"],
        cache_dir=tmp_path,
    )  # fmt: skip
    sc = doc["scenes"][0]
    assert "wrist_3" in sc["describe"]  # every hinge planned
    astar, hdi, rrt = sc["rows"]
    assert astar["successes"] == 0 and astar["checks"] is None
    assert list(astar["statuses"]) == ["not run: 6.9e+10 cells"]
    assert hdi["successes"] == 1 and 0 < hdi["checks"] < 64**6
    assert rrt["runs"] == 1
    assert "| hdplan A* (classified grid) | yes | 0/1 (not run: 6.9e+10 cells) |" in (
        sbs.side_by_side_markdown(doc)
    )


@pytest.mark.parametrize(
    ("j1", "wall", "start_deg", "goal_deg"),
    [
        ("", "0.2 0 0.5", 170.0, -170.0),  # unlimited: [-180, 180), wall at 0 deg
        (f'range="0 {2 * math.pi}"', "-0.2 0 0.5", 10.0, 350.0),  # --wrap, wall at 180
    ],
    ids=["unlimited", "wrap"],
)
def test_continuous_joint_is_an_ompl_circle(
    ompl: None, tmp_path: Path, j1: str, wall: str, start_deg: float, goal_deg: float
) -> None:
    """A wall blocks the way through the middle of the range: the only way is across the
    seam, 20 deg. OMPL finds it on its SO2 circle, the waypoints stay inside the range,
    the lengths and the dense re-check take the step across the seam the short way; with
    the joint as a line there is no path."""
    xml = HELD_ARM.format(j1=j1).replace('pos="0.7 0 0.5"', f'pos="{wall}"')
    path = write_mjcf(tmp_path, xml)
    scene = Scene.from_file(path, joints=["j1", "j2"], wrap=["j1"] if j1 else ())
    assert scene.periodic == (True, False)
    q0, q1 = np.radians([start_deg, 0.0]), np.radians([goal_deg, 0.0])
    r = peers.plan_peer(scene, q0, q1, planner="rrtconnect", time_limit=5.0, resolution=6)
    assert r.status is Status.SUCCESS and r.collision_free
    q = np.asarray(r.path_rad)
    assert np.allclose(q[0], scene.wrap_config(q0)) and np.allclose(q[-1], scene.wrap_config(q1))
    lo, hi = scene.ranges[:, 0], scene.ranges[:, 1]
    assert ((q >= lo - 1e-12) & (q < hi + 1e-12)).all()
    j1_steps = np.abs(peers.circular_steps(np.diff(q, axis=0), scene.periodic)[:, 0])
    assert math.fsum(j1_steps) == pytest.approx(math.radians(20.0), abs=0.05)  # simplified
    assert r.length_rad >= math.radians(20.0) - 1e-9
    # The reference: the same motions sampled the short way round, checked by a fresh model.
    fresh = FreshMujoco(path, scene)
    steps = peers.circular_steps(np.diff(q, axis=0), scene.periodic)
    unwrapped = np.concatenate([q[:1], q[0] + np.cumsum(steps, axis=0)])
    assert not any(fresh.collides(s) for s in reference_samples(unwrapped, np.full(2, 0.01)))
    line = Scene.from_file(path, joints=["j1", "j2"], ranges_rad={"j1": tuple(scene.ranges[0])})
    assert line.periodic == (False, False)
    r_line = peers.plan_peer(line, q0, q1, planner="rrtconnect", time_limit=0.5, resolution=6)
    assert r_line.status is Status.TIME_LIMIT
