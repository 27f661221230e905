"""Dask for the dataset engine: the cluster, the tasks, the workers' recycling.

:func:`connect` gives a client of a ``LocalCluster`` started for the run (its
workers are processes under nannies, one task thread each: a worker renders
one frame at a time, with Dr.Jit's threads) or of an existing scheduler;
:func:`submit_all` submits one task per frame (:func:`raycga.datasets.frames.render_frame`)
and yields the results as they complete; :class:`RecycleWorkers` replaces a
worker process by a fresh one after a number of frames.

On a cluster of batch jobs (dask-jobqueue), start the cluster and pass its
scheduler's address::

    from dask_jobqueue import SLURMCluster          # or PBSCluster
    cluster = SLURMCluster(cores=8, processes=1, memory="16GB", walltime="04:00:00",
                           worker_extra_args=["--nthreads", "1"])
    cluster.scale(jobs=10)
    print(cluster.scheduler_address)      # raycga dataset M.toml --out DIR --scheduler ...

(one process per job with one task thread, so that a frame's render has the
job's cores; ``--threads-per-worker`` sets Dr.Jit's threads).  The jobs need
raycga installed and the dataset folder on a shared file system at the same
path.  Workers under nannies get Dask's ``MALLOC_TRIM_THRESHOLD_=65536``,
which slows the ground truth down (:data:`WORKER_CONFIG`); unset it in their
Dask configuration (``distributed: nanny: pre-spawn-environ:
MALLOC_TRIM_THRESHOLD_: null``), as the LocalCluster does.

The LocalCluster's own logging is silenced (a recycled worker's closing
logs errors that are none); ``RAYCGA_DASK_LOG=20`` (a ``logging`` level)
shows it.

This module is imported lazily by :mod:`raycga.datasets.engine`: importing
``distributed`` takes about a second, which no other command should pay.
"""
from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import secrets
import time
import traceback

import dask
from distributed import Client, LocalCluster, as_completed
from distributed.core import Status
from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import UsageError
from .frames import render_frame, rendered_frames

__all__ = ["TASK_PREFIX", "RecycleWorkers", "connect", "submit_all", "worker_sees"]

#: The keys of the frame tasks (the recycling plugin counts these).
TASK_PREFIX = "raycga-frame-"

#: Seconds a worker due for recycling waits for the client to take its results.
RECYCLE_WAIT = 60.0

#: Dask configuration of the LocalCluster's workers: glibc's own malloc
#: tuning instead of Dask's ``MALLOC_TRIM_THRESHOLD_=65536``, which, setting a
#: fixed mmap threshold, makes every large numpy array a fresh mapping and the
#: ground truth of a 1024^2 frame about 1.5 s slower (measured); the workers
#: are recycled instead (:class:`RecycleWorkers`).
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}

log = logging.getLogger("raycga.datasets")


class RecycleWorkers(WorkerPlugin):
    """Close a worker once it has rendered ``after`` frames; its nanny starts a
    fresh process in its place (the path of Dask's ``lifetime_restart``,
    :meth:`_recycle`).

    Counted are the frames the process rendered
    (:func:`raycga.datasets.frames.rendered_frames`), not the tasks.  The
    worker is paused at once (no further frame starts), finishes the frame it
    had begun, waits (up to :data:`RECYCLE_WAIT` seconds) until the client
    has taken its results, and closes; a result lost all the same (a client
    that did not answer) is computed again by another worker, which finds the
    frame complete on disk and returns it without rendering or counting it.
    A recycle costs a worker's start.  A worker without a nanny
    is left running, with a warning in its log."""

    name = "raycga-recycle-workers"

    def __init__(self, after: int):
        self.after = int(after)

    def setup(self, worker):
        self.worker = worker
        self.closing = False

    def transition(self, key, start, finish, *args, **kwargs):
        if finish != "memory" or self.closing or not str(key).startswith(TASK_PREFIX):
            return
        count = rendered_frames()
        if count < self.after:
            return
        self.closing = True
        if self.worker.nanny is None:
            log.warning("raycga: worker %s has no nanny: not recycled after %d frames",
                        self.worker.address, count)
            return
        self.worker.loop.add_callback(self._recycle, count)

    async def _recycle(self, count: int):
        """``Worker.close_gracefully(restart=True)``, but the worker stops
        starting tasks first (its status ``closing_gracefully`` at once, which,
        unlike ``paused``, the memory monitor leaves alone), finishes the frame
        under way and waits until the client has taken its results, so that
        none is lost with the process."""
        w = self.worker
        w.status = Status.closing_gracefully
        deadline = time.monotonic() + RECYCLE_WAIT
        while time.monotonic() < deadline and (
                w.state.executing or any(str(k).startswith(TASK_PREFIX) for k in w.data)):
            await asyncio.sleep(0.05)
        await w.scheduler.retire_workers(workers=[w.address], close_workers=False, remove=True,
                                         stimulus_id=f"raycga-recycle-{time.time()}")
        await w.close(nanny=False, reason=f"raycga: recycled after {count} frames")


def worker_sees(folder: str) -> bool:
    """Whether this process can write in ``folder`` (run on every worker)."""
    return os.path.isdir(folder) and os.access(folder, os.W_OK)


@contextlib.contextmanager
def connect(scheduler: str, workers: int):
    """A client of a LocalCluster of ``workers`` processes started here
    (``scheduler == "local"``; stopped at the end) or of the scheduler at
    ``scheduler`` (:class:`~raycga.errors.UsageError` if none answers within
    30 s)."""
    if scheduler == "local":
        quiet = int(os.environ.get("RAYCGA_DASK_LOG", logging.CRITICAL))
        with dask.config.set(WORKER_CONFIG), \
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                             dashboard_address=None, silence_logs=quiet) as cluster, \
                Client(cluster) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout=30)
    except (OSError, TimeoutError, ValueError) as e:
        raise UsageError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there "
                         f"({type(e).__name__}: {e})") from e
    try:
        yield client
    finally:
        client.close()


def submit_all(client, tasks, retries: int, recycle_after: int):
    """Submit one task per frame; yields ``(task, result)`` as they complete
    (a task that raised, after its retries, or whose workers died: a failed
    result with the cause).  Closing the generator cancels what is left."""
    if recycle_after:
        client.register_plugin(RecycleWorkers(recycle_after))
    token = secrets.token_hex(4)
    futures = {}
    for n, task in enumerate(tasks):
        f = client.submit(render_frame, task, key=f"{TASK_PREFIX}{token}-{n:07d}", pure=False,
                          retries=retries)
        futures[f.key] = (f, task)
    try:
        for f in as_completed([f for f, _ in futures.values()]):
            _, task = futures.pop(f.key)
            if f.status == "cancelled":
                continue
            if f.status == "error":
                exc, tb = f.exception(), f.traceback()
                result = {"frame_id": task["spec"]["frame_id"], "status": "failed",
                          "error": f"{type(exc).__name__}: {exc}",
                          "traceback": "".join(traceback.format_tb(tb)) if tb else ""}
            else:
                result = f.result()
            f.release()
            yield task, result
    finally:
        if futures:
            client.cancel([f for f, _ in futures.values()])
