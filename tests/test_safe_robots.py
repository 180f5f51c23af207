"""Certified cells on Menagerie-style robots, and centre-mode motions checked between cells.

The robots are built by tests/menagerie.py (an included robot file, visual meshes in
group 2, collision geoms in group 3, a base welded to the world, held wrist joints).
The references are plain MuJoCo (conftest.fresh_contacts: a fresh model from the
file, mj_kinematics + mj_collision), at configurations drawn inside the cells.

The soundness tests draw HDPLAN_SOUNDNESS_SAMPLES configurations in all (default
40,000, CI's budget); the full check is

    HDPLAN_SOUNDNESS_SAMPLES=1000000 python -m pytest tests/test_safe_robots.py -k sound
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import menagerie
from conftest import MODELS, fresh_contacts
from hdplan.api import plan
from hdplan.cli import main
from hdplan.errors import InvalidOption, InvalidProblem
from hdplan.mujoco.between import check_between
from hdplan.mujoco.cellmode import check_certify_depth, default_certify_depth
from hdplan.mujoco.scene import Scene
from hdplan.targets import DEFAULT_RESOLUTION, load_target

SAMPLES = int(os.environ.get("HDPLAN_SOUNDNESS_SAMPLES", "40000"))
ARM6 = MODELS / "arm6" / "scene.xml"
PLATE = MODELS / "hd_arm" / "scene_plate.xml"


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("menagerie")
    return {
        "ur5e": menagerie.ur5e_scene(folder / "ur5e"),
        "panda": menagerie.panda_scene(folder / "panda"),
        "panda_as_shipped": menagerie.panda_scene(folder / "panda", exclude_base=False),
    }


def inside(rng: np.random.Generator, centres: np.ndarray, half: np.ndarray, n: int) -> np.ndarray:
    """n configurations in the closed cells around centres: uniform, a quarter at corners."""
    pick = centres[rng.integers(0, len(centres), size=n)]
    u = rng.uniform(-1.0, 1.0, size=pick.shape)
    u[: n // 4] = np.sign(u[: n // 4])
    return np.asarray(pick + u * half)


# -- the fixtures are what they claim --------------------------------------------------


def test_fixtures_are_menagerie_style(robots: dict[str, Path]) -> None:
    import mujoco

    for name in ("ur5e", "panda"):
        path = robots[name]
        assert "<include" in path.read_text()
        m = mujoco.MjModel.from_xml_path(str(path))
        visual = [g for g in range(m.ngeom) if m.geom_group[g] == 2]
        collision = [g for g in range(m.ngeom) if m.geom_group[g] == 3]
        assert visual and collision
        assert all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in visual)
        assert all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 for g in visual)
        base = m.body(1)
        assert m.body_weldid[base.id] == 0  # welded to the world
        scene = Scene.from_file(path)
        assert scene.held_joints()  # the wrist is held by the start keyframe
        # the straight motion from start to goal goes through the post
        q = np.linspace(scene.keyframe("start"), scene.keyframe("goal"), 200)
        assert any(p for c in q for p in scene.colliding_geoms(c) if "post" in p)


def test_pairs_without_a_planned_joint_between_them_are_centre_only(
    robots: dict[str, Path],
) -> None:
    scene = Scene.from_file(robots["ur5e"])  # wrist held
    names = {(scene.geom_name(a), scene.geom_name(b)) for a, b in scene.certifier().pair_geoms}
    assert ("wrist_1_collision", "wrist_3_collision") not in names
    assert ("forearm_collision", "wrist_2_collision") not in names
    assert ("upper_arm_collision", "wrist_2_collision") in names  # the elbow is between
    every = Scene.from_file(robots["ur5e"], joints="all")
    names = {(every.geom_name(a), every.geom_name(b)) for a, b in every.certifier().pair_geoms}
    assert ("wrist_1_collision", "wrist_3_collision") in names


# -- done: start and goal certify at the default resolution; HD-I plans certified ----------


@pytest.mark.parametrize(
    ("which", "joints"),
    [("ur5e", None), ("ur5e", "all"), ("panda", None)],
    ids=["ur5e-3", "ur5e-6", "panda-3"],
)
def test_robots_certify_and_plan(robots: dict[str, Path], which: str, joints: str | None) -> None:
    target = load_target(robots[which], joints=joints, cells="certified")  # default l and depth
    assert target.resolution == DEFAULT_RESOLUTION
    result = plan(target.world, target.start, target.goal, planner="hdi", time_limit=120)
    assert result.success, result.status
    found = check_between(target, result)
    assert found.colliding == 0 and found.samples + found.certified_segments > 0
    # the same motions, checked by the reference
    q = np.asarray(target.path_q_rad(result.path))
    t = np.linspace(0.0, 1.0, 33)[:, None, None]
    seg = (q[:-1] * (1 - t) + q[1:] * t).reshape(-1, q.shape[1])
    assert not fresh_contacts(robots[which], list(target.scene.joint_names), seg).any()


#: arm6's keyframes before issue #24 [deg]: the tool 20 mm from a tray's rim at the start.
ARM6_OLD = {"start": (18, -70, 110, -130, -90, 0), "goal": (-37, -57, 98, -149, -70, -105)}


def test_arm6_cells_that_truly_collide_are_refused_and_certify_finer() -> None:
    """arm6's old start pose has its tool 20 mm from a tray's rim (and, with six joints,
    its old goal 44 mm from another): at l = 7 those cells contain colliding
    configurations, so no rule may certify them there (the 3-joint goal certifies).
    The refusal says so and names the finer resolution at which the start certifies
    (l = 8 with three joints; with six the goal needs l = 10). The shipped keyframes
    certify (tests/test_arm6.py)."""
    for joints, bad in ((None, (True, False)), ("all", (True, True))):
        scene = Scene.from_file(ARM6, joints=joints)
        grid = scene.grid(DEFAULT_RESOLUTION)
        half = grid.cell_size / 2
        depth = default_certify_depth(scene.ndim)
        spec = {k: ",".join(str(x) for x in v[: scene.ndim]) for k, v in ARM6_OLD.items()}
        ends = np.stack([grid.centre(grid.cell(scene.parse_config(spec[k], what=k)))
                         for k in ("start", "goal")])  # fmt: skip
        _, obs = scene.certifier().classify(ends, half, depth=depth)
        assert tuple(obs) == bad
        rng = np.random.default_rng(1)
        for c in ends[np.asarray(bad)]:
            q = inside(rng, c[None], half, 20_000)
            assert fresh_contacts(ARM6, list(scene.joint_names), q).any()
        with pytest.raises(InvalidProblem, match=r"it certifies at resolution (\d+)") as e:
            load_target(ARM6, joints=joints, cells="certified", **spec)
        text = str(e.value)
        assert "tool_collision with tray_left_rim_near needs" in text
        assert "The cell is not collision free (sampled inside it: tool_collision" in text
    spec3 = {k: ",".join(str(x) for x in v[:3]) for k, v in ARM6_OLD.items()}
    target = load_target(ARM6, resolution=8, cells="certified", **spec3)
    assert target.world.certify_depth == 2


def test_arm6_three_joints_certifies_most_sampled_free_cells() -> None:
    """At l = 6 with 3 joints >= 90 % of the cells free at 16 samples are certified Free."""
    scene = Scene.from_file(ARM6)
    rng = np.random.default_rng(0)
    res = 6
    cells = rng.integers(0, 1 << res, size=(2000, 3))
    q, half = scene.configs(cells, res), scene.cell_size(res) / 2
    centre, cert = scene.certifier().classify(q, half, depth=default_certify_depth(3))
    free = np.flatnonzero(~centre)
    u = rng.uniform(-1, 1, size=(len(free), 16, 3))
    samples = (q[free][:, None, :] + u * half).reshape(-1, 3)
    sampled_free = free[~scene.in_collision_many(samples).reshape(-1, 16).any(axis=1)]
    share = float((~cert[sampled_free]).mean())
    assert share >= 0.9, share


# -- soundness: dense sampling inside certified cells and on certified motions ---------------


def test_sound_inside_certified_cells(robots: dict[str, Path]) -> None:
    """Samples inside certified-Free cells (refined ones and pair-rule ones among them)
    never collide, by the reference; the cells come from every fixture and arm6."""
    cases = [(robots["ur5e"], None, 5), (robots["ur5e"], "all", 5), (robots["panda"], None, 5),
             (ARM6, None, 6), (robots["ur5e"], None, 6)]  # fmt: skip
    rng = np.random.default_rng(7)
    per = max(1, SAMPLES // len(cases))
    refined_cells = 0
    for path, joints, res in cases:
        scene = Scene.from_file(path, joints=joints)
        cells = rng.integers(0, 1 << res, size=(1500, scene.ndim))
        q, half = scene.configs(cells, res), scene.cell_size(res) / 2
        depth = default_certify_depth(scene.ndim)
        _, flat = scene.certifier().classify(q, half, depth=0)
        _, cert = scene.certifier().classify(q, half, depth=depth)
        refined = ~cert & flat  # Free only after refinement
        refined_cells += int(refined.sum())
        free = q[~cert]
        assert len(free) > 50, (path, joints)
        # half of the samples in the refined cells, where the bound is tightest
        n_ref = per // 2 if refined.any() else 0
        s = np.concatenate([inside(rng, free, half, per - n_ref),
                            inside(rng, q[refined], half, n_ref)])  # fmt: skip
        hits = fresh_contacts(path, list(scene.joint_names), s)
        assert not hits.any(), (path, joints, res, s[hits][:3])
    assert refined_cells > 100


def test_sound_on_certified_motions(robots: dict[str, Path]) -> None:
    rng = np.random.default_rng(3)
    for path, res in ((robots["ur5e"], 7), (PLATE, 5)):
        target = load_target(path, resolution=res, cells="certified")
        result = plan(target.world, target.start, target.goal, planner="hdi")
        assert result.success
        q = np.asarray(target.path_q_rad(result.motion))
        n = max(1, SAMPLES // 4 // max(1, len(q) - 1))
        t = rng.uniform(0.0, 1.0, size=(n, 1, 1))
        seg = (q[:-1] * (1 - t) + q[1:] * t).reshape(-1, q.shape[1])
        assert not fresh_contacts(path, list(target.scene.joint_names), seg).any()


# -- refusals ------------------------------------------------------------------------------


def test_a_pair_in_contact_everywhere_suggests_the_exclude(robots: dict[str, Path]) -> None:
    """A Panda whose link1 reaches into its base, as a Gen3 as shipped does: the base is
    welded to the world, which MuJoCo's parent filter exempts, so every pose collides."""
    with pytest.raises(InvalidProblem) as e:
        load_target(robots["panda_as_shipped"], cells="certified")
    text = str(e.value)
    assert "link1_collision with link0_collision" in text  # the contact at the start
    assert '<contact><exclude body1="link0" body2="link1"/></contact>' in text
    assert "welded to the world" in text


