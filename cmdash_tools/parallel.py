"""Frames on every core, or on a Dask cluster: the one home of `--workers N` / `--dask ADDRESS`.

A per-frame command describes its work as two plain top-level functions (so that a worker process or
a Dask worker can import them by name):

    init(*args) -> state      loads what every frame needs once per worker: the image set's index,
                              the tables, the core objects (Segmenter, correction, renderer). `args`
                              are small and picklable: paths and parameters, never pixels.
    work(state, i) -> result  frame i's result: an array, a dict, bytes; whatever the command writes.

and gathers the results in frame order:

    with map_frames(n, init, args, work, workers=w, dask=addr, label="segmenting") as results:
        for i, r in results:          # i = 0 .. n-1, in order, whatever the spread
            ...write r...

Why this shape: only a chunk's frame indices go to a worker and only the results come back, so
nothing is pickled per frame but its index (the worker reads the frame file itself) and its result;
the core objects stay inside each worker; the caller writes the outputs itself, in frame order, into
its temporary output, so the bytes written do not depend on how the frames were spread.

Failure: the first failing frame in frame order (the one the one-worker run would stop at) raises
its DataError (naming its file) in the caller; the other workers are stopped and the caller's atomic
output is never renamed into place, so nothing is written. Ctrl-C: workers ignore SIGINT, the caller
gets KeyboardInterrupt, terminates every worker process (or cancels every Dask task), and the
caller's temporary output is removed on the way out.

Starting early: `map_frames(None, init, None, work, workers=N).start()` starts the N worker processes
(each imports init's and work's modules) before the caller has read its inputs; `.given(n, args)` then
names the frames and init's args, and iterating runs them. The caller's reading overlaps the pool's start.

`workers=1` (and no `dask`) runs everything in the calling process, with the same functions.
Worker processes are started with "spawn" (no fork of a parent that may hold OpenCV's or the core's
threads); each imports cmdash_tools once, so a pool costs about a second to start.
"""

from __future__ import annotations

import math
import os
import pickle
import signal
import threading
import uuid
from typing import Any, Callable, Iterator

from .errors import DataError

CHUNKS_PER_WORKER = 4       # enough chunks that a slow chunk does not leave the other workers idle
MAX_CHUNK = 64              # frames; bounds what one lost task re-does and the gather's buffer
MIN_FRAMES_PER_WORKER = 16  # by default (every core), no more workers than one per this many frames


def default_workers() -> int:
    """Every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:          # not Linux
        return max(1, os.cpu_count() or 1)


def chunks(n: int, parts: int, max_chunk: int = MAX_CHUNK) -> list[range]:
    """Frame indices 0..n-1 in consecutive chunks: about CHUNKS_PER_WORKER per worker, at most max_chunk."""
    if n <= 0:
        return []
    size = max(1, min(max_chunk, math.ceil(n / max(1, parts * CHUNKS_PER_WORKER))))
    return [range(a, min(n, a + size)) for a in range(0, n, size)]


# --- worker side --------------------------------------------------------------------------------------------

_LOCAL = threading.local()      # a Dask worker may run tasks in several threads: one state per thread


def _state(token: str, init: Callable, args: tuple):
    """This worker's state for the run `token`: built by init(*args) on the first chunk, then kept."""
    if getattr(_LOCAL, "token", None) != token:
        _LOCAL.token, _LOCAL.state = None, None     # drop an earlier run's tables before loading these
        _LOCAL.state = init(*args)
        _LOCAL.token = token
    return _LOCAL.state


def run_chunk(token: str, init: Callable, args: tuple, work: Callable, frames: range) -> list:
    """One chunk on a worker: the results of work(state, i) for i in `frames`, in order."""
    st = _state(token, init, args)
    return [work(st, i) for i in frames]


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; only the parent acts on it (it terminates the pool).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_start(modules: tuple) -> None:
    """A worker process's first steps: SIGINT ignored, then the modules of `init` and `work` imported
    (the second or so a spawned interpreter needs before its first frame, while the caller reads its inputs)."""
    import importlib

    _ignore_sigint()
    for m in modules:
        importlib.import_module(m)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _run_chunk_packed(job):
    return run_chunk(*job)


# --- caller side --------------------------------------------------------------------------------------------

