"""Fig. 10 C-space view: visited cells show even under a dense path, and the close-up panel."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import rgb_to_hsv

import hdplan.render as hr
from hdplan.render.cspace import _closeup_box


def _ball_map(n: int) -> np.ndarray:
    idx = np.indices((n, n, n)).transpose(1, 2, 3, 0)
    return np.asarray(np.linalg.norm(idx - (n - 1) / 2, axis=-1) < n / 4)


def _orange(image: np.ndarray) -> np.ndarray:
    """Pixels of the visited cells' orange, translucent on white (hue 22-45 deg, bright)."""
    hsv = rgb_to_hsv(image.astype(float) / 255.0)
    hue = hsv[..., 0] * 360
    return (hue > 22) & (hue < 45) & (hsv[..., 1] > 0.3) & (hsv[..., 2] > 0.8)


def test_visited_cells_show_under_a_dense_path_and_in_the_closeup() -> None:
    """A path through every visited cell (as HD-I's nearly is) still leaves them visible."""
    occ = _ball_map(32)
    # A back-and-forth sweep over a 6 x 6 patch, plus visited cells off the path.
    path = [(x, y if x % 2 == 0 else 5 - y, 3) for x in range(6) for y in range(6)]
    visited = [*path, *[(x, y, 4) for x in range(6) for y in range(6)]]
    plain = hr.render_cspace(occ, path_cells=path, figsize=(4, 3.5), dpi=60)
    image = hr.render_cspace(
        occ, path_cells=path, visited_cells=visited, figsize=(4, 3.5), dpi=60, closeup=True
    )
    assert image.shape == (210, 480, 3)  # two panels of 240 x 210
    assert _orange(plain).sum() == 0
    left, right = image[:, :240], image[:, 240:]
    assert _orange(left).sum() > 30
    assert _orange(right).sum() > 4 * _orange(left).sum()  # the close-up is larger
    # No cells, no close-up: one panel.
    assert hr.render_cspace(occ, figsize=(4, 3.5), dpi=60, closeup=True).shape == (210, 240, 3)


def test_closeup_box_holds_every_cell_inside_the_grid() -> None:
    shape = (64, 32, 16)
    rng = np.random.default_rng(7)
    for _ in range(50):
        lo = rng.integers(0, shape, size=3)
        cells = np.clip(lo + rng.integers(0, 6, size=(20, 3)), 0, np.array(shape) - 1)
        box = _closeup_box(shape, cells.astype(float), np.zeros((0, 3)))
        assert box is not None
        b0, b1 = box
        assert np.all(b0 >= 0) and np.all(b1 <= shape)
        assert np.all(cells >= b0) and np.all(cells < b1)
        assert np.all(b1 - b0 >= np.minimum(8, shape))
    assert _closeup_box(shape, np.zeros((0, 3)), np.zeros((0, 3))) is None
