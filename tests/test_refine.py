"""The learned path (refine=True): the shortest path through the cells the robot
sensed as Free, checked against a Dijkstra on that known-Free subgraph."""

from __future__ import annotations

import time

import numpy as np
import pytest

import hdplan
from hdplan.planners.base import Problem
from hdplan.planners.hdi import plan_hdi
from hdplan.planners.refine import refine_path, with_refined_path
from hdplan.result import PlanResult
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld
from reference import pick_free, random_map
from torus_reference import torus_length

TOL = 1e-6


class RecordingWorld:
    """An array world that remembers every cell it was asked about (the robot's knowledge)."""

    def __init__(self, occ: np.ndarray) -> None:
        self.occ = occ
        self.asked = np.zeros(occ.shape, dtype=bool)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(int(n) for n in self.occ.shape)

    def is_obs_many(self, cells: np.ndarray) -> np.ndarray:
        idx = tuple(np.asarray(cells, dtype=np.intp).reshape(-1, self.occ.ndim).T)
        self.asked[idx] = True
        return self.occ[idx]


CASES = [
    ("hdi", (30, 30), (False, False), True),
    ("hdi", (30, 30), (False, False), False),
    ("hdi", (10, 10, 10), (False, False, False), True),
    ("hdi", (24, 24), (True, True), True),
    ("class1", (30, 30), (False, False), True),
    ("class1", (24, 24), (True, False), False),
    ("bf", (30, 30), (False, False), True),
]


@pytest.mark.parametrize(("planner", "shape", "periodic", "cc"), CASES)
def test_refined_path_is_dijkstra_on_the_known_free_cells(planner, shape, periodic, cc):
    rng = np.random.default_rng(7)
    solved = 0
    for _ in range(12):
        occ = random_map(rng, shape, 0.3 if len(shape) == 2 else 0.2)
        s, g = pick_free(rng, occ)
        world = RecordingWorld(occ)
        r = hdplan.plan(world, s, g, planner=planner, corner_cutting=cc, periodic=periodic,
                        refine=True)  # fmt: skip
        if not r.success:
            assert r.P_refined is None and r.refined_path == ()
            continue
        solved += 1
        known_obs = occ | ~world.asked  # unknown cells may not be used
        ref = torus_length(known_obs, periodic, s, g, cc)
        assert r.P_refined is not None
        assert r.P_refined == pytest.approx(ref, abs=TOL)
        assert r.P_refined <= r.P + TOL
        path = r.refined_path
        assert path[0] == s and path[-1] == g
        assert all(world.asked[c] and not occ[c] for c in path)
        plain = hdplan.plan(occ, s, g, planner=planner, corner_cutting=cc, periodic=periodic)
        assert plain.checks == r.checks  # refinement senses nothing new
    assert solved >= 6


def test_refined_path_survives_json():
    occ = np.zeros((20, 20), dtype=bool)
    occ[5:15, 10] = True
    r = hdplan.plan(occ, (10, 2), (10, 18), planner="hdi", refine=True)
    assert r.success and r.P_refined is not None
    back = PlanResult.from_dict(r.to_dict())
    assert back.P_refined == r.P_refined and back.refined_path == r.refined_path
    assert "P_refined" in r.summary()


def test_without_refine_nothing_is_reported():
    r = hdplan.plan(np.zeros((8, 8), dtype=bool), (0, 0), (7, 7), planner="hdi")
    assert r.P_refined is None and r.refined_path == ()
    assert r.to_dict()["P_refined"] is None


def test_cspace_view_draws_the_learned_path():
    """The C-space picture shows the learned path (dashed) only when given one."""
    from hdplan.render import render_cspace

    occ = np.zeros((12, 12, 12), dtype=bool)
    occ[4:8, 4:8, :] = True
    r = hdplan.plan(occ, (2, 2, 6), (9, 9, 6), planner="hdi", refine=True)
    assert r.success and r.refined_path
    kw = {"path_cells": r.path, "visited_cells": r.visited, "figsize": (4.0, 4.0), "dpi": 100}
    magenta = (1.0, 0.0, 1.0)  # a colour nothing else in the picture has
    plain = render_cspace(occ, refined_color=magenta, **kw)
    drawn = render_cspace(
        occ, refined_cells=r.refined_path, periodic=(True, False, False), refined_color=magenta,
        **kw,
    )  # fmt: skip

    def count(img):
        return int(((img[..., 0] > 200) & (img[..., 1] < 60) & (img[..., 2] > 200)).sum())

    assert count(drawn) > 20 and count(plain) == 0