class FrameResults:
    """(i, result) for every frame in order; a context manager that stops every worker on exit."""

    def __init__(self, n: int | None, init: Callable, args: tuple | None, work: Callable, workers: int | None = None,
                 dask: str | None = None):
        self.n = None if n is None else int(n)
        self.init, self.args, self.work = init, None if args is None else tuple(args), work
        self.dask = dask
        self.explicit = workers is not None
        self.workers = default_workers() if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError("workers must be at least 1")
        self.token = uuid.uuid4().hex
        self._pool = None
        self._client = None
        self._futures: list = []
        self._check_picklable()

    def _check_picklable(self) -> None:
        if self.dask is None and self.workers == 1:
            return
        try:
            pickle.dumps((self.init, self.args, self.work))
        except Exception as e:         # a programming error, not bad data
            raise TypeError(f"init, args and work must be picklable top-level objects: {e}") from None

    def __len__(self) -> int:
        return self.n or 0

    def start(self) -> "FrameResults":
        """Start the workers now (before the frames and args are known: see `given`), so that their
        interpreters start and import while the caller reads its inputs. Processes start only when their
        number does not depend on the frames' (--workers N, N > 1); a Dask client connects."""
        if self.dask is not None:
            if self._client is None:
                self._client = connect(self.dask)
        elif self.explicit and self.workers > 1 and self._pool is None:
            self._pool = self._new_pool(self.workers if self.n is None else self._parts())
        return self

    def given(self, n: int, args: tuple) -> "FrameResults":
        """The frame count and init's args, when they were not known at construction (start first)."""
        self.n, self.args = int(n), tuple(args)
        self._check_picklable()
        return self

    def _new_pool(self, parts: int):
        import multiprocessing as mp

        # The workers start with SIGINT ignored (a disposition survives exec), so a Ctrl-C while they import
        # gives no tracebacks from them: only this process acts on it, by terminating the pool.
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            modules = tuple(dict.fromkeys((self.init.__module__, self.work.__module__)))
            return mp.get_context("spawn").Pool(parts, initializer=_worker_start, initargs=(modules,))
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)

    @property
    def mode(self) -> str:
        """How the frames are spread: "serial", "processes N" or "dask ADDRESS"."""
        if self.dask is not None:
            return f"dask {self.dask}"
        return "serial" if self._parts() == 1 else f"processes {self._parts()}"

    def _parts(self) -> int:
        if self.explicit:
            return max(1, min(self.workers, self.n))
        # By default a worker is started only for every MIN_FRAMES_PER_WORKER frames: starting one costs
        # about a second, a small set is done sooner in this process.
        return max(1, min(self.workers, self.n // MIN_FRAMES_PER_WORKER))

    def __iter__(self) -> Iterator[tuple[int, Any]]:
        if self.n is None or self.args is None:
            raise TypeError("the frame count and args are not given yet (FrameResults.given)")
        if self.n == 0:
            return iter(())
        if self.dask is not None:
            return self._iter_dask()
        if self._parts() == 1:
            return self._iter_serial()
        return self._iter_pool()

    def _iter_serial(self):
        st = self.init(*self.args)
        for i in range(self.n):
            yield i, self.work(st, i)

    def _iter_pool(self):
        parts = self._parts()
        jobs = [(self.token, self.init, self.args, self.work, c) for c in chunks(self.n, parts)]
        if self._pool is None:
            self._pool = self._new_pool(parts)
        for c, res in zip(jobs, self._pool.imap(_run_chunk_packed, jobs)):
            yield from zip(c[4], res)
        self._pool.close()

    def _iter_dask(self):
        if self._client is None:
            self._client = connect(self.dask)
        client = self._client
        threads = max(1, sum(client.nthreads().values()))
        for k, c in enumerate(chunks(self.n, threads)):
            self._futures.append(client.submit(run_chunk, self.token, self.init, self.args, self.work, c,
                                               key=f"cmdash-frames-{self.token}-{k:06d}", pure=False))
        for c, f in zip(chunks(self.n, threads), self._futures):
            yield from zip(c, f.result())

    def close(self) -> None:
        """Stop every worker (a no-op after a complete run)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
        if self._client is not None:
            try:
                if self._futures:
                    self._client.cancel(self._futures, force=True)
            finally:
                self._client.close()
                self._client = None
                self._futures = []

    def __enter__(self) -> "FrameResults":
        return self

    def __exit__(self, et, ev, tb) -> None:
        self.close()


def map_frames(n: int, init: Callable, args: tuple, work: Callable, workers: int | None = 1,
               dask: str | None = None) -> FrameResults:
    """Frame i's work(init(*args), i) for i in 0..n-1, in frame order (see the module's docstring).

    workers: processes on this machine (None: every core, but no more than one per MIN_FRAMES_PER_WORKER
    frames; 1: in this process; N: N processes, at most one per frame). dask: the address of a
    running `distributed` scheduler (e.g. tcp://10.0.0.5:8786); then `workers` is ignored and the
    cluster's workers run the chunks.
    """
    return FrameResults(n, init, args, work, workers=workers, dask=dask)


def connect(address: str):
    """A `distributed.Client` for a running scheduler, or DataError naming the address."""
    try:
        from distributed import Client
    except ImportError:
        raise DataError(address, "--dask needs dask and distributed: pip install -e \".[dask]\"") from None
    try:
        return Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise DataError(address, f"cannot reach the Dask scheduler ({e})") from None