def test_certify_depth_is_checked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert check_certify_depth(None, 3) == default_certify_depth(3) == 2
    assert default_certify_depth(6) == default_certify_depth(7) == 1
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(InvalidOption, match="certify depth must be an integer >= 0"):
            check_certify_depth(bad, 3)
    with pytest.raises(InvalidOption, match="use at most 3"):
        check_certify_depth(4, 6)
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    for args in (["--certify-depth", "1"], ["--cells", "certified", "--certify-depth", "-2"]):
        assert main(["plan", str(PLATE), "-l", "4", *args]) == 2
        err = capsys.readouterr().err
        assert "--certify-depth" in err and "Traceback" not in err and len(err.splitlines()) == 1


# -- between cells: centre mode made honest --------------------------------------------------


def test_centre_path_through_the_plate_is_reported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    docs = {}
    for cells in ("centre", "certified"):
        assert main(["plan", str(PLATE), "-l", "5", "--cells", cells, "--json"]) == 0
        out, err = capsys.readouterr()
        written = [line.removeprefix("wrote ") for line in out.splitlines() if "wrote" in line]
        docs[cells] = (Path(written[0]), json.loads(Path(written[0]).read_text()), err)
    # distinct default names: neither run replaced the other's file
    assert docs["centre"][0] != docs["certified"][0] and docs["centre"][0].exists()
    centre, certified = docs["centre"][1]["between_cells"], docs["certified"][1]["between_cells"]
    assert centre["colliding"] >= 1 and centre["max_penetration_m"] > 0.001
    assert centre["first_colliding_step"] is not None
    assert any("plate" in pair for pair in centre["geoms"])
    assert certified["colliding"] == 0 and certified["geoms"] == []
    assert certified["segments"] > 0 and certified["first_colliding_step"] is None
    warning = [line for line in docs["centre"][2].splitlines() if "between cells" in line]
    assert len(warning) == 1 and "--cells certified" in warning[0] and "mm deep" in warning[0]
    assert "between cells" not in docs["certified"][2]
    # the reference agrees: the centre path's colliding step does collide
    doc = docs["centre"][1]
    waypoints = [doc["q_start_rad"], *doc["path_q_rad"], doc["q_goal_rad"]]
    k = centre["first_colliding_step"]
    a, b = np.array(waypoints[k]), np.array(waypoints[k + 1])
    t = np.linspace(0, 1, 257)[:, None]
    assert fresh_contacts(PLATE, doc["source"]["joints"], a * (1 - t) + b * t).any()


