"""Certified cells: whole cells collision free, checked by sampling with plain MuJoCo.

The reference is independent of hdplan: a fresh model from the MJCF file, the arm
placed with mj_kinematics and checked with mj_collision (contacts after MuJoCo's
filtering), at configurations drawn inside the cells (uniformly, and at corners).
The full check (>= 10^6 configurations, l = 5..8) is scripts/check_certified.py.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

import menagerie
from conftest import MODELS, fresh_contacts, write_mjcf
from hdplan.api import plan
from hdplan.errors import InvalidOption, InvalidProblem, TimeLimitReached
from hdplan.mujoco.cellmode import check_cells
from hdplan.mujoco.certify import CellBound, Certifier
from hdplan.mujoco.scene import BATCH_THRESHOLD, Scene
from hdplan.targets import load_target

# The 3-joint arm's scenes. arm6's +-360 deg joints make cells of 22.5 and 11.25 deg at
# l = 5 and 6: the arm sweeps too far within a cell for any to be certified Free.
SCENES = sorted(MODELS.glob("hd_arm/scene*.xml"))
PLATE = MODELS / "hd_arm" / "scene_plate.xml"

# A 3-link arm that can hit itself (link 3 folds back onto link 1) next to a 1 mm
# plate: self-collision pairs and a thin obstacle in one small model.
FOLDING = """
<mujoco>
  <compiler angle="radian" boundmass="0.01" boundinertia="1e-4"/>
  <worldbody>
    <geom name="plate" type="box" size="0.0005 0.4 0.4" pos="0.45 0 0.4"/>
    <body name="l1" pos="0 0 0.4">
      <joint name="a" axis="0 0 1" range="-3 3"/>
      <geom name="g1" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="b" axis="0 0 1" range="-2.8 2.8"/>
        <geom name="g2" type="box" size="0.1 0.02 0.02" pos="0.1 0 0"/>
        <body name="l3" pos="0.2 0 0">
          <joint name="c" axis="0 0 1" range="-2.8 2.8"/>
          <geom name="g3" type="sphere" size="0.04" pos="0.15 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe><key name="start" qpos="0 0 0"/></keyframe>
