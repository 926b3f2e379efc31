"""The campaign loop: ask -> evaluate in parallel -> tell, with budgets, history, checkpoints and resume.

The run directory and its checkpoints are :mod:`tuner.runs.run_dir`'s, the history
:mod:`tuner.runs.history`'s, the end of a session (summary, best flights, run.rrd)
:mod:`tuner.campaign.summary`'s. A history line holds ``index`` (the candidate id),
``params``, ``x`` (unit cube), ``cost``, ``terms``, ``raw``, ``metrics``,
``wall_s`` (the evaluation), ``t_s`` (campaign clock when it finished, summed
over sessions), ``ok``, ``error``, ``attempts`` (and ``retried``, why each earlier attempt was flown
again, when there was one); a multi-objective run's also
``objectives``, ``violation``, ``generation`` and ``hypervolume`` (of the front of
every evaluation in the history so far, :mod:`tuner.objectives.spec`), a robust one's
``per_seed`` (:mod:`tuner.objectives.robust`).

No evaluation is lost or repeated across a kill: candidates are checkpointed as
pending *before* they are flown (after every ask, and when a session ends), and
each result is in the history *before* it is told. On resume, pending candidates already in the history are told from it,
the others are flown; a torn last history line is cut off and flown again. Under the readiness constraint a
generational optimizer's results reach the history once their quick check is decided, which waits for the whole
generation's flights (:mod:`tuner.campaign.check_order`): a kill flies again those not decided yet.
Costs are told in candidate-id order, so a resumed run continues exactly as an
uninterrupted one (for every optimizer with one worker; for the generational
ones, GWO, PSO, GA and CMA-ES, with any number of workers).

The loop reads time only through the injected ``clock`` (seconds, monotonic) and
``now`` (the summary's timestamp), so tests can drive time budgets.
"""
from __future__ import annotations

import math
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path

from tuner.campaign.config import CampaignConfig
from tuner.campaign.readiness import told_cost
from tuner.errors import TunerError
from tuner.runs.history import HistoryWriter, cost_of, verify_history
from tuner.runs.run_dir import RunDir, read_config_snapshot
from tuner.campaign.best_params import write_best_params
from tuner.campaign.summary import finish