def test_segment_sample_counts_match_one_segment_at_a_time() -> None:
    """The between-cells check's samples per segment, from one bound call per pattern of
    half-widths, are those of the bound called segment by segment: a centre A* path of
    the default scene and of arm6 (six joints) at l = 6, and 200 seeded random short
    segments each."""
    import math

    import mujoco

    from hdplan.mujoco import between
    from hdplan.mujoco.bound import CellBound

    rng = np.random.default_rng(24)
    for name, kw in [(None, {}), ("arm6", {"joints": "all"})]:
        target = load_target(name, resolution=6, **kw)
        scene = target.scene
        assert scene is not None
        path = plan(target.world, target.start, target.goal, planner="astar").path
        w = between.waypoints(target, path, reached=True)
        ends = [(w[i], w[i + 1]) for i in range(len(w) - 1)]
        lo, hi = target.grid.ranges[:, 0], target.grid.ranges[:, 1]
        for _ in range(200):
            a = rng.uniform(lo, hi)
            ends.append((a, a + rng.normal(0.0, 0.05, len(a))))
        model = scene.collision_model
        data = mujoco.MjData(model)
        data.qpos[:] = scene.hold_qpos
        bound = CellBound(model, scene.joint_ids)
        want = []
        for a, b in ends:
            delta = between._steps(scene, a, b)
            data.qpos[scene.qpos_adr] = a + delta / 2
            mujoco.mj_kinematics(model, data)
            part = bound.contributions(
                data.geom_xpos[None], data.geom_xmat[None], data.xanchor[None],
                data.xaxis[None], np.abs(delta) / 2,
            )  # fmt: skip
            k = math.ceil(float(part.sum(axis=1).max()) * 2 / between.DEFAULT_SPACING_M)
            want.append(min(between.MAX_SAMPLES, max(between.MIN_SAMPLES, k)))
        _, counts = between._sample_counts(scene, ends, between.DEFAULT_SPACING_M)
        assert counts.tolist() == want, name
        assert len(set(want)) > 3  # the counts vary


