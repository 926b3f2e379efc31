"""``local`` backend: the simulation core in-process, worker processes in parallel.

With one worker the flights run in the calling process, on a thread of its own so
that ``submit`` does not block (``evaluate`` always runs here: one flight is not worth
a worker's start-up). With more, a pool of
``spawn``-started processes (no fork: the parent may hold threads, torch or rich
state) each set up once, all of them by ``start()`` before the campaign's clock runs,
and then fly requests; the compiled kernel comes from
numba's on-disk cache, which the parent fills first so workers never compile
concurrently. A worker that dies (killed, out of memory) breaks the pool: the
pool is rebuilt and the evaluations it had in flight are retried, up to
``max_attempts`` times each, before they are reported as failed.

``submit_batch`` hands a population to the workers in one call each (contiguous slices),
every candidate flown by the same evaluation as a single request, so the numbers are
identical. Campaigns submit one flight per call: measured side by side
(``benchmarks/bench_campaign_local.py``), batches were not faster here, because the
hand-off and the campaign loop are ~3 % of an evaluation's CPU and a slice waits for its slowest flights.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from sitl.process_env import one_blas_thread
from tuner.backends.base import Backend, EvalRequest, EvalResult, EvalSetup

_WORKER_SETUP: EvalSetup | None = None


def _worker_init(setup: EvalSetup, ready=None) -> None:
    global _WORKER_SETUP
    _WORKER_SETUP = setup
    import sitl  # noqa: F401  (configures the numba cache directory before numba loads)

    warm_up(setup)  # load the compiled kernels once, up front (from the cache the parent filled)
    if ready is not None:  # the first pool: no worker takes a task before all are set up
        try:
            ready.wait(timeout=120.0)
        except threading.BrokenBarrierError:
            pass


def _worker_ready() -> int:
    return os.getpid()


def _worker_eval(req: EvalRequest) -> EvalResult:
    return _evaluate_here(_WORKER_SETUP, req)


def _worker_check(values: dict, vehicle, criteria, deficit_above):
    from tuner.backends.evaluation import quick_readiness

    return quick_readiness(values, vehicle, criteria, deficit_above)


def _worker_eval_batch(reqs: list[EvalRequest]) -> list[EvalResult]:
    # One hand-off for a slice of a population, each candidate flown by the same evaluation as one request.
    return [_evaluate_here(_WORKER_SETUP, r) for r in reqs]


def _evaluate_here(setup: EvalSetup, req: EvalRequest) -> EvalResult:
    from tuner.backends.evaluation import evaluate_in_process

    c0 = time.thread_time()
    res = evaluate_in_process(setup, req)
    res.cpu_s = time.thread_time() - c0
    return res


def warm_up(setup: EvalSetup) -> None:
    """Compile (or load from numba's cache) every kernel an evaluation runs, by scoring a few steps here.

    Done in the parent before any worker starts, so the workers find the cache filled
    and never compile the same functions side by side.
    """
    import sitl  # noqa: F401
    from sitl.sim.simulation import Simulation

    from tuner.scoring import noise_source

    sim = Simulation(vehicle=setup.vehicle, params=setup.fixed_params or None, seed=setup.seed, wind=setup.wind)
    sim.step(4)
    noise_source.source_swl_dB(sim.record())


class LocalBackend(Backend):
    name = "local"

    def __init__(self, setup: EvalSetup, *, workers: int = 1, max_attempts: int = 3) -> None:
        super().__init__(setup, workers=max(1, int(workers)))
        self.max_attempts = int(max_attempts)
        self._pool: ProcessPoolExecutor | None = None
        self._thread: ThreadPoolExecutor | None = None  # one worker: flights in this process, off the caller's thread
        self._lock = threading.Lock()
        self._started = False

    def start(self) -> None:
        """Load the kernels here, then (with several workers) start them all and wait until each is set up."""
        if self._started:
            return
        warm_up(self.setup)
        if self.workers > 1:
            # Start-up (spawn, imports, kernels from the cache) happens before the campaign's clock runs.
            ready = mp.get_context("spawn").Barrier(self.workers)
            pool = self._pool = self._new_pool(ready)
            try:
                for f in [pool.submit(_worker_ready) for _ in range(self.workers)]:
                    f.result()
            except BrokenProcessPool:
                self._replace_pool(pool)  # a worker died starting: the evaluations retry on a new pool
        self._started = True

    def evaluate(self, req: EvalRequest) -> EvalResult:
        """One evaluation, synchronously, in this process (no worker start-up for a single flight)."""
        self.start()
        return _evaluate_here(self.setup, req)

    def _new_pool(self, ready=None) -> ProcessPoolExecutor:
        one_blas_thread()  # the spawned workers inherit this process's environment
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                   initializer=_worker_init, initargs=(self.setup, ready))

    def submit(self, req: EvalRequest) -> Future:
        self.start()
        if self.workers > 1:
            with self._lock:
                if self._pool is None:
                    self._pool = self._new_pool()
        if self._pool is None:
            with self._lock:
                if self._thread is None:
                    self._thread = ThreadPoolExecutor(1, thread_name_prefix="local-eval")
            return self._thread.submit(self.evaluate, req)
        outer: Future = Future()
        self._dispatch(req, outer, attempt=1, t0=time.perf_counter())
        return outer

    def submit_check(self, values: dict, vehicle, criteria, deficit_above: float | None) -> Future:
        """The quick check on the workers, as the flights (with one worker: on its thread, after the flights
        queued there). A check whose worker dies is flown again on a new pool, up to ``max_attempts`` times,
        then here: it is a deterministic still-air flight, so wherever it flies it reads the same."""
        self.start()
        args = (values, vehicle, criteria, deficit_above)
        if self.workers <= 1:
            with self._lock:
                if self._thread is None:
                    self._thread = ThreadPoolExecutor(1, thread_name_prefix="local-eval")
            return self._thread.submit(_worker_check, *args)
        outer: Future = Future()
        self._dispatch_check(args, outer, 1)
        return outer

    def _dispatch_check(self, args: tuple, outer: Future, attempt: int) -> None:
        with self._lock:
            if self._pool is None:
                self._pool = self._new_pool()
            pool = self._pool

        def again() -> None:
            self._replace_pool(pool)
            if attempt < self.max_attempts:
                self._dispatch_check(args, outer, attempt + 1)
                return
            try:
                outer.set_result(_worker_check(*args))
            except BaseException as exc:  # noqa: BLE001 - reaches the campaign as the check's own failure
                outer.set_exception(exc)

        try:
            inner = pool.submit(_worker_check, *args)
        except (BrokenProcessPool, RuntimeError):
            return again()

        def done(f: Future) -> None:
            try:
                out = f.result()
            except BrokenProcessPool:
                return again()
            except BaseException as exc:  # noqa: BLE001
                outer.set_exception(exc)
                return
            outer.set_result(out)

        inner.add_done_callback(done)

    def submit_batch(self, reqs: list[EvalRequest]) -> list[Future]:
        """Several evaluations in one worker call per worker: contiguous slices of ``reqs``.

        Each candidate is flown exactly as by :meth:`submit` (results bit-identical); what a
        batch saves is the per-flight hand-off. A slice whose worker dies is retried one
        request at a time, as :meth:`submit` would."""
        self.start()
        if self.workers <= 1 or len(reqs) <= 1:
            return [self.submit(r) for r in reqs]
        with self._lock:
            if self._pool is None:
                self._pool = self._new_pool()
            pool = self._pool
        t0 = time.perf_counter()
        outers = [Future() for _ in reqs]
        bounds = [round(k * len(reqs) / self.workers) for k in range(self.workers + 1)]
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            if hi > lo:
                self._dispatch_slice(pool, reqs[lo:hi], outers[lo:hi], t0)
        return outers

    def _dispatch_slice(self, pool, reqs, outers, t0: float) -> None:
        try:
            inner = pool.submit(_worker_eval_batch, reqs)
        except (BrokenProcessPool, RuntimeError):
            self._replace_pool(pool)
            for r, o in zip(reqs, outers):
                self._retry(r, o, 1, t0, "worker pool broke")
            return

        def done(f: Future) -> None:
            try:
                results = f.result()
            except BrokenProcessPool:
                self._replace_pool(pool)
                for r, o in zip(reqs, outers):
                    self._retry(r, o, 1, t0, "a worker process died mid-evaluation")
                return
            except BaseException as exc:  # noqa: BLE001
                for o in outers:
                    o.set_exception(exc)
                return
            for res, o in zip(results, outers):
                o.set_result(res)

        inner.add_done_callback(done)

    def _dispatch(self, req: EvalRequest, outer: Future, attempt: int, t0: float) -> None:
        with self._lock:
            pool = self._pool
        try:
            inner = pool.submit(_worker_eval, req)
        except (BrokenProcessPool, RuntimeError):
            self._replace_pool(pool)
            return self._retry(req, outer, attempt, t0, "worker pool broke")

        def done(f: Future) -> None:
            try:
                res = f.result()
            except BrokenProcessPool:
                self._replace_pool(pool)
                self._retry(req, outer, attempt, t0, "a worker process died mid-evaluation")
                return
            except BaseException as exc:  # noqa: BLE001
                outer.set_exception(exc)
                return
            res.attempts = attempt
            outer.set_result(res)

        inner.add_done_callback(done)

    def _retry(self, req, outer, attempt, t0, why: str) -> None:
        if attempt >= self.max_attempts:
            outer.set_result(EvalResult.failure(req, f"{why} ({attempt} attempts)", time.perf_counter() - t0, attempt))
            return
        self._dispatch(req, outer, attempt + 1, t0)

    def _replace_pool(self, broken: ProcessPoolExecutor) -> None:
        with self._lock:
            if self._pool is broken and self._pool is not None:
                broken.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()

    def worker_pids(self) -> list[int]:
        """PIDs of the live worker processes (for tests that kill one)."""
        pool = self._pool
        return [] if pool is None else [p.pid for p in getattr(pool, "_processes", {}).values()]

    def close(self) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
            thread, self._thread = self._thread, None
        for ex in (pool, thread):
            if ex is not None:
                ex.shutdown(wait=True, cancel_futures=True)
        self._started = False
