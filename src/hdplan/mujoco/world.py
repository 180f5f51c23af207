"""A MuJoCo scene's digital map as a :class:`hdplan.World`, lazy or eager, cached on disk.

Lazy worlds run a collision check for each cell they are asked about (the
:class:`hdplan.Sensor` in front caches the answers). Eager worlds classify the whole
grid at once with ``mujoco.batch.Batch`` on all cores and cache it on disk as a
compressed ``.npz``, keyed by a sha256 of everything that decides the answer: the
collision model's content (MJB bytes, margins applied), the planning joints and
their ranges, the resolution, the hold pose, the margin, the cell mode (centre or
certified), the MuJoCo version and the
cache format. A cache file whose key, shape or checksum does not match is rebuilt,
never used.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.batching import BATCH_SIZE, MEMORY_SHARE, physical_memory
from hdplan.errors import InvalidOption, TimeLimitReached
from hdplan.files import atomic_output, default_cache_dir, regular_file_or_none
from hdplan.grid import Cell
from hdplan.jointgrid import JointGrid, cell_centres
from hdplan.mujoco.cellmode import RULE, check_cells, check_certify_depth
from hdplan.mujoco.native import MAX_CELLS, CompiledChecker, check_batch, make_checker

if TYPE_CHECKING:
    from hdplan.mujoco.certify import Certifier
    from hdplan.mujoco.collision import CollisionModel

logger = logging.getLogger(__name__)

# Bump when the cache file's layout or the meaning of its contents changes.
CACHE_FORMAT = 1

# Seconds between progress lines when stderr is not a terminal (progress_lines).
PROGRESS_EVERY = 10.0


def _format_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError  # unreachable


class WorldScene(Protocol):
    """What a :class:`MujocoWorld` asks of its scene: a :class:`hdplan.Scene`, which
    makes its worlds (:meth:`hdplan.Scene.world`), so this module stands below it
    and names only what it uses."""

    @property
    def name(self) -> str: ...
    @property
    def path(self) -> Path | None: ...
    @property
    def hold(self) -> str | None: ...
    @property
    def joint_names(self) -> tuple[str, ...]: ...
    @property
    def margin(self) -> float: ...
    @property
    def collision(self) -> CollisionModel: ...
    def grid(self, resolution: int) -> JointGrid: ...
    def cell(self, q_rad: npt.ArrayLike, resolution: int, *, what: str = ...) -> Cell: ...
    def certifier(self) -> Certifier: ...
    def in_collision_many(self, q_rad: npt.ArrayLike) -> npt.NDArray[np.bool_]: ...
    def in_collision_unchecked(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]: ...


class MujocoWorld:
    """The digital map of a :class:`hdplan.Scene` on one grid.

    Build it with :meth:`hdplan.Scene.world`, or ``MujocoWorld(scene, scene.grid(l))``.

    Args:
      scene: The scene (:class:`WorldScene`): its grids, its cells' range check, its
        collision model and certifier.
      grid: The grid over the scene's planning joints, ``scene.grid(l)``.
      lazy: Check cells when asked (True), or classify the whole grid now (False).
      cache_dir: Directory of cached eager grids; default :func:`default_cache_dir`.
      progress: Progress bar while classifying the grid (tqdm, on stderr); default:
        only when stderr is a terminal.
      cells: ``"centre"`` (a cell is Obs when the arm collides at its centre) or
        ``"certified"`` (Obs unless the arm is collision free in the whole closed
        cell; see :mod:`hdplan.mujoco.certify`).
      certify_depth: Certified cells: how many times a cell that fails the
        certificate is split into its 2^m children before it is called Obs (default
        :func:`hdplan.mujoco.cellmode.default_certify_depth`; 0: never).

    Attributes:
      scene: The scene.
      grid: The grid.
      resolution: l.
      shape: (2**l,) * m.
      periodic: (m,) bool, the scene's continuous joints (circular axes).
      lazy: Whether cells are checked when asked.
      cells: The cell mode, ``"centre"`` or ``"certified"``.
      certify_depth: The refinement depth (certified cells; 0 for centre cells).
      extra_checks: Children of refined cells this world classified (certified cells).
      checks: Cells answered by :meth:`is_obs_many`, repeats included.
      classified: Configurations this world ran through MuJoCo (0 after a cache hit).
      cache_hit: Whether the eager grid came from the cache; None until classified.
      cache_path: The cache file of the eager grid; None until classified.
      cache_saved: Whether the classified grid was written to the cache.
      cache_error: Why it was not (the OS error), or None.
      progress_lines: Also report progress as a line every
        :data:`PROGRESS_EVERY` seconds when stderr is not a terminal (logs).

    Raises:
      InvalidOption: The grid is not one over the scene's planning joints, or an
        eager grid would not fit in memory (the message says how much it needs).
    """

    def __init__(
        self,
        scene: WorldScene,
        grid: JointGrid,
        *,
        lazy: bool = True,
        cache_dir: str | os.PathLike[str] | None = None,
        progress: bool | None = None,
        cells: str = "centre",
        certify_depth: int | None = None,
    ) -> None:
        if not isinstance(grid, JointGrid) or grid != scene.grid(grid.resolution):
            raise InvalidOption(
                f"grid must be the scene's grid over its planning joints, scene.grid(l), "
                f"got {grid!r}"
            )
        self.scene = scene
        self.grid = grid
        self.resolution = grid.resolution
        self.cells = check_cells(cells)
        depth = check_certify_depth(certify_depth, len(grid.shape))
        self.certify_depth = depth if self.cells == "certified" else 0
        self.extra_checks = 0
        if self.cells == "certified":
            scene.certifier()  # refuses, now, a model whose cells cannot be certified
        self.shape: tuple[int, ...] = grid.shape
        # Continuous joints are circular axes; hdplan.plan reads this (Problem.periodic).
        self.periodic: tuple[bool, ...] = grid.periodic
        self.lazy = lazy
        self.cache_dir = default_cache_dir() if cache_dir is None else Path(cache_dir)
        self.progress = progress
        self.checks = 0
        self.classified = 0
        self.cache_hit: bool | None = None
        self.cache_path: Path | None = None
        self.cache_saved = False
        self.cache_error: str | None = None
        self.progress_lines = False
        self._grid: npt.NDArray[np.bool_] | None = None
        # The centres' formula's parts, for is_obs_unchecked (jointgrid.cell_centres).
        self._lows = np.ascontiguousarray(grid.ranges[:, 0])
        self._size = np.ascontiguousarray(grid.cell_size)
        self._half = self._size / 2  # certified cells: half a cell's width [rad]
        self._checker: CompiledChecker | bool | None = False  # False: not made yet
        if not lazy:
            self.occupancy()

    @property
    def ncells(self) -> int:
        """Number of cells in the grid, (2**l)**m."""
        return math.prod(self.shape)

    def config(self, cell: Cell) -> npt.NDArray[np.float64]:
        """The configuration at a cell's centre, (m,) float [rad]."""
        return self.grid.centre(cell)

    def cell(self, q_rad: npt.ArrayLike, *, what: str = "configuration") -> Cell:
        """The cell containing a configuration [rad] (see :meth:`hdplan.Scene.cell`)."""
        return self.scene.cell(q_rad, self.resolution, what=what)

    # -- the World protocol ------------------------------------------------------------

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        """Classify cells (True = Obs: the arm collides at the cell's centre, or, with
        certified cells, somewhere in the cell).

        Args:
          cells: (n, m) int, in-grid cell indices.

        Returns:
          (n,) bool.
        """
        c = np.asarray(cells, dtype=np.intp).reshape(-1, len(self.shape))
        self.checks += len(c)
        if self._grid is not None:
            return np.asarray(self._grid[tuple(c.T)], dtype=bool)
        self.classified += len(c)
        return self._classify(self.grid.centres(c))

    def is_obs_unchecked(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        """:meth:`is_obs_many` for cells the caller has checked, (n, m) intp in the grid
        (the :class:`hdplan.world.UncheckedWorld` protocol): the same answers, without
        the checks that cost more than a lazy planner's one or two cells a call."""
        n = len(cells)
        self.checks += n
        if self._grid is not None:
            return np.asarray(self._grid[tuple(cells.T)], dtype=bool)
        self.classified += n
        checker = self._checker
        if isinstance(checker, CompiledChecker) and n > checker.ints[MAX_CELLS]:
            # a kernel's batch for the threads (hdplan.mujoco.native, "Threads")
            return check_batch(checker, cells)
        q = cell_centres(self._lows, self._size, cells)
        if self.cells == "centre":
            return self.scene.in_collision_unchecked(q)
        return self._classify(q)

    def compiled_checker(self) -> CompiledChecker | None:
        """MuJoCo's check of this world's cells for compiled code to call itself (the
        :class:`hdplan.world.CompiledWorld` protocol; :mod:`hdplan.mujoco.native`), or
        None: for an eager or certified world, or where it cannot be made and validated.
        It runs on an MjData of its own; whoever calls it reports its checks
        (:meth:`count_compiled`)."""
        if self._grid is not None or self.cells != "centre":
            return None
        if self._checker is False:
            self._checker = make_checker(self.scene.collision, self.grid)
        assert not isinstance(self._checker, bool)
        return self._checker

    def __getstate__(self) -> dict[str, object]:
        # The checker holds addresses of this process's MuJoCo structs: a copy (pickle,
        # deepcopy) makes its own when asked.
        state = self.__dict__.copy()
        state["_checker"] = False
        return state

    def count_compiled(self, n: int) -> None:
        """Count n cells checked by compiled code through :meth:`compiled_checker`."""
        self.checks += n
        self.classified += n

    def _classify(
        self, q: npt.NDArray[np.float64], deadline: float | None = None
    ) -> npt.NDArray[np.bool_]:
        if self.cells == "centre":
            return self.scene.in_collision_many(q)
        half = self._half
        certifier = self.scene.certifier()
        before = certifier.extra_checks
        try:  # a certified call can be long (refinement): it looks at the deadline itself
            obs = certifier.classify(q, half, depth=self.certify_depth, deadline=deadline)[1]
        finally:
            self.extra_checks += certifier.extra_checks - before
        return obs

    # -- eager classification ----------------------------------------------------------

    def occupancy(
        self,
        *,
        deadline: float | None = None,
        classify: Callable[[MujocoWorld], npt.NDArray[np.bool_]] | None = None,
    ) -> npt.NDArray[np.bool_]:
        """The whole grid, True = Obs, from the cache or classified now (and cached).

        Args:
          deadline: A ``time.perf_counter()`` value: stop classifying when it passes
            (the local batch only).
          classify: How to classify the grid on a cache miss, instead of the local
            batch (e.g. :func:`hdplan.sweeps.cluster.classify_on_cluster` on Dask workers);
            it must return the grid of this world's shape.

        Returns:
          (2**l,) * m bool, read-only.

        Raises:
          InvalidOption: The grid would not fit in memory.
          TimeLimitReached: The deadline passed before the grid was classified
            (nothing is cached; a later call starts again).
        """
        if self._grid is not None:
            return self._grid
        self.check_memory()
        key = self.cache_key()
        mode = "" if self.cells == "centre" else f"-{self.cells}-k{self.certify_depth}"
        path = self.cache_dir / f"{self.scene.name}-l{self.resolution}{mode}-{key[:16]}.npz"
        self.cache_path = path
        grid = _load(path, key, self.shape)
        self.cache_hit = grid is not None
        if grid is None:
            if classify is None:
                grid = self._classify_all(deadline)
            else:
                grid = np.asarray(classify(self), dtype=bool)
                if grid.shape != self.shape:
                    raise InvalidOption(f"classify returned shape {grid.shape}, not {self.shape}")
                self.classified += self.ncells
            self.cache_error = _save(path, key, grid)
            self.cache_saved = self.cache_error is None
        grid.flags.writeable = False
        self._grid = grid
        return grid

    def occupancy_by(self, deadline: float | None) -> npt.NDArray[np.bool_]:
        """:meth:`occupancy` under a deadline (the :class:`hdplan.world.TimedGridWorld`
        protocol, which an eager :class:`hdplan.Sensor` uses)."""
        return self.occupancy(deadline=deadline)

    def cache_key(self) -> str:
        """sha256 (hex) of everything that decides the eager grid."""
        s = self.scene.collision
        h = hashlib.sha256()
        for part in (
            f"hdplan-occupancy-v{CACHE_FORMAT}",
            f"mujoco-{mujoco.__version__}",
            "joints=" + ",".join(s.joint_names),
            f"resolution={self.resolution}",
            f"margin={s.margin!r}",
            f"cells={self.cells}",
            *((f"rule={RULE}", f"depth={self.certify_depth}") if self.cells != "centre" else ()),
        ):
            h.update(part.encode() + b"\0")
        h.update(np.ascontiguousarray(self.grid.ranges, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(s.hold_qpos, dtype="<f8").tobytes())
        h.update(s.model_bytes())
        return h.hexdigest()

    def check_memory(self, *, what: str = "an eager grid") -> None:
        """Raise InvalidOption when the eager grid would not fit in memory."""
        # The grid (1 byte a cell), its packed copy for the cache, and one chunk.
        need = self.ncells * (1 + 1 / 8) + BATCH_SIZE * 8 * (len(self.shape) + 2)
        phys = physical_memory()
        if phys is None or need <= MEMORY_SHARE * phys:
            return
        m = len(self.shape)
        fits = int(math.log2(MEMORY_SHARE * phys / (1 + 1 / 8)) // m)
        hint = (
            "or plan lazily (lazy=True with a sensor-based or lazy planner)"
            if what == "an eager grid"
            else f"or leave out {what}"
        )
        raise InvalidOption(
            f"{what} at resolution {self.resolution} ({self.shape[0]}^{m} = "
            f"{self.ncells:,} cells) needs {_format_bytes(need)}, more than "
            f"{MEMORY_SHARE:.0%} of this machine's {_format_bytes(phys)}: use resolution "
            f"<= {fits}, {hint}"
        )

    def _classify_all(self, deadline: float | None = None) -> npt.NDArray[np.bool_]:
        from tqdm.auto import tqdm

        tty = sys.stderr is not None and sys.stderr.isatty()
        show = tty if self.progress is None else self.progress
        lines = self.progress_lines and not tty and self.progress is not False
        t0 = last = time.perf_counter()
        n = self.ncells
        flat = np.empty(n, dtype=bool)
        desc = f"classifying {self.scene.name} at l={self.resolution}"
        with tqdm(
            total=n,
            unit="cfg",
            unit_scale=True,
            desc=desc,
            disable=not show,
            file=sys.stderr,
        ) as bar:
            # Under a deadline, smaller chunks, so that it is checked every ~0.05 s.
            chunk = BATCH_SIZE if deadline is None else BATCH_SIZE // 16
            for lo in range(0, n, chunk):
                hi = min(n, lo + chunk)
                cells = np.stack(np.unravel_index(np.arange(lo, hi), self.shape), axis=1)
                q = self.grid.centres(cells)
                flat[lo:hi] = self._classify(q, deadline)
                self.classified += hi - lo
                bar.update(hi - lo)
                now = time.perf_counter()
                if deadline is not None and now > deadline and hi < n:
                    raise TimeLimitReached(f"classified {hi:,} of {n:,} cells")
                if lines and now - last >= PROGRESS_EVERY:
                    last = now
                    sys.stderr.write(
                        f"{desc}: {hi:,}/{n:,} cells ({100 * hi / n:.0f}%), {now - t0:.0f} s\n"
                    )
                    sys.stderr.flush()
        return flat.reshape(self.shape)

    def __repr__(self) -> str:
        mode = "lazy" if self._grid is None else "eager"
        return (
            f"MujocoWorld({self.scene.name!r}, resolution={self.resolution}, "
            f"shape={self.shape}, {mode}, cells={self.cells!r}, checks={self.checks})"
        )


def _digest(bits: npt.NDArray[np.uint8]) -> str:
    return hashlib.sha256(bits.tobytes()).hexdigest()


def _load(path: Path, key: str, shape: tuple[int, ...]) -> npt.NDArray[np.bool_] | None:
    """The cached grid, or None when the file is missing, stale, corrupt or not a file.

    Nothing is read beyond what a cache file of this grid holds: the file must be
    a regular file (a FIFO there is skipped, never opened for reading), of at most
    the size such a file has, and each array's size in the archive and in its
    header is checked before it is decompressed (a zip bomb is refused unread).
    """
    if not os.path.lexists(path):
        return None
    n = math.prod(shape)
    try:
        arrays = _read_cache_arrays(path, nbits=(n + 7) // 8)
    except _CacheRefused as exc:
        logger.warning("cache file %s %s; classifying again", path, exc)
        return None
    except Exception as exc:  # a damaged file can fail in many ways: rebuild it
        logger.warning("cache file %s is unreadable (%s); classifying again", path, exc)
        return None
    try:
        bits = arrays["bits"]
        ok = (
            int(arrays["format"]) == CACHE_FORMAT
            and str(arrays["key"]) == key
            and tuple(int(x) for x in arrays["shape"]) == shape
        )
        ok = ok and bits.dtype == np.uint8 and bits.shape == ((n + 7) // 8,)
        ok = ok and str(arrays["sha256"]) == _digest(bits)
    except (KeyError, TypeError, ValueError):
        ok = False
    if not ok:
        logger.warning("cache file %s is stale or corrupt; classifying again", path)
        return None
    return np.unpackbits(bits, count=n).astype(bool).reshape(shape)


class _CacheRefused(Exception):
    """A cache file that is not read at all (not a file, too large)."""


#: What each member of a cache file may hold at most, besides ``bits`` [bytes].
_CACHE_SMALL = 4096
_NPY_HEADER = 1024


def _read_cache_arrays(path: Path, *, nbits: int) -> dict[str, npt.NDArray[Any]]:
    """The arrays of a cache file, every size checked before it is read."""
    import stat
    import zipfile

    limits = {
        "format.npy": _CACHE_SMALL,
        "key.npy": _CACHE_SMALL,
        "shape.npy": _CACHE_SMALL,
        "sha256.npy": _CACHE_SMALL,
        "bits.npy": nbits + _NPY_HEADER,
    }
    # Compressed, never larger than stored plus zip's headers.
    most_file = sum(limits.values()) + 64 * 1024 + nbits // 100
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise _CacheRefused("is not a regular file (skipped, left alone)")
    with os.fdopen(fd, "rb") as f:
        if st.st_size > most_file:
            raise _CacheRefused(
                f"is {st.st_size:,} bytes, more than the {most_file:,} a cache file of "
                "this grid has (not read)"
            )
        with zipfile.ZipFile(f) as z:
            infos = z.infolist()
            names = [i.filename for i in infos]
            if sorted(names) != sorted(limits):
                raise _CacheRefused(f"holds {names[:8]}, not a cache file's arrays (not read)")
            out: dict[str, npt.NDArray[Any]] = {}
            for info in infos:
                if info.file_size > limits[info.filename]:
                    raise _CacheRefused(
                        f"declares {info.filename} of {info.file_size:,} bytes, more than "
                        f"{limits[info.filename]:,} (not decompressed)"
                    )
                with z.open(info) as member:
                    data = member.read(limits[info.filename] + 1)
                out[info.filename[:-4]] = _npy_from_bytes(data, limit=limits[info.filename])
    return out


def _npy_from_bytes(data: bytes, *, limit: int) -> npt.NDArray[Any]:
    """An array from .npy bytes, its header's size checked against the bytes there."""
    import io

    if len(data) > limit:
        raise _CacheRefused(f"holds an array larger than {limit:,} bytes (not read)")
    buf = io.BytesIO(data)
    version = np.lib.format.read_magic(buf)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(buf)
    else:
        shape, _, dtype = np.lib.format.read_array_header_2_0(buf)
    if dtype.hasobject:
        raise _CacheRefused("holds an object array (not read)")
    need = math.prod(shape) * dtype.itemsize
    if need > len(data) - buf.tell():
        raise _CacheRefused(f"declares an array of {need:,} bytes in {len(data):,} (not read)")
    buf.seek(0)
    return np.asarray(np.lib.format.read_array(buf, allow_pickle=False))


def _save(path: Path, key: str, grid: npt.NDArray[np.bool_]) -> str | None:
    """Write the grid atomically; return None, or why it could not be written.

    A cache that cannot be written is only logged. The temporary file of a killed
    run is removed by the next write into the folder (:mod:`hdplan.files`).
    """
    kind = regular_file_or_none(path) if os.path.lexists(path) else None
    if kind is not None:
        why = f"{path} is {kind}, not a regular file; left alone"
        logger.warning("cannot write cache file %s (%s); continuing without it", path, why)
        return why
    bits = np.packbits(grid.reshape(-1))
    try:
        with atomic_output(path) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(
                f,
                format=np.int64(CACHE_FORMAT),
                key=np.str_(key),
                shape=np.asarray(grid.shape, dtype=np.int64),
                bits=bits,
                sha256=np.str_(_digest(bits)),
            )
    except OSError as exc:
        logger.warning("cannot write cache file %s (%s); continuing without it", path, exc)
        return str(exc)
    return None
