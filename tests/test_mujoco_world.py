"""MujocoWorld: lazy against eager, batch against a plain loop, the disk cache."""

from __future__ import annotations

import itertools
import math
import pickle
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy import ndimage

from conftest import MODELS, NO_PATH_SCENE, SCENES, fresh_contacts, write_mjcf
from hdplan.errors import InvalidOption
from hdplan.grid import Cell
from hdplan.mujoco.scene import BATCH_THRESHOLD, Scene
from hdplan.mujoco.world import CACHE_FORMAT, MujocoWorld, default_cache_dir

TINY = """
<mujoco>
  <compiler angle="radian" boundmass="0.01" boundinertia="1e-4"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <geom name="block" type="box" size="0.1 0.1 0.3" pos="{x} 0 0.3"/>
    <body name="l1" pos="0 0 0.4">
      <joint name="a" axis="0 0 1" range="-3 3"/>
      <geom name="g1" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      <body name="l2" pos="0.3 0 0">
        <joint name="b" axis="0 1 0" range="-2 2"/>
        <geom name="g2" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def tiny(tmp_path: Path, x: float = 0.5, name: str = "tiny.xml") -> Scene:
    return Scene.from_file(write_mjcf(tmp_path, TINY.format(x=x), name), joints=["a", "b"])


def all_cells(shape: tuple[int, ...]) -> np.ndarray:
    return np.indices(shape).reshape(len(shape), -1).T


# -- lazy against eager, batch against a loop ------------------------------------------


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_lazy_equals_eager(path: Path, tmp_path: Path) -> None:
    scene = Scene.from_file(path)
    for resolution in (3, 4):
        eager = scene.world(resolution, lazy=False, cache_dir=tmp_path, progress=False)
        lazy = scene.world(resolution, cache_dir=tmp_path)
        occ = eager.occupancy()
        assert occ.shape == (2**resolution,) * 3 and occ.dtype == np.bool_
        assert 0 < occ.sum() < occ.size
        cells = all_cells(lazy.shape)
        # batched (many cells per call) and one cell per call (the plain loop)
        np.testing.assert_array_equal(lazy.is_obs_many(cells), occ.reshape(-1))
        if resolution == 3:
            one_by_one = [bool(lazy.is_obs_many(c[None])[0]) for c in cells]
            np.testing.assert_array_equal(one_by_one, occ.reshape(-1))
        np.testing.assert_array_equal(eager.is_obs_many(cells), occ.reshape(-1))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_batch_equals_plain_loop(path: Path) -> None:
    scene = Scene.from_file(path)
    rng = np.random.default_rng(7)
    n = 3000
    q = scene.ranges[:, 0] + rng.random((n, 3)) * (scene.ranges[:, 1] - scene.ranges[:, 0])
    expected = fresh_contacts(path, range(3), q)  # the first 3 joints, the rest at start
    assert 0.05 < expected.mean() < 0.95
    np.testing.assert_array_equal(scene.in_collision_many(q), expected)
    # fewer than the batch threshold go through the loop: the same answers
    small = q[:BATCH_THRESHOLD]
    np.testing.assert_array_equal(scene.in_collision_many(small), expected[:BATCH_THRESHOLD])
    np.testing.assert_array_equal([scene.in_collision(x) for x in q[:50]], expected[:50])
    # A scene that has built its batch still pickles (Dask ships worlds to workers); the
    # copy builds its own and answers the same.
    copy = pickle.loads(pickle.dumps(scene))
    np.testing.assert_array_equal(copy.in_collision_many(q), expected)


def test_batch_handles_more_than_one_chunk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import hdplan.mujoco.collision

    monkeypatch.setattr(hdplan.mujoco.collision, "BATCH_SIZE", 64)
    scene = tiny(tmp_path)
    rng = np.random.default_rng(1)
    q = scene.ranges[:, 0] + rng.random((300, 2)) * (scene.ranges[:, 1] - scene.ranges[:, 0])
    np.testing.assert_array_equal(scene.in_collision_many(q), [scene.in_collision(x) for x in q])


def test_mujoco_world_maps_cells_to_configurations_and_counts_checks(tmp_path: Path) -> None:
    scene = tiny(tmp_path)
    world = scene.world(5, cache_dir=tmp_path)
    assert isinstance(world, MujocoWorld)
    assert world.shape == (32, 32) and world.resolution == 5 and world.scene is scene
    assert world.lazy and world.cache_hit is None
    np.testing.assert_allclose(world.config((3, 4)), scene.config((3, 4), 5))
    assert world.cell(world.config((3, 4))) == (3, 4)
    world.is_obs_many(np.array([[0, 0], [1, 2], [31, 31]]))
    assert world.checks == 3 and world.classified == 3


def test_occupancy_on_lazy_world(tmp_path: Path) -> None:
    scene = tiny(tmp_path)
    lazy = scene.world(4, cache_dir=tmp_path)
    occ = lazy.occupancy()
    assert lazy.cache_hit is False and lazy.classified == 16 * 16
    again = scene.world(4, lazy=False, cache_dir=tmp_path)
    assert again.cache_hit is True and again.classified == 0
    np.testing.assert_array_equal(again.occupancy(), occ)
    # now lazy.is_obs_many reads the grid
    before = lazy.classified
    lazy.is_obs_many(all_cells(lazy.shape))
    assert lazy.classified == before


# -- the cache -------------------------------------------------------------------------


def test_cache_used_on_second_run(tmp_path: Path) -> None:
    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    first = scene.world(4, lazy=False, cache_dir=tmp_path)
    assert first.cache_hit is False and first.classified == 16**3
    assert first.cache_path is not None and first.cache_path.is_file()
    assert first.cache_path.suffix == ".npz" and first.cache_path.parent == tmp_path
    # a fresh scene object from the same file: same key, nothing classified
    second = Scene.from_file(MODELS / "hd_arm" / "scene.xml").world(
        4, lazy=False, cache_dir=tmp_path
    )
    assert second.cache_hit is True and second.classified == 0
    assert second.cache_path == first.cache_path
    np.testing.assert_array_equal(second.occupancy(), first.occupancy())
    assert not second.occupancy().flags.writeable


def test_cache_rebuilt_when_model_changes(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    a = tiny(tmp_path, x=0.5).world(5, lazy=False, cache_dir=cache)
    # the same file name with the block moved by 2 cm
    b = tiny(tmp_path, x=0.52).world(5, lazy=False, cache_dir=cache)
    assert a.cache_key() != b.cache_key()
    assert b.cache_hit is False and b.classified == 32 * 32
    assert not np.array_equal(a.occupancy(), b.occupancy())
    # an MJCF copy of the shipped scene with one more obstacle
    src = MODELS / "hd_arm"
    shutil.copytree(src, tmp_path / "hd_arm")
    xml = (
        (src / "scene.xml")
        .read_text()
        .replace(
            "</worldbody>",
            '<geom name="extra" type="sphere" size="0.2" pos="0 -0.6 0.5"/></worldbody>',
        )
    )
    (tmp_path / "hd_arm" / "scene.xml").write_text(xml)
    base = Scene.from_file(src / "scene.xml").world(3, lazy=False, cache_dir=cache)
    changed = Scene.from_file(tmp_path / "hd_arm" / "scene.xml").world(
        3, lazy=False, cache_dir=cache
    )
    assert changed.cache_hit is False and base.cache_key() != changed.cache_key()
    assert changed.occupancy().sum() > base.occupancy().sum()


def test_cache_key_covers_every_input(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path, TINY.format(x=0.5), "tiny.xml")
    keys = {
        Scene.from_file(path, joints=["a", "b"]).world(3).cache_key(),
        Scene.from_file(path, joints=["b", "a"]).world(3).cache_key(),
        Scene.from_file(path, joints=["a", "b"]).world(4).cache_key(),
        Scene.from_file(path, joints=["a", "b"], margin=0.01).world(3).cache_key(),
        Scene.from_file(path, joints=["a", "b"], ranges_rad={"a": (-1, 1)}).world(3).cache_key(),
    }
    assert len(keys) == 5
    assert Scene.from_file(path, joints=["a", "b"]).world(3).cache_key() in keys


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped_bits", "other_key", "shape"])
def test_cache_rebuilt_when_corrupt(tmp_path: Path, damage: str) -> None:
    scene = tiny(tmp_path)
    good = scene.world(5, lazy=False, cache_dir=tmp_path)
    path = good.cache_path
    assert path is not None
    raw = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"not an npz file")
    elif damage == "truncated":
        path.write_bytes(raw[: len(raw) // 2])
    else:
        with np.load(path) as f:
            fields = dict(f)
        if damage == "flipped_bits":
            fields["bits"] = fields["bits"] ^ np.uint8(0xFF)  # checksum no longer matches
        elif damage == "other_key":
            fields["key"] = np.str_("0" * 64)
        else:
            fields["shape"] = np.array([16, 64])
        np.savez_compressed(path, **fields)
    again = scene.world(5, lazy=False, cache_dir=tmp_path)
    assert again.cache_hit is False and again.classified == 32 * 32
    np.testing.assert_array_equal(again.occupancy(), good.occupancy())
    # and the rebuilt file is good again
    third = scene.world(5, lazy=False, cache_dir=tmp_path)
    assert third.cache_hit is True


def test_cache_file_contents(tmp_path: Path) -> None:
    world = tiny(tmp_path).world(3, lazy=False, cache_dir=tmp_path)
    assert world.cache_path is not None
    with np.load(world.cache_path, allow_pickle=False) as f:
        assert int(f["format"]) == CACHE_FORMAT
        assert str(f["key"]) == world.cache_key()
        assert tuple(f["shape"]) == (8, 8)
        bits = f["bits"]
    np.testing.assert_array_equal(np.unpackbits(bits, count=64).reshape(8, 8), world.occupancy())


def test_default_cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "env-cache"))
    assert default_cache_dir() == tmp_path / "env-cache"
    world = tiny(tmp_path).world(3, lazy=False)
    assert world.cache_path is not None and world.cache_path.parent == tmp_path / "env-cache"
    monkeypatch.delenv("HDPLAN_CACHE")
    assert default_cache_dir() == Path.home() / ".cache" / "hdplan"


def test_unwritable_cache_is_not_fatal(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory should be")
    world = tiny(tmp_path).world(3, lazy=False, cache_dir=blocker / "cache")
    assert world.cache_hit is False and world.occupancy().shape == (8, 8)


def test_progress_bar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tiny(tmp_path).world(3, lazy=False, cache_dir=tmp_path / "a", progress=True)
    assert "classifying tiny" in capsys.readouterr().err
    tiny(tmp_path).world(3, lazy=False, cache_dir=tmp_path / "b", progress=False)
    assert capsys.readouterr().err == ""


def test_resolution_too_big_for_memory(tmp_path: Path) -> None:
    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    with pytest.raises(InvalidOption, match=r"resolution 14 .* needs 4\.5 TiB.*use resolution <="):
        scene.world(14, lazy=False, cache_dir=tmp_path)
    lazy = scene.world(14, cache_dir=tmp_path)  # lazily it is fine
    assert lazy.shape == (16384,) * 3
    assert lazy.is_obs_many(np.array([[0, 0, 0]])).shape == (1,)
    with pytest.raises(InvalidOption, match="needs"):
        lazy.occupancy()


# -- the shipped no-path scene ------------------------------------------------------------


def free_components(path: Path, cache_dir: Path) -> tuple[np.ndarray, Cell, Cell]:
    """The 26-connected Free components of a scene's eagerly classified 32^3 grid (the
    reference: scipy's labelling), and its start and goal keyframes' cells."""
    scene = Scene.from_file(path)
    resolution = 5
    occ = scene.world(resolution, lazy=False, cache_dir=cache_dir).occupancy()
    labels, _ = ndimage.label(~occ, structure=np.ones((3, 3, 3)))
    start = scene.cell(scene.keyframe("start"), resolution)
    goal = scene.cell(scene.keyframe("goal"), resolution)
    return labels, start, goal


def test_no_path_scene_is_disconnected(tmp_path: Path) -> None:
    labels, start, goal = free_components(NO_PATH_SCENE, tmp_path)
    assert labels[start] > 0 and labels[goal] > 0
    assert labels[start] != labels[goal]
    # the goal's component is a small pocket: the upper arm threaded through the ring
    assert (labels == labels[goal]).sum() < 0.05 * labels.size < (labels == labels[start]).sum()


def test_other_scenes_connect_start_and_goal(tmp_path: Path) -> None:
    for path in SCENES:
        if path == NO_PATH_SCENE:
            continue
        labels, start, goal = free_components(path, tmp_path)
        assert labels[start] == labels[goal] > 0, path.name


def test_cell_centres_match_the_grid(tmp_path: Path) -> None:
    scene = tiny(tmp_path)
    world = scene.world(3, lazy=False, cache_dir=tmp_path)
    occ = world.occupancy()
    for cell in itertools.product(range(8), repeat=2):
        assert occ[cell] == scene.in_collision(world.config(cell)), cell
    lo, hi = scene.ranges[0]
    assert math.isclose(world.config((0, 0))[0], lo + (hi - lo) / 16)


def test_mesh_scene_key_does_not_depend_on_where_the_files_are(tmp_path: Path) -> None:
    """MuJoCo records a mesh scene's asset paths (absolute) in the model; the cache key
    and the model hash leave them out, so a moved checkout keeps its caches and its
    results' hashes. A changed mesh still changes them."""
    here = shutil.copytree(MODELS / "hd_arm", tmp_path / "a")
    there = shutil.copytree(MODELS / "hd_arm", tmp_path / "a much longer folder" / "b")
    a = Scene.from_file(here / "scene_mesh.xml")
    b = Scene.from_file(there / "scene_mesh.xml")
    assert bytes(a.model.paths) != bytes(b.model.paths)  # what MuJoCo records differs
    assert a.collision_model_bytes() == b.collision_model_bytes()
    assert a.world(3).cache_key() == b.world(3).cache_key()
    shutil.copy(there / "assets" / "boulder.stl", there / "assets" / "crystal.stl")
    c = Scene.from_file(there / "scene_mesh.xml")
    assert c.collision_model_bytes() != b.collision_model_bytes()


def test_model_without_paths_keeps_its_plain_bytes() -> None:
    """A scene with no asset file keeps the plain MJB (its cache keys are unchanged)."""
    s = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    buf = np.zeros(mujoco.mj_sizeModel(s._check_model), dtype=np.uint8)
    mujoco.mj_saveModel(s._check_model, None, buf)
    assert s.collision_model_bytes() == buf.tobytes()