def test_render_and_view_mark_the_colliding_frames() -> None:
    import math

    from hdplan.mujoco.between import colliding_segments, marked_frames
    from hdplan.render import grid_trajectory
    from hdplan.render.motion import MARK_RGB, full_qpos, render_frames
    from hdplan.view import server as view

    marks = {}
    for cells in ("centre", "certified"):
        target = load_target(PLATE, resolution=5, cells=cells)
        result = plan(target.world, target.start, target.goal, planner="hdi")
        traj = grid_trajectory(target.grid, list(result.path), joint_speed=math.radians(90),
                               fps=30.0, q_start_rad=target.q_start_rad,
                               q_goal_rad=target.q_goal_rad)  # fmt: skip
        scene = target.scene
        marked = marked_frames(scene, traj.times, traj.waypoints_rad, traj.waypoint_times)
        playback = view.playback_from_result(target, result)
        keys = view.viewer_model(target, playback).nkey
        marks[cells] = (marked, keys)
        if cells == "centre":
            assert marked.any() and not marked.all()
            # the marked frames lie on the replay's colliding segments, and the reference
            # finds a collision on each of those segments
            hit = colliding_segments(scene, traj.waypoints_rad)
            on = np.zeros(len(traj.times), dtype=bool)
            for i in np.flatnonzero(hit):
                a, b = traj.waypoints_rad[i], traj.waypoints_rad[i + 1]
                t = np.linspace(0, 1, 257)[:, None]
                assert fresh_contacts(PLATE, scene.joint_names, a * (1 - t) + b * t).any()
                lo, hi = traj.waypoint_times[i], traj.waypoint_times[i + 1]
                on |= (traj.times >= lo) & (traj.times <= hi)
            assert on[marked].all()
            # rendered: a red border on the marked frames only
            _, rows = full_qpos(scene.model, traj, qpos_adr=scene.qpos_adr,
                                hold_qpos=scene.hold_qpos)  # fmt: skip
            pick = np.concatenate([np.flatnonzero(marked)[:2], np.flatnonzero(~marked)[:2]])
            frames = list(render_frames(scene.model, rows[pick], width=96, height=72,
                                        marked=marked[pick]))  # fmt: skip
            for frame, flag in zip(frames, marked[pick], strict=True):
                assert (tuple(frame[0, 0]) == MARK_RGB) == bool(flag)
    assert not marks["certified"][0].any()
    assert marks["centre"][1] > marks["certified"][1] == 2  # collides_1.. keyframes


def test_the_cli_video_marks_colliding_frames_after_retiming(tmp_path: Path) -> None:
    """End to end: a centre-mode video of the plate's colliding path, re-timed to the
    video's length bounds and with its still first and last poses, has marked frames
    (a red border) and unmarked ones; the certified video has none."""
    import imageio.v3 as iio

    from hdplan.render.motion import MARK_RGB

    red = np.asarray(MARK_RGB, dtype=float)
    share = {}
    for cells in ("centre", "certified"):
        out = tmp_path / f"{cells}.mp4"
        code = main(["plan", str(PLATE), "-l", "5", f"--cells={cells}", f"--video={out}",
                     "--width=240", "--height=180", "--fps=10"])  # fmt: skip
        assert code == 0 and out.is_file()
        frames = iio.imread(out)
        assert len(frames) >= 40  # at least the 4 s lower bound at 10 frames/s
        corner = frames[:, 1, 1, :].astype(float)  # inside the border, past chroma blur
        flagged = np.linalg.norm(corner - red, axis=1) < 90
        share[cells] = flagged.mean()
    assert 0 < share["centre"] < 1
    assert share["certified"] == 0