class Campaign:
    """One run of one optimizer on one campaign config, in ``run_dir``.

    ``resume=True`` continues the run found there (its ``campaign.json``);
    otherwise the directory must be new or empty. ``clock``: monotonic seconds
    (budgets, ``t_s``); ``now``: the wall-clock time the summary states.
    """

    def __init__(self, cfg: CampaignConfig, run_dir: Path, *, resume: bool = False, progress: bool = True,
                 write_rrd: bool = True, clock=time.perf_counter, now=None, cpu_clock=time.process_time,
                 verifier=None) -> None:
        self.cfg = cfg
        self.dir = RunDir(run_dir, resume=resume)
        self.paths = self.dir.paths
        self.resume = resume
        self.show_progress = progress
        self.write_rrd = write_rrd
        self.clock, self.now, self.cpu_clock = clock, now, cpu_clock
        self.verifier = verifier  # the readiness check (tuner.campaign.readiness.default_verifier when None)
        self.space = cfg.space()
        self.objectives = cfg.objective_spec()  # None: single-objective
        self.sessions = 1
        self._backend = None

    @classmethod
    def resume_from(cls, run_dir: Path, **overrides) -> "Campaign":
        """A campaign continuing ``run_dir``; ``overrides`` may change budget, workers, backend, connect."""
        snap = read_config_snapshot(Path(run_dir))
        kwargs = {k: overrides.pop(k) for k in ("progress", "write_rrd", "clock", "now", "cpu_clock", "verifier")
                  if k in overrides}
        source = str(Path(run_dir) / "campaign.json")
        cfg = CampaignConfig.from_snapshot(snap, source).with_overrides(**overrides)
        return cls(cfg, Path(run_dir), resume=True, **kwargs)

    def backend(self):
        """The run's one backend, made on first call (its configuration checked, nothing started yet)."""
        if self._backend is None:
            from tuner.backends import make_backend

            self._backend = make_backend(self.cfg.backend, self.cfg.eval_setup(), workers=self.cfg.workers,
                                         connect=self.cfg.connect)
            if self.cfg.flight_seeds or self.cfg.robust_vehicles:
                from tuner.objectives.robust import RobustBackend

                self._backend = RobustBackend(self._backend, self.cfg.flight_seeds, self.cfg.aggregate,
                                              vehicles=self.cfg.robust_vehicles or None)
        return self._backend

    def check_dir(self) -> None:
        """Refuse a directory this run can't use (before anything is written; a resumed one verified)."""
        self.dir.check()
        if self.resume:
            self._verified()

    def _verified(self):
        """(checkpoint, history entries, the last line's sum) of the run to resume, checked against each other.

        The history must be the one the checkpoint was written with (its line count and chained
        sum), and every line written after it a result of a candidate it has out (asked, not told).
        """
        ck = self.dir.read_checkpoint()
        state = ck["optimizer"]
        if state.get("name") != self.cfg.optimizer or state.get("dim") != self.space.dim:
            raise TunerError(f"{self.paths.checkpoint}: optimizer {state.get('name')!r} over {state.get('dim')!r} "
                             f"parameters; the run's campaign.json says {self.cfg.optimizer!r} over {self.space.dim}")
        n = ck["history_lines"]
        history, chain = verify_history(self.paths.history, n, ck["history_sum"])
        pending = _pending_points(state, self.paths.checkpoint)
        for k, e in enumerate(history[n:], start=n + 1):
            if not _same_point(e.get("x"), pending.get(e["index"])):
                raise TunerError(f"{self.paths.history}:{k}: evaluation #{e['index']} is not a candidate the "
                                 f"checkpointed optimizer has out")
        return ck, history, chain

    # -- run -------------------------------------------------------------------------------------
    def run(self) -> dict:
        """Run until the budget is spent or the optimizer stops; returns the summary (also in summary.json)."""
        backend = self.backend()
        self.dir.acquire(self.cfg.to_snapshot())
        try:
            opt, wall0, history = self._open()
            writer = self._writer
            status = "running"
            stop_reason = None
            try:
                with backend:
                    loop = _Loop(self, opt, backend, writer, history, wall0)
                    try:
                        stop_reason = loop.run()
                        status = "finished"
                    except KeyboardInterrupt:
                        status = "interrupted"
                        stop_reason = "interrupted (resume with --resume)"
                    finally:
                        loop.close()
                        self.checkpoint(opt, loop.wall_s())
                    summary = finish(self.cfg, self.space, self.paths, loop.history, backend, status=status,
                                     tracker=loop.tracker,
                                     stop_reason=stop_reason, wall_s=loop.wall_s(), sessions=self.sessions,
                                     write_rrd=self.write_rrd, now=self.now, cpu_s=loop.cpu_s(),
                                     verifier=self.verifier)
            finally:
                writer.close()
                opt.close()
        finally:
            self.dir.release()
        if status == "interrupted":
            raise KeyboardInterrupt
        return summary

    # -- optimizer and checkpoints ------------------------------------------------------------------
    def _optimizer_options(self) -> dict:
        opts = self.cfg.options_for_optimizer()
        if self.cfg.budget_evaluations is not None:
            opts.setdefault("budget", self.cfg.budget_evaluations)
        if self.objectives is not None:
            opts["n_objectives"] = len(self.objectives.objectives)
        return opts

    def _open(self):
        """(optimizer, campaign clock so far, history): new, or restored and checked against each other."""
        from tuner.optimizers import make_optimizer

        if not self.resume:
            opt = make_optimizer(self.cfg.optimizer, self.space.dim, self.cfg.seed, warm_start=self.space.warm_start,
                                 **self._optimizer_options())
            self.sessions = 1
            self._writer = HistoryWriter(self.paths.history)
            self.checkpoint(opt, 0.0)
            return opt, 0.0, []
        ck, history, chain = self._verified()
        opt = self._restored(ck["optimizer"])
        verify_history(self.paths.history, ck["history_lines"], ck["history_sum"], repair=True)  # cut a torn tail
        self.sessions = ck["sessions"] + 1
        self._writer = HistoryWriter(self.paths.history, lines=len(history), chain=chain)
        return opt, ck["wall_s"], history

    def _restored(self, state: dict):
        """The checkpoint's optimizer; one that does not fit this campaign is refused with one line."""
        from tuner.optimizers import OptimizerError, restore_optimizer

        try:
            return restore_optimizer(state)
        except (OptimizerError, KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise TunerError(f"{self.paths.checkpoint}: not an optimizer state this tuner can continue "
                             f"({type(exc).__name__}: {exc})") from None

    def checkpoint(self, opt, wall_s: float) -> None:
        self.dir.write_checkpoint(opt.state_dict(), wall_s, self.sessions, self._writer.lines, self._writer.chain)

    def write_best_params(self, entry: dict) -> None:
        """The best so far, while the search runs: unverified, so not best.params when the readiness rule is on."""
        from tuner.campaign.readiness import UNVERIFIED_FILE

        path = self.paths.root / UNVERIFIED_FILE if self.cfg.verify.get("enabled") else None
        write_best_params(self.cfg, self.space, self.paths, entry, path=path)


def _pending_points(state: dict, where) -> dict:
    """Candidate id -> point of the candidates an optimizer state has out (asked, not told)."""
    import numpy as np

    try:
        ids = np.asarray(state["pending_ids"], dtype=np.int64).reshape(-1)
        xs = np.asarray(state["pending_x"], dtype=float).reshape(len(ids), int(state["dim"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise TunerError(f"{where}: damaged optimizer state ({type(exc).__name__}: {exc})") from None
    return {int(i): x for i, x in zip(ids, xs)}


def _same_point(logged, x) -> bool:
    """A history line's ``x`` is exactly candidate point ``x`` (None: no such candidate)."""
    if x is None or not isinstance(logged, list) or len(logged) != len(x):
        return False
    return all(isinstance(a, (int, float)) and not isinstance(a, bool) and float(a) == float(b)
               for a, b in zip(logged, x))


class _Loop:
    """The ask/evaluate/tell loop of one session (see the module docstring for the ordering rules)."""

    def __init__(self, campaign: Campaign, opt, backend, writer: HistoryWriter, history: list[dict], wall0: float):
        self.c = campaign
        self.cfg = campaign.cfg
        self.opt = opt
        self.backend = backend
        self.writer = writer
        self.history = history
        self.wall0 = max([wall0] + [float(e.get("t_s") or 0.0) for e in history])
        self.clock = campaign.clock
        self.t_start = self.clock()
        self.cpu_clock = campaign.cpu_clock
        self.cpu_start = self.cpu_clock()
        self.eval_cpu_s = 0.0
        self.done_ids = {int(e["index"]) for e in history}
        from tuner.campaign.readiness import quick_check_needed, search_constraint_on

        self.constrained = search_constraint_on(self.cfg)  # single objective: the penalised value is told
        self.quick = quick_check_needed(self.cfg)  # the quick check runs (the penalty, or a `flyable` constraint)
        self.best = min((told_cost(e) for e in history), default=math.inf)
        self.bounds: dict[int, float | None] = {}  # candidate id -> the bound its quick check was given
        # Under the penalty the quick checks of what one ask handed out (a generational optimizer's whole
        # generation) wait for all of its flights and go in the order of their plain costs
        # (tuner.campaign.check_order): the same leaders, fewer and shorter checks.
        self.ordered = self.constrained
        self.open_checks: list = []  # GenerationChecks of the asks out, oldest first
        self.check_of: dict = {}  # candidate id -> its GenerationChecks
        self.flown: dict[int, tuple] = {}  # candidate id -> (candidate, result): flown, its check not resolved
        self.checking: dict = {}  # check future -> candidate id
        self._check_threads = None  # where the backend has no workers here to check on: threads of this process
        self._progress = None
        self.tracker = None
        self.generation: dict[int, int] = {}  # candidate id -> generation (multi-objective runs)
        if campaign.objectives is not None:
            from tuner.objectives.spec import Tracker

            self.tracker = Tracker(campaign.objectives, campaign.cfg.source or "campaign")
            self.tracker.replay(history)

    def wall_s(self) -> float:
        return self.wall0 + (self.clock() - self.t_start)

    def cpu_s(self) -> dict:
        """This session's CPU: the tuner process over the loop, and the evaluations where the backend measured it."""
        return {"tuner_process": self.cpu_clock() - self.cpu_start, "evaluations": self.eval_cpu_s}

    # -- budget ------------------------------------------------------------------------------------
    def _room(self, outstanding: int) -> int:
        """How many more evaluations may start now."""
        if self.cfg.budget_time_s is not None and self.wall_s() >= self.cfg.budget_time_s:
            return 0
        if self.cfg.budget_evaluations is not None:
            return max(0, self.cfg.budget_evaluations - len(self.history) - outstanding)
        return 1 << 30

    def run(self) -> str:
        from tuner.backends.base import EvalRequest

        opt = self.opt
        # Pending candidates whose results reached the history before the kill: tell them from there.
        by_index = {int(e["index"]): e for e in self.history}
        recovered = [c for c in opt.pending if c.id in by_index]
        if self.ordered and opt.pending:  # the generation out keeps the places and values of what it recorded
            self._open_checks([c.id for c in opt.pending], [by_index[c.id] for c in recovered])
        if recovered:
            self._tell([c.id for c in recovered], by_index)
            self.c.checkpoint(opt, self.wall_s())
        queue = deque(c for c in opt.pending)
        self._generations(queue)
        self._open_progress()
        inflight: dict = {}  # future -> candidate
        arrived: list = []  # (candidate, result): back from the backend, not recorded yet
        ready: dict[int, dict] = {}  # finished, waiting for lower ids to be told first
        stop_reason = None

        def fill() -> None:
            """Submit candidates while there are workers free and room in the budget."""
            nonlocal stop_reason
            # A multi-objective run flies its baseline (#0) alone: every later violation depends on it.
            workers = self.cfg.workers if self.tracker is None or self.tracker.baseline is not None else 1
            while len(inflight) < workers:
                room = self._room(len(inflight) + len(arrived) + len(self.flown))
                if room <= 0:
                    break
                if not queue:
                    if stop_reason is None:
                        stop_reason = opt.stop()
                    if stop_reason is not None:
                        break
                    # A generational method hands out the same candidates however it is asked: take
                    # all there is room for, and checkpoint once for them (a checkpoint is ~2 ms of
                    # the tuner process's CPU, which the workers share the cores with).
                    cands = opt.ask(room if opt.batch_independent else min(workers - len(inflight), room))
                    if not cands:
                        break
                    # Pending before flown: a kill from here on re-flies them, never loses them.
                    self.c.checkpoint(opt, self.wall_s())
                    self._generations(cands)
                    if self.ordered:
                        self._open_checks([c.id for c in cands])
                    queue.extend(cands)
                cand = queue.popleft()
                inflight[self.backend.submit(EvalRequest(cand.id, self.c.space.to_params(cand.x)))] = cand

        while True:
            fill()
            if not inflight and not self.checking and not self._close_checks(ready):
                break
            finished, _ = wait(list(inflight) + list(self.checking), return_when=FIRST_COMPLETED)
            back = []  # (candidate id, quick check result)
            for fut in sorted(finished, key=lambda f: inflight[f].id if f in inflight else self.checking[f]):
                if fut in inflight:
                    arrived.append((inflight.pop(fut), fut.result()))
                else:
                    back.append((self.checking.pop(fut), fut.result()))
            # The workers fly on while this process records what came back (and, for a `flyable` constraint where
            # the backend flies elsewhere, runs the quick check, ~10-25 ms a candidate, beside the next flights).
            fill()
            for cand, res in arrived:
                if self.ordered and self._needs_check(res):
                    self.flown[cand.id] = (cand, res)
                    self.check_of[cand.id].flown(cand.id, res.cost)
                    continue
                if self.ordered:
                    self.check_of[cand.id].flown(cand.id, None)
                ready[cand.id] = self._record(cand, res)
            arrived.clear()
            for i, out in back:
                cand, res = self.flown.pop(i)
                res.readiness = out
                ready[i] = self._record(cand, res)
                self.check_of[i].checked(i, told_cost(ready[i]))
            self._advance_checks(ready)
            # No checkpoint here: the results are in the history, which a resume tells again from;
            # the next ask checkpoints the optimizer as told (one atomic replace per ask, not two).
            self._tell_in_order(ready, inflight, queue)
        if ready:  # nothing lower is outstanding any more
            self._tell(sorted(ready), ready)
        if stop_reason is None:
            if self.cfg.budget_evaluations is not None and len(self.history) >= self.cfg.budget_evaluations:
                stop_reason = f"budget: {self.cfg.budget_evaluations} evaluations"
            elif self.cfg.budget_time_s is not None:
                stop_reason = f"budget: {self.cfg.budget_time_s:g} s wall time"
            else:
                stop_reason = "optimizer proposed nothing more"
        return stop_reason

    # -- the quick checks of a generation, in cost order (tuner.campaign.check_order) ---------------------
    def _needs_check(self, res) -> bool:
        return self.quick and res.ok and math.isfinite(res.cost)

    def _open_checks(self, ids: list[int], recorded=()) -> None:
        """A generation's members ``ids`` out; ``recorded``: the history entries of those resolved before."""
        from tuner.campaign.check_order import GenerationChecks
        from tuner.campaign.readiness import readiness_bound

        g = GenerationChecks(ids, self.cfg.workers, lambda told: readiness_bound(self.cfg, self.opt, told))
        for e in recorded:
            cost = e.get("cost")
            g.known(int(e["index"]), cost if e.get("ok") else None, told_cost(e))
        self.open_checks.append(g)
        for i in ids:
            self.check_of[int(i)] = g

    def _advance_checks(self, ready: dict) -> None:
        """Hand out the checks the generations' order allows now; record the members decided without one."""
        from tuner.backends.evaluation import deficit_room, skipped_readiness
        from tuner.campaign.readiness import DEFAULT_PENALTY, check_values

        penalty = self.cfg.verify.get("penalty", DEFAULT_PENALTY)
        for g in list(self.open_checks):
            check, skip = g.advance()
            check += g.early()
            for i, bound in skip:
                cand, res = self.flown.pop(i)
                self.bounds[i] = bound
                res.readiness = skipped_readiness(res.cost, bound)
                ready[i] = self._record(cand, res)
            for i, bound in check:
                _, res = self.flown[i]
                self.bounds[i] = bound
                fut = self._submit_check(check_values(self.cfg, res.params), self.cfg.vehicle,
                                         self.cfg.verify.get("criteria"), deficit_room(res.cost, bound, penalty))
                self.checking[fut] = i
            if g.done():
                self.open_checks.remove(g)
                for i in g.ids:
                    self.check_of.pop(i, None)

    def _submit_check(self, values: dict, vehicle, criteria, deficit_above):
        """The quick check on the backend's workers (``submit_check``); where it flies elsewhere (MAVLink, PX4, a
        cluster), on as many threads here as it has workers (the flight kernels release the GIL)."""
        own = getattr(self.backend, "submit_check", None)
        if own is not None:
            return own(values, vehicle, criteria, deficit_above)
        if self._check_threads is None:
            from concurrent.futures import ThreadPoolExecutor

            self._check_threads = ThreadPoolExecutor(max(1, int(self.cfg.workers)), thread_name_prefix="quick-check")
        from tuner.backends.evaluation import quick_readiness

        return self._check_threads.submit(quick_readiness, values, vehicle, criteria, deficit_above)

    def _close_checks(self, ready: dict) -> bool:
        """Nothing flies and nothing is being checked: a generation cut short (a budget) is checked as far as it
        was flown. Whether anything was handed out or recorded."""
        left = [g for g in self.open_checks if not g.all_flown()]
        if not left and not self.flown:
            return False
        for g in left:
            g.cut()
        n = len(self.history)
        self._advance_checks(ready)
        return bool(self.checking) or len(self.history) > n

    def _tell_in_order(self, ready: dict, inflight: dict, queue) -> None:
        outstanding = [c.id for c in inflight.values()] + [c.id for c in queue] + list(self.flown)
        lowest = min(outstanding, default=math.inf)
        ids = sorted(i for i in ready if i < lowest)
        if ids:
            self._tell(ids, {i: ready.pop(i) for i in ids})

    def _tell(self, ids: list[int], entries: dict) -> None:
        """Tell the optimizer the history entries of ``ids``: costs, or objective vectors and violations."""
        if self.tracker is None:
            self.opt.tell(ids, [told_cost(entries[i]) for i in ids])
        else:
            self.opt.tell(ids, *self.tracker.told([entries[i] for i in ids]))

    def _generations(self, cands) -> None:
        if self.tracker is not None:
            from tuner.objectives.spec import generation_of

            for c in cands:
                self.generation.setdefault(c.id, generation_of(self.opt, c.id, self.cfg.workers))

    def _record(self, cand, res) -> dict:
        if cand.id in self.done_ids:
            raise RuntimeError(f"candidate {cand.id} evaluated twice")  # the resume invariant, checked
        entry = {
            "index": cand.id,
            "params": res.params,
            "x": [float(v) for v in cand.x],
            "cost": res.cost if math.isfinite(res.cost) else None,
            "terms": res.terms,
            "raw": res.raw,
            "metrics": res.metrics,
            "wall_s": res.wall_s,
            "t_s": self.wall_s(),
            "ok": res.ok,
            "error": res.error,
            "attempts": res.attempts,
        }
        if res.retried:
            entry["retried"] = list(res.retried)
        if res.per_seed is not None:
            entry["per_seed"] = res.per_seed
        if self._needs_check(res):
            # The search's readiness constraint: the quick margin check of this candidate (a deterministic
            # still-air flight, so a resumed run tells the same value), kept beside the plain cost.
            from tuner.campaign.readiness import DEFAULT_PENALTY, penalised, quick_readiness

            # Decided already under the penalty (_advance_checks: checked, stopped or not needed) or flown by the
            # local backend's worker beside the flight (a `flyable` constraint); else flown here, in full.
            ready = res.readiness
            bound = self.bounds.get(cand.id)
            penalty = self.cfg.verify.get("penalty", DEFAULT_PENALTY)
            if ready is None:
                ready = quick_readiness(self.cfg, res.params)
            if ready.get("partial"):
                ready = {**ready, "bound": bound}  # stopped once above it: the deficit is a lower bound
            entry["readiness"] = ready
            if self.constrained:
                entry["penalised_cost"] = penalised(res.cost, entry["readiness"], penalty)
        if self.tracker is not None:
            deficit = (entry.get("readiness") or {}).get("deficit")
            entry["objectives"] = self.tracker.values(res, deficit)
            entry["generation"] = self.generation.pop(cand.id)
            self.tracker.annotate(entry)
        self.bounds.pop(cand.id, None)
        self.eval_cpu_s += res.cpu_s
        self.writer.append(entry)
        self.history.append(entry)
        self.done_ids.add(cand.id)
        told = told_cost(entry)
        if res.ok and told < self.best:
            self.best = told
            if self.tracker is None:  # a multi-objective run's best.params is its front's knee (at the end)
                self.c.write_best_params(entry)
        self._advance()
        return entry

    # -- progress bar ---------------------------------------------------------------------------------
    def _open_progress(self) -> None:
        if not self.c.show_progress:
            return
        from tuner.runs.progress import CampaignProgress

        self._progress = CampaignProgress(self.cfg, done=len(self.history), wall0=self.wall0, best=self.best)
        self._progress.start()

    def _advance(self) -> None:
        if self._progress is not None:
            self._progress.update(len(self.history), self.wall_s(), self.best)

    def close(self) -> None:
        """The progress bar and the check threads, if any, closed."""
        threads, self._check_threads = self._check_threads, None
        if threads is not None:
            threads.shutdown(wait=True, cancel_futures=True)
        self.close_progress()

    def close_progress(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