def test_huge_grid_refines_through_the_fallback_index():
    """Over 2^62 cells (int64 linear indices would overflow) the learned path still works."""

    class Huge:
        shape = (1 << 21,) * 3  # 2^63 cells

        def is_obs_many(self, cells):
            c = np.asarray(cells).reshape(-1, 3)
            return (c[:, 0] == 5) & (c[:, 1] < 8)  # a wall at x = 5 up to y = 8

    r = hdplan.plan(Huge(), (2, 2, 2), (9, 2, 2), planner="hdi", refine=True)
    assert r.success and r.P_refined is not None and r.P_refined <= r.P + TOL


def test_the_learned_path_stops_at_the_deadline():
    """Under a time limit the learned path is looked for only until it: a deadline
    already past leaves the result as it was (no learned path), none finds it."""
    occ = np.zeros((40, 40), dtype=bool)
    occ[5:35, 20] = True
    problem = Problem(occ.shape, (20, 2), (20, 38), True)
    sensor = Sensor(ArrayWorld(occ))
    assert not sensor.is_obs(problem.start)  # as hdplan.plan checks it before planning
    r = plan_hdi(problem, sensor)
    assert r.success
    assert refine_path(problem, sensor, deadline=time.perf_counter() - 1.0) == ()
    assert with_refined_path(r, problem, sensor, deadline=time.perf_counter() - 1.0) == r
    found = with_refined_path(r, problem, sensor, deadline=time.perf_counter() + 60.0)
    assert found.P_refined is not None and found.P_refined <= r.P + TOL
    assert refine_path(problem, sensor) == found.refined_path


@pytest.mark.parametrize(
    ("shape", "periodic", "cc"),
    [
        ((40, 40), (False, False), True),
        ((40, 40), (False, False), False),
        ((24, 24), (True, True), True),
        ((15, 3, 9), (False, True, False), False),
        ((12, 12, 12), (False, False, False), True),
        ((7, 6, 7, 6), (True, False, False, True), True),
        ((5, 5, 5, 5, 5), (False,) * 5, False),
    ],
)
def test_compiled_learned_path_is_the_python_loops(shape, periodic, cc):
    """refine_path(compiled=True) against its Python twin (compiled=False): the same
    path, cell for cell, on seeded maps; with a deadline generous and one past (both
    loops read the clock first at pop CLOCK_EVERY: a shorter search still ends)."""
    from hdplan.planners.base import Problem
    from hdplan.sensing import Sensor

    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(10):
        occ = random_map(rng, shape, 0.25)
        s, g = pick_free(rng, occ)
        problem = Problem(
            shape=shape, start=s, goal=g, corner_cutting=cc,
            periodic=periodic if any(periodic) else (),
        )  # fmt: skip
        sensor = Sensor(hdplan.ArrayWorld(occ), periodic=problem.periodic)
        assert not sensor.is_obs(s) and not sensor.is_obs(g)  # as plan() checks them
        r = hdplan.PLANNERS["hdi"].run(problem, sensor)
        if not r.success:
            continue
        compared += 1
        want = refine_path(problem, sensor, compiled=False)
        assert want and refine_path(problem, sensor) == want
        later = time.perf_counter() + 60.0
        assert refine_path(problem, sensor, deadline=later) == want
        past = time.perf_counter() - 1.0
        gave_up = refine_path(problem, sensor, deadline=past)
        assert gave_up == refine_path(problem, sensor, deadline=past, compiled=False)
        assert gave_up in ((), want)
    assert compared >= 5