</mujoco>
"""


def inside(rng: np.random.Generator, centres: np.ndarray, half: np.ndarray, n: int) -> np.ndarray:
    """n configurations in the closed cells around centres: uniform, and corners."""
    pick = centres[rng.integers(0, len(centres), size=n)]
    u = rng.uniform(-1.0, 1.0, size=pick.shape)
    u[: n // 4] = np.sign(u[: n // 4])  # a quarter at corners
    return np.asarray(pick + u * half)


def all_cells(shape: tuple[int, ...]) -> np.ndarray:
    return np.indices(shape).reshape(len(shape), -1).T


@pytest.fixture(scope="module")
def folding(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    path = write_mjcf(tmp_path_factory.mktemp("folding"), FOLDING, "folding.xml")
    return Scene.from_file(path, joints=["a", "b", "c"])


# -- soundness: sampling inside certified-Free cells --------------------------------------


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_certified_free_cells_are_free_everywhere_inside(path: Path) -> None:
    scene = Scene.from_file(path)
    rng = np.random.default_rng(11)
    for resolution in (5, 6):
        world = scene.world(resolution, cells="certified")
        cells = rng.integers(0, 1 << resolution, size=(3000, 3))
        obs = world.is_obs_many(cells)
        free = scene.configs(cells[~obs], resolution)
        assert len(free) > 500
        q = inside(rng, free, scene.cell_size(resolution) / 2, 8_000)
        assert not fresh_contacts(path, list(scene.joint_names), q).any(), resolution


def test_self_collision_and_thin_plate_cells_are_free_inside(folding: Scene) -> None:
    assert folding.certifier()._has_self_pairs  # g1 with g3: both sides move
    assert folding.path is not None
    rng = np.random.default_rng(5)
    for resolution in (5, 6):
        cells = rng.integers(0, 1 << resolution, size=(4000, 3))
        centre_obs, cert_obs = folding.certifier().classify(
            folding.configs(cells, resolution), folding.cell_size(resolution) / 2
        )
        assert centre_obs.any() and (~cert_obs).sum() > 100
        free = folding.configs(cells[~cert_obs], resolution)
        q = inside(rng, free, folding.cell_size(resolution) / 2, 10_000)
        assert not fresh_contacts(folding.path, ["a", "b", "c"], q).any(), resolution
        # and centre cells are not whole-cell free: sampling finds collisions in them
        loose = folding.configs(cells[~centre_obs & cert_obs], resolution)
        q = inside(rng, loose, folding.cell_size(resolution) / 2, 5_000)
        assert fresh_contacts(folding.path, ["a", "b", "c"], q).any()


def test_bound_covers_every_point_of_every_geom() -> None:
    """D_g(c) >= how far points of the geom move in the cell, by forward kinematics.

    The points: each core point plus a random offset up to the inflation radius (the
    set the bound covers, a superset of the geom), in the geom's frame.
    """
    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    m = scene.collision_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    resolution = 4
    half = scene.cell_size(resolution) / 2

    def world_points(g: int, local: np.ndarray) -> np.ndarray:
        return np.asarray(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)

    for core in ("hull", "sphere"):
        bound = CellBound(m, scene.joint_ids, core=core)
        assert len(bound.geoms) == 4  # the arm's collision geoms, not its visual ones
        for cell in rng.integers(0, 16, size=(25, 3)):
            c = scene.config(cell, resolution)
            d.qpos[:] = scene.qpos(c)
            mujoco.mj_kinematics(m, d)
            dmax = bound.displacement(
                d.geom_xpos[None], d.geom_xmat[None], d.xanchor[None], d.xaxis[None], half
            )[0]
            local, before = {}, {}
            for i, g in enumerate(bound.geoms):
                dirs = rng.normal(size=(30, 3))
                dirs *= rng.uniform(0, bound.inflation[i], size=(30, 1)) / np.linalg.norm(
                    dirs, axis=1, keepdims=True
                )
                local[g] = bound.core[i][rng.integers(0, bound.core.shape[1], size=30)] + dirs
                before[g] = world_points(g, local[g])
            for q in inside(rng, c[None], half, 30):
                d.qpos[:] = scene.qpos(q)
                mujoco.mj_kinematics(m, d)
                for g in bound.geoms:
                    moved = np.linalg.norm(world_points(g, local[g]) - before[g], axis=1).max()
                    assert moved <= dmax[g] + 1e-12, (core, g, moved, dmax[g])


def test_segments_between_certified_path_cells_are_free() -> None:
    """The thin plate: centre cells let the motion cut through it, certified cells not."""
    from hdplan.api import plan

    penetrating = {}
    for cells in ("centre", "certified"):
        target = load_target(PLATE, resolution=5, cells=cells)
        result = plan(target.world, target.start, target.goal, planner="hdi")
        assert result.success
        q = np.array(target.path_q_rad(result.path))
        t = np.linspace(0.0, 1.0, 65)[:-1, None, None]
        seg = (q[:-1] * (1 - t) + q[1:] * t).reshape(-1, 3)
        penetrating[cells] = int(fresh_contacts(PLATE, list(target.scene.joint_names),
                                                    seg).sum())  # fmt: skip
    assert penetrating["centre"] > 0  # the problem certified cells solve
    assert penetrating["certified"] == 0


# -- the same answers on every path ------------------------------------------------------

# FOLDING with an explicit <pair> (its own threshold in pass 2) and a mesh on the arm.
FOLDING_PAIR = FOLDING.replace(
    '<geom name="g3" type="sphere" size="0.04" pos="0.15 0 0"/>',
    '<geom name="g3" type="sphere" size="0.04" pos="0.15 0 0"/>'
    '<geom name="tip" type="mesh" mesh="tet" pos="0.25 0 0" contype="0" conaffinity="0"/>',
).replace(
    "<worldbody>",
    '<asset><mesh name="tet" vertex="0 0 0  .05 0 0  0 .05 0  0 0 .05"/></asset>'
    '<contact><pair geom1="tip" geom2="plate"/></contact><worldbody>',
)


def _compare_paths(scene: Scene, resolution: int, depth: int, n: int, seed: int) -> np.ndarray:
    """Classify n seeded random cells with the compiled certificate and with the Python
    passes (Certifier.compiled, the public switch): the same answers cell by cell and the
    same counts. Returns the centres of the cells called Free."""
    rng = np.random.default_rng(seed)
    cells = rng.integers(0, 1 << resolution, size=(n, scene.ndim))
    q, half = scene.configs(cells, resolution), scene.cell_size(resolution) / 2
    out = []
    for compiled in (False, True):
        c = Certifier(scene, batch_size=256, batch_threshold=16)
        c.compiled = compiled
        got = c.classify(q, half, depth=depth)
        out.append((got, c.checks, c.extra_checks, c.computed))
    (py, py_checks, py_extra, py_computed), (fast, checks, extra, computed) = out
    np.testing.assert_array_equal(fast[0], py[0])
    np.testing.assert_array_equal(fast[1], py[1])
    assert (checks, extra) == (py_checks, py_extra)
    assert computed <= py_computed == py_checks
    np.testing.assert_array_equal(fast[0], scene.in_collision_many(q))
    return np.asarray(q[~fast[1]])


@pytest.mark.parametrize(
    ("which", "resolution", "depth"),
    [("scene", 5, 0), ("scene", 5, 2), ("scene", 7, 2), ("folding", 5, 2),
     ("folding_pair", 5, 2), ("arm6", 6, 1), ("ur5e", 6, 2)],
)  # fmt: skip
def test_compiled_certificate_equals_the_python_passes(
    folding: Scene, tmp_path: Path, which: str, resolution: int, depth: int
) -> None:
    """The compiled certificate against the Python passes on seeded random cells, and
    plain MuJoCo sampled densely inside the cells it calls Free."""
    if which == "folding":
        scene, path = folding, folding.path
    elif which == "ur5e":  # meshes, a base welded to the world, the wrist held
        path = menagerie.ur5e_scene(tmp_path / "ur5e")
        scene = Scene.from_file(path)
    elif which == "folding_pair":
        path = write_mjcf(tmp_path, FOLDING_PAIR, "folding_pair.xml")
        scene = Scene.from_file(path, joints=["a", "b", "c"])
        assert scene.collision_model.npair == 1 and scene.certifier()._has_self_pairs
    else:
        path = MODELS / ("hd_arm" if which == "scene" else "arm6") / "scene.xml"
        scene = Scene.from_file(path)
    assert scene.certifier().compiled  # MuJoCo's library is found here
    free = _compare_paths(scene, resolution, depth, 1500, seed=resolution + 10 * depth)
    assert len(free) > 50
    rng = np.random.default_rng(depth)
    q = inside(rng, free, scene.cell_size(resolution) / 2, 6_000)
    assert path is not None
    assert not fresh_contacts(path, list(scene.joint_names), q).any()


def test_a_deadline_stops_a_big_certified_classify_call() -> None:
    """One classify call of many refined cells looks at its deadline on both paths."""
    scene = Scene.from_file(MODELS / "arm6" / "scene.xml", joints="all")
    rng = np.random.default_rng(4)
    q = scene.configs(rng.integers(0, 32, size=(40_000, 6)), 5)
    half = scene.cell_size(5) / 2
    for compiled in (True, False):
        c = Certifier(scene, batch_size=1024, batch_threshold=64)
        c.compiled = compiled
        c.classify(q[:100], half, depth=1)  # warm: kernel or batches made
        t0 = time.perf_counter()
        with pytest.raises(TimeLimitReached, match=r"certified .* of 40,000 cells"):
            c.classify(q, half, depth=1, deadline=t0 + 0.2)
        # without the deadline this call takes ~15 s compiled, minutes in Python
        assert time.perf_counter() - t0 < 2.0, compiled


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
def test_time_limit_on_an_eager_certified_grid(tmp_path: Path, compiled: bool) -> None:
    """A small time limit on an eager certified grid far too big to classify in time:
    the TimeLimitReached status, promptly (a chunk of the grid's refined cells takes
    seconds), no path, and nothing cached."""
    scene = Scene.from_file(MODELS / "arm6" / "scene.xml", joints="all")
    scene.certifier().compiled = compiled
    world = scene.world(4, cells="certified", certify_depth=2, cache_dir=tmp_path)
    start = scene.cell(scene.keyframe("start"), 4)
    goal = scene.cell(scene.keyframe("goal"), 4)
    q = scene.configs(np.zeros((100, 6), dtype=np.intp), 4)
    scene.certifier().classify(q, scene.cell_size(4) / 2)  # warm: kernel or batches made
    t0 = time.perf_counter()
    r = plan(world, start, goal, planner="astar", eager=True, time_limit=0.5)
    assert time.perf_counter() - t0 < 2.5
    assert r.status.value == "time_limit" and not r.success and not r.path
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
def test_loop_equals_batch_and_centre_is_unchanged(folding: Scene, compiled: bool) -> None:
    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    folding.certifier().compiled = compiled
    scene.certifier().compiled = compiled
    for s in (scene, folding):
        rng = np.random.default_rng(2)
        resolution = 6
        cells = rng.integers(0, 64, size=(800, 3))
        q = s.configs(cells, resolution)
        half = s.cell_size(resolution) / 2
        centre, cert = s.certifier().classify(q, half)
        # centre classification is exactly today's (Scene.in_collision_many)
        np.testing.assert_array_equal(centre, s.in_collision_many(q))
        assert (cert >= centre).all() and cert.sum() > centre.sum()
        small = [s.certifier().classify(q[i : i + 50], half) for i in range(0, 800, 50)]
        np.testing.assert_array_equal(np.concatenate([c for _, c in small]), cert)
        assert 50 <= BATCH_THRESHOLD
        # the world in each mode (refinement off: the certificate alone)
        w = s.world(resolution, cells="certified", certify_depth=0)
        np.testing.assert_array_equal(w.is_obs_many(cells), cert)
        # refined: only ever fewer Obs, and the same in chunks of the loop's size
        refined = s.certifier().classify(q, half, depth=2)[1]
        assert (refined <= cert).all() and (refined >= centre).all()
        small = [s.certifier().classify(q[i : i + 8], half, depth=2)[1] for i in range(0, 800, 8)]
        np.testing.assert_array_equal(np.concatenate(small), refined)
        np.testing.assert_array_equal(s.world(resolution).is_obs_many(cells), centre)


def test_batch_chunks(folding: Scene) -> None:
    cells = all_cells((16, 16, 16))
    q = folding.configs(cells, 4)
    half = folding.cell_size(4) / 2
    folding.certifier().compiled = False
    whole = folding.certifier().classify(q, half)
    chunked = Certifier(folding, batch_size=700, batch_threshold=10)
    chunked.compiled = False
    chunked = chunked.classify(q, half)
    np.testing.assert_array_equal(whole[1], chunked[1])
    np.testing.assert_array_equal(whole[0], chunked[0])


def test_eager_grid_cached_per_mode(tmp_path: Path) -> None:
    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    centre = scene.world(4, lazy=False, cache_dir=tmp_path, progress=False)
    cert = scene.world(4, lazy=False, cache_dir=tmp_path, progress=False, cells="certified")
    assert centre.cache_key() != cert.cache_key()
    assert centre.cache_path != cert.cache_path and cert.cache_path is not None
    assert "certified" in cert.cache_path.name
    assert (cert.occupancy() >= centre.occupancy()).all()
    again = scene.world(4, lazy=False, cache_dir=tmp_path, cells="certified")
    assert again.cache_hit and again.classified == 0
    np.testing.assert_array_equal(again.occupancy(), cert.occupancy())
    cells = all_cells(cert.shape)
    lazy = scene.world(4, cells="certified")
    np.testing.assert_array_equal(lazy.is_obs_many(cells), cert.occupancy().reshape(-1))


# -- options and errors -----------------------------------------------------------------


def test_cell_mode_is_checked(tmp_path: Path) -> None:
    assert check_cells("centre") == "centre" and check_cells("certified") == "certified"
    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    with pytest.raises(InvalidOption, match=r"'centre'.*'certified'"):
        scene.world(4, cells="corners")


def test_start_cell_must_be_certified() -> None:
    # the default goal sits in a shelf compartment: without refinement certified only at
    # 2^7 cells; the refusal names the blocking pair and what certifies it
    with pytest.raises(InvalidProblem, match=r"goal's cell .* not certified Free") as e:
        load_target(MODELS / "hd_arm" / "scene.xml", resolution=6, cells="certified",
                    certify_depth=0)  # fmt: skip
    text = str(e.value)
    assert re.search(r"\w+ with \w+ needs \d+\.\d mm, has \d+\.\d mm \(moved apart by ", text)
    assert "--certify-depth 1" in text and "resolution 7 (-l 7)" in text
    # and it does certify there, both ways
    load_target(MODELS / "hd_arm" / "scene.xml", resolution=6, cells="certified", certify_depth=1)
    load_target(MODELS / "hd_arm" / "scene.xml", resolution=7, cells="certified", certify_depth=0)


def test_cli_plan_records_mode_and_sample_shows_both(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from hdplan.cli import main

    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "r.json"
    assert main(["plan", str(PLATE), "-l", "5", "--cells", "certified", f"--json={out}"]) == 0
    doc = json.loads(out.read_text())
    assert doc["source"]["cells"] == "certified" and doc["grid"]["cells"] == "certified"
    assert main(["render", str(out), f"--cspace={tmp_path / 'c.png'}"]) == 0
    assert (tmp_path / "c.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["sample", str(PLATE), "-l", "4", "--cells", "certified"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "centre cells:" in lines[0] and "certified cells:" in lines[2]
    assert "centre-Free cells Obs" in lines[4]
    paper = MODELS / "maps" / "paper512.png"
    args = ["plan", str(paper), "--start", "0,0", "--goal", "1,1", "--cells", "certified"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--cells" in err and "map files" in err and "Traceback" not in err
