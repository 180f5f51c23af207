"""A model's exact content as MJB bytes, without the asset paths MuJoCo records.

The cache keys of eager grids (:meth:`hdplan.MujocoWorld.cache_key`) and the model
hashes of results are made from :meth:`hdplan.Scene.collision_model_bytes`, which
is :func:`model_bytes_without_paths` of the scene's collision model: the same
bytes wherever the checkout is, since the assets' content is in the model itself.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

__all__ = ["model_bytes_without_paths"]

# mj_saveModel's header: five int32 (file id, sizeof(mjtNum), the count of size fields,
# MuJoCo's version, one more), then the model's size fields (nq, nv, ...) as int64, in
# the order of MjModel._all_fields. The layout is checked before it is relied on.
_MJB_SIZES_AT = 20
_MJB_SIZE_BYTES = 8
_PATH_SIZE_FIELDS = ("npaths", "nbuffer")


def model_bytes_without_paths(model: mujoco.MjModel) -> bytes:
    """A model's MJB bytes with its recorded asset paths cut out.

    The paths buffer is removed, the size fields its length changes (``npaths``,
    ``nbuffer``) zeroed and the assets' addresses into it (``mesh_pathadr``, ...) set
    to -1 in a copy. The header layout is checked against the model's own size fields
    first; where it does not hold (a future MuJoCo), or the paths are not found
    exactly once, the MJB is returned with the paths in (still exact, but then a mesh
    scene's bytes depend on where its files are).
    Models that record no path get their plain MJB, byte for byte.
    """
    paths = bytes(model.paths)
    if not paths.strip(b"\0"):
        return _mjb(model)
    fields = list(model._all_fields)
    model = copy.copy(model)  # deep: the caller's model keeps its addresses
    for name in fields:
        if name.endswith("_pathadr"):
            getattr(model, name)[:] = -1
    raw = _mjb(model)
    # Size fields that the paths' length changes (nbuffer: the padded in-memory size).
    sizes = [fields.index(f) for f in _PATH_SIZE_FIELDS if f in fields]
    if len(sizes) != len(_PATH_SIZE_FIELDS) or raw.count(paths) != 1:
        return raw
    n = max(sizes) + 1
    header = np.frombuffer(raw, dtype="<i8", count=n, offset=_MJB_SIZES_AT)
    if any(int(header[i]) != int(getattr(model, fields[i])) for i in range(n)):
        return raw
    cut = raw.find(paths)
    out = bytearray(raw)
    del out[cut : cut + len(paths)]
    for i in sizes:  # before the cut, so their offsets still hold
        at = _MJB_SIZES_AT + _MJB_SIZE_BYTES * i
        out[at : at + _MJB_SIZE_BYTES] = bytes(_MJB_SIZE_BYTES)
    return bytes(out)


def _mjb(model: mujoco.MjModel) -> bytes:
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()
