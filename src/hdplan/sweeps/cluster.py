"""Dask distributed: the client a sweep or a classification runs on, and eager grids on it.

:func:`dask_client` gives a ``distributed.Client``: one given by the caller, one
connected to a running scheduler (``--scheduler tcp://host:8786``), or a
``LocalCluster`` of worker processes on this machine (one thread each; as many as
the usable cores unless told). :func:`classify_on_cluster` classifies a scene's
whole grid in chunks on the workers, each worker with its own copy of the model,
and assembles the same grid the local batch gives (``MujocoWorld.occupancy``
stores it in the disk cache).

Workers import hdplan: on a cluster of other machines, install it there too (the
same version and the same scene files at the same paths).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption, SceneError

if TYPE_CHECKING:
    from distributed import Client

    from hdplan.mujoco.world import MujocoWorld

#: Cells one worker classifies per task when classifying a grid.
CHUNK = 1 << 17


def usable_cores() -> int:
    """CPUs this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


# The address schemes a scheduler on another process or machine is reached by.
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def check_scheduler(address: str) -> str:
    """A Dask scheduler's address, checked before any work: ``[SCHEME://]HOST:PORT``.

    ``inproc://`` lives inside one process and ``ucx://`` needs UCX, so both are
    refused with the rest.

    Raises:
      InvalidOption: Not such an address (the message gives an example).
    """
    example = "e.g. --scheduler tcp://10.0.0.5:8786 (tls://, ws:// and wss:// also work)"
    text = address.strip() if isinstance(address, str) else ""
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme.lower() not in SCHEDULER_SCHEMES:
        raise InvalidOption(
            f"--scheduler {address!r}: {scheme}:// is not an address Dask reaches a "
            f"scheduler by from here; {example}"
        )
    host, colon, port = rest.rpartition(":")
    if not (colon and host and port.isascii() and port.isdigit() and 0 < int(port) < 65536):
        raise InvalidOption(f"--scheduler {address!r} is not HOST:PORT; {example}")
    return text


@contextlib.contextmanager
def dask_client(
    *,
    client: Client | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
) -> Iterator[Client]:
    """A Dask client: the one given, one on ``scheduler``, or a new ``LocalCluster``.

    Args:
      client: Use this client (it is not closed here).
      scheduler: Address of a running scheduler, e.g. ``tcp://10.0.0.5:8786``.
      workers: LocalCluster: worker processes (default: the usable cores).

    Raises:
      InvalidOption: Both scheduler and workers given, workers < 1, or no scheduler
        answers at the address.
    """
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise InvalidOption("give either --scheduler ADDRESS or --workers N, not both")
        scheduler = check_scheduler(scheduler)
        try:
            c = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise InvalidOption(
                f"no Dask scheduler answers at {scheduler!r} ({exc}); start one with "
                "'dask scheduler' and workers with 'dask worker ADDRESS'"
            ) from None
        with c:
            yield c
        return
    n = usable_cores() if workers is None else workers
    if n < 1:
        raise InvalidOption(f"--workers must be >= 1, got {n}")
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: several sweeps may run at once
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


# Per worker process: cache key -> the scene, loaded once.
_SCENES: dict[str, Any] = {}


def _scene_for(spec: dict[str, Any]) -> Any:
    # Local: hdplan.mujoco.world and hdplan.mujoco.scene import mujoco, which reads MUJOCO_GL once.
    from hdplan.mujoco.scene import Scene
    from hdplan.mujoco.world import MujocoWorld

    key = spec["key"]
    if key not in _SCENES:
        scene = Scene.from_file(
            spec["path"], joints=spec["joints"], hold=spec["hold"], margin=spec["margin"]
        )
        got = MujocoWorld(
            scene,
            scene.grid(spec["resolution"]),
            lazy=True,
            cells=spec.get("cells", "centre"),
            certify_depth=spec.get("certify_depth"),
        ).cache_key()
        if got != key:
            raise SceneError(
                f"the scene {spec['path']} on this worker differs from the client's "
                "(another model, joints, hold pose, margin or MuJoCo version): install "
                "the same files and versions on every worker"
            )
        _SCENES.clear()
        _SCENES[key] = scene
    return _SCENES[key]


def classify_chunk(spec: dict[str, Any], lo: int, hi: int) -> npt.NDArray[np.bool_]:
    """Cells lo..hi-1 (flat, C order) of a scene's grid, True = Obs (runs on a worker)."""
    # Local: hdplan.mujoco.world imports mujoco, which reads MUJOCO_GL once.
    from hdplan.mujoco.world import MujocoWorld

    scene = _scene_for(spec)
    world = MujocoWorld(
        scene,
        scene.grid(spec["resolution"]),
        lazy=True,
        cells=spec.get("cells", "centre"),
        certify_depth=spec.get("certify_depth"),
    )
    cells = np.stack(np.unravel_index(np.arange(lo, hi), world.shape), axis=1)
    return np.asarray(world.is_obs_many(cells))


def classify_on_cluster(
    world: MujocoWorld, client: Client, *, chunk: int = CHUNK, progress: bool | None = None
) -> npt.NDArray[np.bool_]:
    """The whole grid of a scene, classified in chunks on the cluster's workers.

    Each worker loads the scene from its file (once) and checks that its cache key
    matches the client's, so every chunk is classified on the same model. The
    result is the grid :meth:`MujocoWorld.occupancy` classifies locally, bit for bit.

    Raises:
      SceneError: The scene has no file (workers rebuild it from one).
    """
    from distributed import as_completed
    from tqdm.auto import tqdm

    s = world.scene
    if s.path is None:
        raise SceneError("a scene classified on a cluster must come from an MJCF file")
    spec = {
        "path": str(s.path),
        "joints": list(s.joint_names),
        "hold": s.hold,
        "margin": s.margin,
        "resolution": world.resolution,
        "shape": list(world.shape),
        "cells": world.cells,
        "certify_depth": world.certify_depth if world.cells == "certified" else None,
        "key": world.cache_key(),
    }
    n = math.prod(world.shape)
    flat = np.empty(n, dtype=bool)
    bounds = [(lo, min(n, lo + chunk)) for lo in range(0, n, chunk)]
    spec_future = client.scatter(spec, broadcast=True)
    futures = {
        client.submit(classify_chunk, spec_future, lo, hi, pure=False): (lo, hi)
        for lo, hi in bounds
    }
    show = sys.stderr.isatty() if progress is None else progress
    with tqdm(
        total=n,
        unit="cfg",
        unit_scale=True,
        disable=not show,
        file=sys.stderr,
        desc=f"classifying {s.name} at l={world.resolution} on the cluster",
    ) as bar:
        for fut in as_completed(list(futures)):
            lo, hi = futures[fut]
            part = fut.result()
            if part.shape != (hi - lo,):
                raise InvalidOption(f"a worker returned {part.shape} cells for {hi - lo}")
            flat[lo:hi] = part
            bar.update(hi - lo)
            fut.release()
    return flat.reshape(world.shape)
