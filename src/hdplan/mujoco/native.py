"""MuJoCo's collision check called from compiled (numba) code, without Python.

A lazy planner's compiled loop (:mod:`hdplan.kernels.lazy`) can classify
the cells it meets itself, instead of returning to Python for each expansion's one
or two unknown cells: :meth:`hdplan.MujocoWorld.compiled_checker` hands it a
:class:`CompiledChecker`, and :func:`check_cells` runs exactly what
:meth:`hdplan.Scene.in_collision` runs: the planning joints' values written into
``qpos`` (every other joint at the hold pose), ``mj_kinematics``, ``mj_collision``,
and "collides" when ``ncon > 0``, on the scene's collision model.

How the compiled code reaches MuJoCo: the addresses of ``mj_kinematics`` and
``mj_collision`` come from the ``libmujoco`` the Python bindings loaded (ctypes,
``RTLD_NOLOAD``: that very library, never a second copy), those of the model and
the data from ``MjModel._address`` / ``MjData._address``; the kernels take them as
int64 data and call through two small LLVM intrinsics (:func:`call_model_data`,
:func:`load_int32`). A ctypes function object used inside a numba function would
be simpler to write but makes numba refuse its on-disk cache ("uses dynamic
globals"), so every process would compile the search loop again; with the
addresses as data the kernels stay cached.

``ncon`` is read from the mjData struct at a byte offset found once per process by
probing (:func:`ncon_offset`: the one int32 word of a scratch mjData that
``MjData.ncon`` reports when it is written), and a scene's first checker is
validated when it is made: its answers, and the word it reads, against the scene's
own check on seeded cells. Anything that does not hold (no library, no offset, a
disagreement) means no checker, and the planners ask the world through Python as
before.

Threads: a checker holds one MjData per thread (:func:`check_threads`: numba's
``NUMBA_NUM_THREADS``; one where that is 1, or where the grid's neighbourhood, the most
a kernel checks at once, is below :data:`hdplan.batching.THREADS_MIN_CELLS`), and
:func:`check_batch` checks a batch of at least that many cells (HD-I's 3^m - 1
neighbours in 5-D and up) on all of them at once (:func:`check_on_threads`: a numba
``prange`` over the threads, thread t taking cells t, t + T, t + 2T, ... on its own
MjData, no GIL); fewer cells, or one thread, stay in the plain loop on the first MjData
(:func:`check_cells`). The kernels call :func:`check_cells` only, and a checker with
threads sends them back to Python with a batch that large (``ints[MAX_CELLS]``): the
world then checks it through :func:`check_batch`
(:meth:`hdplan.MujocoWorld.is_obs_unchecked`). One return to Python per 6-D expansion
costs little beside 728 checks, and no kernel links the threaded loop: a first run of a
2-D or 3-D scene does not compile it (0.85 s of 10 s), and a warm one does not start
numba's threading layer. Each answer depends on its cell alone (the planning joints are
written, every other joint stays at the hold pose, nothing of the previous check is
read), so the answers, and the order the caller stores and counts them in, are those of
the one-thread loop. numba's threading layer runs the threads (omp where an OpenMP
runtime loads, else workqueue: that one is not safe for two Python threads checking at
once; tbb where installed); ``numba.set_num_threads`` lowers their number for the next
batch.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import os
import weakref
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
import numpy.typing as npt
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from hdplan.batching import THREADS_MIN_CELLS
from hdplan.jointgrid import JointGrid, cell_centres
from hdplan.kernels import cache as kernel_cache

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

if TYPE_CHECKING:
    import mujoco

    from hdplan.mujoco.collision import CollisionModel

# Entries of CompiledChecker.ints (after them: the planning joints' qpos addresses, or
# an array checker's strides; then, for MuJoCo's, each thread's MjData and qpos
# addresses, thread 0's those of DATA).
ENABLED, KINEMATICS, COLLISION, MODEL, DATA, NCON, MAX_CELLS, THREADS, MIN_CELLS, QADR = range(10)
# What ints[ENABLED] says: no checker, MuJoCo's check, a lookup in an occupancy array.
OFF, MUJOCO, ARRAY = 0, 1, 2

# Seeded cells each new checker is validated on.
VALIDATE = 64

_PROBE_XML = "<mujoco><worldbody><body><joint/><geom size='.1'/></body></worldbody></mujoco>"


@dataclasses.dataclass(frozen=True, eq=False)
class CompiledChecker:
    """What a kernel needs to check cells of one :class:`hdplan.MujocoWorld` itself.

    Attributes:
      ints: int64: ENABLED (1), the addresses of mj_kinematics, mj_collision, the
        model and the data, ncon's byte offset in the data, MAX_CELLS (more cells
        than this at once go back to Python, to :func:`check_batch`: a batch for the
        threads; none for a one-thread checker), THREADS
        (MjDatas, one per thread), MIN_CELLS (the smallest batch checked on several
        threads), the planning joints' qpos addresses, then per thread the
        addresses of its MjData and of that one's qpos.
      floats: float64: the grid's lows, then its cell sizes [rad] (a cell's centre
        is lows + (k + 0.5)·size, :func:`hdplan.jointgrid.cell_centres`).
      qpos: The data's qpos (a view into the mjData struct the kernel writes).
      occ: uint8, an array world's occupancy in C order (1 = Obs) for an ARRAY
        checker (:func:`array_checker`); one unused byte for MuJoCo's.
      owner: The MjModel and the MjDatas the addresses point into (kept alive here).
    """

    ints: npt.NDArray[np.int64]
    floats: npt.NDArray[np.float64]
    qpos: npt.NDArray[np.float64]
    occ: npt.NDArray[np.uint8]
    owner: tuple[object, ...] = dataclasses.field(repr=False)

    def __reduce_ex__(self, protocol: object) -> Any:
        raise TypeError(
            "a CompiledChecker holds addresses of this process's MuJoCo structs and cannot "
            "be pickled or copied; ask the world for one (MujocoWorld.compiled_checker())"
        )


# A kernel without a checker takes these (ENABLED = 0).
NO_CHECKER = CompiledChecker(
    ints=np.zeros(QADR, dtype=np.int64),
    floats=np.zeros(1),
    qpos=np.zeros(1),
    occ=np.zeros(1, dtype=np.uint8),
    owner=(),
)


def array_checker(occupancy: npt.NDArray[np.bool_]) -> CompiledChecker:
    """A checker that looks cells up in a boolean occupancy array (True = Obs), for the
    compiled loops on an array world (:class:`hdplan.world.ArrayWorld`): they then
    sense its cells without coming back to Python, one check each, as they would
    through :meth:`hdplan.world.World.is_obs_many`.

    Args:
      occupancy: (n1, ..., nm) bool; a C-contiguous array is read in place, any other
        is copied once.
    """
    occ = np.ascontiguousarray(occupancy, dtype=np.bool_)
    strides = np.cumprod((1, *occ.shape[:0:-1]), dtype=np.int64)[::-1]
    ints = np.zeros(QADR + occ.ndim, dtype=np.int64)
    ints[ENABLED] = ARRAY
    ints[MAX_CELLS] = np.iinfo(np.int64).max  # a lookup needs no batch
    ints[QADR:] = strides
    return CompiledChecker(
        ints=ints, floats=np.zeros(1), qpos=np.zeros(1), occ=occ.reshape(-1).view(np.uint8),
        owner=(occ,),
    )  # fmt: skip


@functools.cache
def _library() -> ctypes.CDLL | None:
    """The libmujoco the bindings loaded, or None where it cannot be found."""
    import mujoco  # here, not above: the planners import this module before a renderer

    folder = Path(mujoco.__file__).parent
    noload = getattr(os, "RTLD_NOLOAD", None)
    if noload is None:
        return None
    for pattern in ("libmujoco.so*", "libmujoco*.dylib"):
        for path in sorted(folder.glob(pattern)):
            try:
                lib = ctypes.CDLL(str(path), mode=noload | os.RTLD_LAZY)
            except OSError:
                continue
            lib.mj_version.restype = ctypes.c_int
            if lib.mj_version() == mujoco.mj_version():
                return lib
    return None


def _address(fn: Any) -> int:
    return int(ctypes.cast(fn, ctypes.c_void_p).value or 0)


# The info header before mjData's pointer fields is searched up to this many bytes
# (160,672 in MuJoCo 4.0.1, most of it solver statistics).
HEADER_LIMIT = 1 << 22


@functools.cache
def ncon_offset() -> int | None:
    """The byte offset of ``ncon`` in an mjData struct, or None unless it is found.

    On a scratch mjData: the ``qpos`` pointer field is located (the int64 word that
    holds ``data.qpos``'s address; the info header ends there), every int32 word of
    the header is set to its own index + a tag, ``MjData.ncon`` read (it tells which
    word it reads), and the header restored. The word must then read back a second
    value written into it alone."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(_PROBE_XML)
    d = mujoco.MjData(m)
    base, qpos = int(d._address), int(d.qpos.ctypes.data)
    end = None
    for lo in range(0, HEADER_LIMIT, 512):  # 64 words at a time: never past the field
        words = np.ctypeslib.as_array((ctypes.c_int64 * 64).from_address(base + lo))
        hit = np.flatnonzero(words == qpos)
        if len(hit):
            end = lo + 8 * int(hit[0])
            break
    if end is None:
        return None
    header = np.ctypeslib.as_array((ctypes.c_int32 * (end // 4)).from_address(base))
    saved = header.copy()
    tag = 1 << 28
    header[:] = tag + np.arange(len(header), dtype=np.int32)
    index = d.ncon - tag
    header[:] = saved
    if not 0 <= index < len(header):
        return None
    header[index] = 0x2A5B3C4D
    again = d.ncon
    header[index] = saved[index]
    return 4 * index if again == 0x2A5B3C4D else None


def check_threads() -> int:
    """The threads (and MjDatas) a new checker checks a large batch on: numba's
    ``NUMBA_NUM_THREADS`` (by default the CPUs this process may run on; hdplan
    refuses a value below 1), 1 where that is 1."""
    return max(1, int(numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]


def make_checker(
    scene: CollisionModel, grid: JointGrid, threads: int | None = None
) -> CompiledChecker | None:
    """A checker for cells of ``grid`` (the scene's) on MjDatas of its own at the
    scene's hold pose, one per thread (``threads``, default :func:`check_threads`),
    validated against the scene's check on the scene's first checker (None when
    anything does not hold). By default a grid whose neighbourhood (3^m - 1 cells,
    the most a kernel checks at once) is below the threshold gets one thread."""
    import mujoco

    if threads is None:
        threads = check_threads() if 3**grid.ndim - 1 >= THREADS_MIN_CELLS else 1

    lib, off = _library(), ncon_offset()
    if lib is None or off is None:
        return None
    model = scene.collision_model
    datas = []
    for _ in range(max(1, threads)):
        d = mujoco.MjData(model)
        if scene.hold_key >= 0:
            mujoco.mj_resetDataKeyframe(model, d, scene.hold_key)
        else:
            mujoco.mj_resetData(model, d)
        q = d.qpos
        if not (q.flags.c_contiguous and q.flags.writeable and q.dtype == np.float64):
            return None
        datas.append(d)
    data, qpos = datas[0], datas[0].qpos
    per_thread = [a for d in datas for a in (d._address, d.qpos.ctypes.data)]
    ints = np.asarray(
        [MUJOCO, _address(lib.mj_kinematics), _address(lib.mj_collision), model._address,
         data._address, off, THREADS_MIN_CELLS - 1 if len(datas) > 1 else np.iinfo(np.int64).max,
         len(datas), THREADS_MIN_CELLS,
         *scene.qpos_adr.tolist(), *per_thread], dtype=np.int64,
    )  # fmt: skip
    lows, size = grid.ranges[:, 0], grid.cell_size
    checker = CompiledChecker(
        ints=ints,
        floats=np.ascontiguousarray(np.concatenate([lows, size]), dtype=np.float64),
        qpos=qpos,
        occ=NO_CHECKER.occ,
        owner=(model, *datas),
    )
    key = (off, len(datas) > 1)
    ok = _VALIDATED.get(scene, {}).get(key)
    if ok is None:  # once per scene: what it validates is the model's and the library's
        rng = np.random.default_rng(VALIDATE)
        cells = rng.integers(0, grid.cells_per_axis, size=(VALIDATE, grid.ndim))
        ok = _agrees(checker, scene, data, cells)
        _VALIDATED.setdefault(scene, {})[key] = ok
    return checker if ok else None


# Per scene: whether its checkers passed validation, per ncon offset (one per process)
# and whether they have several threads.
_VALIDATED: weakref.WeakKeyDictionary[CollisionModel, dict[tuple[int, bool], bool]] = (
    weakref.WeakKeyDictionary()
)


def _agrees(
    checker: CompiledChecker,
    scene: CollisionModel,
    data: mujoco.MjData,
    cells: npt.NDArray[np.int64],
) -> bool:
    """Whether the checker's answers, and the ncon word it reads after each, match the
    scene's own check (:meth:`hdplan.Scene.in_collision_unchecked`) and ``data.ncon``;
    with several threads, also its answers on all of them at once."""
    n, m = cells.shape
    # bool answers, as HD-I's kernel passes them: the default plan then compiles (on a
    # first run) and loads one specialisation of check_cells, not two.
    out = np.zeros(n, dtype=np.bool_)
    address = int(checker.ints[DATA] + checker.ints[NCON])
    for i in range(n):
        check_cells(
            checker.ints, checker.floats, checker.qpos, checker.occ, cells[i : i + 1], 1, out[i:]
        )
        if ctypes.c_int32.from_address(address).value != data.ncon:
            return False
    want = scene.in_collision_unchecked(cell_centres(checker.floats[:m], checker.floats[m:], cells))
    if not np.array_equal(out, want):
        return False
    threads = int(checker.ints[THREADS])
    if threads > 1:
        both = np.zeros(n, dtype=np.bool_)
        check_on_threads(checker.ints, checker.floats, cells, n, both, threads)
        return bool(np.array_equal(both, want))
    return True


# -- compiled parts -------------------------------------------------------------------


@intrinsic
def call_model_data(typingctx, fn, model, data):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Call the C function at address fn as ``void fn(const mjModel*, mjData*)``."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def load_int32(typingctx, address):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The int32 at an address."""
    sig = types.int32(types.int64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.load(builder.inttoptr(args[0], ir.IntType(32).as_pointer()))

    return sig, codegen


@intrinsic
def store_float64(typingctx, address, value):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Write the float64 value at an address."""
    sig = types.void(types.int64, types.float64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        builder.store(args[1], builder.inttoptr(args[0], ir.DoubleType().as_pointer()))
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, nogil=True, parallel=True)
def check_on_threads(ints, floats, cells, n, out, threads):  # type: ignore[no-untyped-def]  # pragma: no cover
    """:func:`check_cells` for a MuJoCo checker on ``threads`` threads (at most
    ints[THREADS]): thread t checks cells t, t + threads, ... on the t-th MjData."""
    m = cells.shape[1]
    fk, fc, model, off = ints[KINEMATICS], ints[COLLISION], ints[MODEL], ints[NCON]
    base = QADR + m
    for t in numba.prange(threads):
        data, qp = ints[base + 2 * t], ints[base + 2 * t + 1]
        for i in range(t, n, threads):
            for a in range(m):
                store_float64(
                    qp + 8 * ints[QADR + a], floats[a] + (cells[i, a] + 0.5) * floats[m + a]
                )
            call_model_data(fk, model, data)
            call_model_data(fc, model, data)
            out[i] = load_int32(data + off) > 0


def check_batch(checker: CompiledChecker, cells: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """Whether the arm collides at the centre of each cell, (n, m) int in the grid: a
    batch of ``ints[MIN_CELLS]`` cells or more, on a checker with threads, on
    min(its threads, ``numba.get_num_threads()``) of them (:func:`check_on_threads`),
    else :func:`check_cells`. The same answers either way (each depends on its cell
    alone); the threaded loop is compiled, or loaded, on its first batch."""
    c = np.ascontiguousarray(cells, dtype=np.int64)
    n = len(c)
    out = np.zeros(n, dtype=np.bool_)
    ints = checker.ints
    if n >= ints[MIN_CELLS] and ints[THREADS] > 1:
        threads = min(int(ints[THREADS]), numba.get_num_threads())
        if threads > 1:
            check_on_threads(ints, checker.floats, c, n, out, threads)
            return out
    check_cells(ints, checker.floats, checker.qpos, checker.occ, c, n, out)
    return out


@numba.njit(cache=True, nogil=True)
def check_cells(ints, floats, qpos, occ, cells, n, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[i] = whether the arm collides at the centre of cells[i] (i < n; out bool or int):
    :meth:`hdplan.Scene.in_collision` at :func:`hdplan.jointgrid.cell_centres`; for an
    ARRAY checker, whether cells[i] is Obs in ``occ``. A MuJoCo checker checks them
    on its first MjData, one cell after another (:func:`check_batch` threads a batch)."""
    m = cells.shape[1]
    if ints[ENABLED] == ARRAY:
        for i in range(n):
            key = 0
            for a in range(m):
                key += cells[i, a] * ints[QADR + a]
            out[i] = occ[key] != 0
        return
    fk, fc, model, data = ints[KINEMATICS], ints[COLLISION], ints[MODEL], ints[DATA]
    ncon = data + ints[NCON]
    for i in range(n):
        for a in range(m):
            qpos[ints[QADR + a]] = floats[a] + (cells[i, a] + 0.5) * floats[m + a]
        call_model_data(fk, model, data)
        call_model_data(fc, model, data)
        out[i] = load_int32(ncon) > 0
