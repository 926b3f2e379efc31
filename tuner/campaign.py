"""The campaign loop: ask -> evaluate in parallel -> tell, with budgets, history, checkpoints and resume.

Files in the run directory (``logs/<run>/``):

* ``campaign.json``: the resolved configuration (mission, space and cost inlined).
* ``history.jsonl``: one line per finished evaluation, appended as it finishes
  (:mod:`tuner.history`): ``index`` (the candidate id), ``params``, ``x`` (unit
  cube), ``cost``, ``terms``, ``raw``, ``metrics``, ``wall_s`` (the evaluation),
  ``t_s`` (campaign wall clock when it finished, summed over sessions), ``ok``, ``error``.
* ``checkpoint.pkl``: the optimizer's ``state_dict()`` (its pending candidates
  included) and the campaign clock, replaced atomically after every ask and tell.
* ``best.params`` (QGroundControl format), ``summary.json``, ``run.rrd``,
  ``best_flight.npz`` and ``first_flight.npz`` (flight records).

No evaluation is lost or repeated across a kill: candidates are checkpointed as
pending *before* they are flown, and each result is in the history *before* it
is told. On resume, pending candidates already in the history are told from it,
the others are flown; a torn last history line is cut off and flown again.
Costs are told in candidate-id order, so a resumed run continues exactly as an
uninterrupted one (for every optimizer with one worker; for the generational
ones, GWO, PSO, GA and CMA-ES, with any number of workers).
"""
from __future__ import annotations

import fcntl
import json
import math
import os
import pickle
import time
from collections import deque
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from tuner.config import CampaignConfig
from tuner.errors import TunerError
from tuner.history import HistoryWriter, cost_of, read_history

CHECKPOINT_FORMAT = 1


@dataclass
class RunPaths:
    root: Path

    @property
    def config(self) -> Path:
        return self.root / "campaign.json"

    @property
    def history(self) -> Path:
        return self.root / "history.jsonl"

    @property
    def checkpoint(self) -> Path:
        return self.root / "checkpoint.pkl"

    @property
    def best_params(self) -> Path:
        return self.root / "best.params"

    @property
    def summary(self) -> Path:
        return self.root / "summary.json"

    @property
    def rrd(self) -> Path:
        return self.root / "run.rrd"

    @property
    def best_flight(self) -> Path:
        return self.root / "best_flight.npz"

    @property
    def first_flight(self) -> Path:
        return self.root / "first_flight.npz"


def default_run_dir(cfg: CampaignConfig, base: Path = Path("logs")) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return base / f"{cfg.name}-{cfg.optimizer}-s{cfg.seed}-{stamp}"


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    _atomic_write_bytes(path, text.encode())


class Campaign:
    """One run of one optimizer on one campaign config, in ``run_dir``.

    ``resume=True`` continues the run found there (its ``campaign.json``);
    otherwise the directory must be new or empty.
    """

    def __init__(self, cfg: CampaignConfig, run_dir: Path, *, resume: bool = False, progress: bool = True,
                 write_rrd: bool = True) -> None:
        self.cfg = cfg
        self.paths = RunPaths(Path(run_dir))
        self.resume = resume
        self.show_progress = progress
        self.write_rrd = write_rrd
        self.space = cfg.space()
        self._lock_file = None
        self._sessions = 1

    @classmethod
    def resume_from(cls, run_dir: Path, **overrides) -> "Campaign":
        """A campaign continuing ``run_dir``; ``overrides`` may change budget, workers, backend, connect."""
        paths = RunPaths(Path(run_dir))
        if not paths.config.is_file():
            raise TunerError(f"{run_dir}: not a run directory (no campaign.json)")
        try:
            snap = json.loads(paths.config.read_text())
        except json.JSONDecodeError:
            raise TunerError(f"{paths.config}: not valid JSON") from None
        progress = overrides.pop("progress", True)
        write_rrd = overrides.pop("write_rrd", True)
        cfg = CampaignConfig.from_snapshot(snap, str(paths.config)).with_overrides(**overrides)
        return cls(cfg, paths.root, resume=True, progress=progress, write_rrd=write_rrd)

    # -- run -------------------------------------------------------------------------------------
    def run(self) -> dict:
        """Run until the budget is spent or the optimizer stops; returns the summary (also in summary.json)."""
        from tuner.backends import make_backend

        self._prepare_dir()
        try:
            opt, wall0, sessions = self._load_or_make_optimizer()
            history = read_history(self.paths.history, repair=True)
            writer = HistoryWriter(self.paths.history)
            backend = make_backend(self.cfg.backend, self.cfg.eval_setup(), workers=self.cfg.workers,
                                   connect=self.cfg.connect)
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
                        loop.close_progress()
                        self._checkpoint(opt, loop.wall_s())
                    history = loop.history
                    summary = self._finish(opt, history, backend, status, stop_reason, loop.wall_s(), sessions)
            finally:
                writer.close()
                opt.close()
        finally:
            self._release_dir()
        if status == "interrupted":
            raise KeyboardInterrupt
        return summary

    # -- run directory ----------------------------------------------------------------------------
    def check_dir(self) -> None:
        """Refuse a directory this run can't use (before anything is written)."""
        root = self.paths.root
        if self.resume:
            if not self.paths.checkpoint.is_file():
                raise TunerError(f"{root}: no checkpoint.pkl to resume from")
        elif root.exists() and (not root.is_dir() or any(root.iterdir())):
            raise TunerError(f"{root}: run directory exists and is not empty (use --resume {root} to continue it)")

    def _prepare_dir(self) -> None:
        root = self.paths.root
        self.check_dir()
        if not self.resume:
            root.mkdir(parents=True, exist_ok=True)
        self._lock_file = open(root / ".lock", "w")
        try:
            fcntl.flock(self._lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock_file.close()
            self._lock_file = None
            raise TunerError(f"{root}: in use by another tuner process") from None
        if not self.resume:
            atomic_write_text(self.paths.config, json.dumps(self.cfg.to_snapshot(), indent=1))

    def _release_dir(self) -> None:
        if self._lock_file is not None:
            fcntl.flock(self._lock_file, fcntl.LOCK_UN)
            self._lock_file.close()
            self._lock_file = None

    # -- optimizer and checkpoints ------------------------------------------------------------------
    def _optimizer_options(self) -> dict:
        opts = self.cfg.options_for_optimizer()
        if self.cfg.budget_evaluations is not None:
            opts.setdefault("budget", self.cfg.budget_evaluations)
        return opts

    def _load_or_make_optimizer(self):
        from tuner.optimizers import make_optimizer, restore_optimizer

        if self.resume:
            try:
                ck = pickle.loads(self.paths.checkpoint.read_bytes())
            except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as exc:
                raise TunerError(f"{self.paths.checkpoint}: unreadable checkpoint ({exc})") from None
            if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
                raise TunerError(f"{self.paths.checkpoint}: not a checkpoint written by this tuner")
            opt = restore_optimizer(ck["optimizer"])
            self._sessions = int(ck.get("sessions", 1)) + 1
            return opt, float(ck["wall_s"]), self._sessions
        opt = make_optimizer(self.cfg.optimizer, self.space.dim, self.cfg.seed, warm_start=self.space.warm_start,
                             **self._optimizer_options())
        self._sessions = 1
        self._checkpoint(opt, 0.0)
        return opt, 0.0, 1

    def _checkpoint(self, opt, wall_s: float) -> None:
        ck = {"format": CHECKPOINT_FORMAT, "optimizer": opt.state_dict(), "wall_s": float(wall_s),
              "sessions": self._sessions}
        _atomic_write_bytes(self.paths.checkpoint, pickle.dumps(ck, protocol=pickle.HIGHEST_PROTOCOL))

    # -- outputs -------------------------------------------------------------------------------------
    def write_best_params(self, entry: dict) -> None:
        from sitl.params.store import write_params_file

        values = {**self.cfg.fixed_params, **entry["params"]}
        names = list(self.cfg.fixed_params) + [n for n in self.space.all_names if n not in self.cfg.fixed_params]
        tmp = self.paths.best_params.with_name("best.params.tmp")
        write_params_file(tmp, values, names=names)
        os.replace(tmp, self.paths.best_params)

    def _finish(self, opt, history, backend, status, stop_reason, wall_s, sessions) -> dict:
        ok = [e for e in history if e.get("ok") and e.get("cost") is not None]
        best = min(ok, key=lambda e: (e["cost"], e["index"])) if ok else None
        first = min(history, key=lambda e: e["index"]) if history else None
        summary = {
            "campaign": self.cfg.name,
            "optimizer": self.cfg.optimizer,
            "seed": self.cfg.seed,
            "flight_seed": self.cfg.flight_seed,
            "wind": self.cfg.wind,
            "mission": self.cfg.mission.get("name", ""),
            "backend": self.cfg.backend,
            "workers": self.cfg.workers,
            "status": status,
            "stop_reason": stop_reason,
            "budget": {"evaluations": self.cfg.budget_evaluations, "time_s": self.cfg.budget_time_s},
            "evaluations": len(history),
            "failed_evaluations": len(history) - len(ok),
            "aborted_evaluations": sum(1 for e in ok if (e.get("metrics") or {}).get("abort_reason")),
            "wall_s": wall_s,
            "evaluations_per_s": len(history) / wall_s if wall_s > 0 else None,
            "sessions": sessions,
            "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "first": None if first is None else {"index": first["index"], "cost": first.get("cost"),
                                                 "terms": first.get("terms")},
            "best": None if best is None else {"index": best["index"], "cost": best["cost"], "terms": best["terms"],
                                               "raw": best.get("raw"), "metrics": best.get("metrics"),
                                               "params": best["params"]},
            "files": {"history": str(self.paths.history), "best_params": str(self.paths.best_params),
                      "rrd": str(self.paths.rrd)},
        }
        if best is not None:
            self.write_best_params(best)
            summary.update(self._replay(backend, best, first))
        atomic_write_text(self.paths.summary, json.dumps(_json_ready(summary), indent=1))
        return summary

    def _replay(self, backend, best: dict, first: dict | None) -> dict:
        """Fly the best (and first) candidates again for their records: the rrd, the report, a reproducibility check."""
        from tuner.backends.base import EvalRequest
        from tuner.history import json_safe

        out: dict = {}
        flights = {}
        for tag, entry, path in (("best", best, self.paths.best_flight), ("first", first, self.paths.first_flight)):
            if entry is None or (tag == "first" and entry["index"] == best["index"] and "best" in flights):
                continue
            try:
                res = backend.evaluate(EvalRequest(entry["index"], entry["params"], want_record=True))
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # noqa: BLE001 - the campaign's results are saved; report the replay failure
                out[f"{tag}_replay_error"] = f"{type(exc).__name__}: {exc}"
                continue
            if not res.ok or res.record is None:
                out[f"{tag}_replay_error"] = res.error or "no record"
                continue
            rec = res.record
            rec.meta = json_safe(rec.meta)
            rec.save(path)
            flights[tag] = res
            if entry.get("cost") is not None:
                rel = abs(res.cost - entry["cost"]) / max(abs(entry["cost"]), 1e-12)
                out[f"{tag}_replay_relative_difference"] = rel
        if "best" in flights and self.write_rrd:
            from tuner.logging_rerun import write_run_rrd

            try:
                write_run_rrd(self.paths.rrd, self.cfg, read_history(self.paths.history), flights["best"],
                              first=flights.get("first"))
            except ImportError as exc:
                out["rrd_error"] = f"rerun-sdk not available: {exc}"
        out["noise_model"] = (best.get("metrics") or {}).get("noise_model")
        return out


def _json_ready(obj):
    from tuner.history import json_safe

    return json_safe(obj)


class _Loop:
    """The ask/evaluate/tell loop of one session (see the module docstring for the ordering rules)."""

    def __init__(self, campaign: Campaign, opt, backend, writer: HistoryWriter, history: list[dict], wall0: float):
        self.c = campaign
        self.cfg = campaign.cfg
        self.opt = opt
        self.backend = backend
        self.writer = writer
        self.history = history
        self.wall0 = max([wall0] + [float(e.get("t_s", 0.0)) for e in history])
        self.t_start = time.perf_counter()
        self.done_ids = {int(e["index"]) for e in history}
        self.best = min((cost_of(e) for e in history), default=math.inf)
        self._progress = None

    def wall_s(self) -> float:
        return self.wall0 + (time.perf_counter() - self.t_start)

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
        if recovered:
            opt.tell([c.id for c in recovered], [cost_of(by_index[c.id]) for c in recovered])
            self.c._checkpoint(opt, self.wall_s())
        queue = deque(c for c in opt.pending)
        self._open_progress()
        inflight: dict = {}  # future -> candidate
        ready: dict[int, float] = {}  # finished, waiting for lower ids to be told first
        workers = self.cfg.workers
        stop_reason = None
        while True:
            while len(inflight) < workers:
                room = self._room(len(inflight))
                if room <= 0:
                    break
                if not queue:
                    if stop_reason is None:
                        stop_reason = opt.stop()
                    if stop_reason is not None:
                        break
                    cands = opt.ask(min(workers - len(inflight), room))
                    if not cands:
                        break
                    # Pending before flown: a kill from here on re-flies them, never loses them.
                    self.c._checkpoint(opt, self.wall_s())
                    queue.extend(cands)
                cand = queue.popleft()
                params = self.c.space.to_params(cand.x)
                inflight[self.backend.submit(EvalRequest(cand.id, params))] = cand
            if not inflight:
                break
            finished, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: inflight[f].id):
                cand = inflight.pop(fut)
                res = fut.result()
                self._record(cand, res)
                ready[cand.id] = res.cost
            self._tell_in_order(ready, inflight, queue)
            self.c._checkpoint(opt, self.wall_s())
        if ready:  # nothing lower is outstanding any more
            ids = sorted(ready)
            opt.tell(ids, [ready[i] for i in ids])
        if stop_reason is None:
            if self.cfg.budget_evaluations is not None and len(self.history) >= self.cfg.budget_evaluations:
                stop_reason = f"budget: {self.cfg.budget_evaluations} evaluations"
            elif self.cfg.budget_time_s is not None:
                stop_reason = f"budget: {self.cfg.budget_time_s:g} s wall time"
            else:
                stop_reason = "optimizer proposed nothing more"
        return stop_reason

    def _tell_in_order(self, ready: dict, inflight: dict, queue) -> None:
        outstanding = [c.id for c in inflight.values()] + [c.id for c in queue]
        lowest = min(outstanding, default=math.inf)
        ids = sorted(i for i in ready if i < lowest)
        if ids:
            self.opt.tell(ids, [ready.pop(i) for i in ids])

    def _record(self, cand, res) -> None:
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
        self.writer.append(entry)
        self.history.append(entry)
        self.done_ids.add(cand.id)
        if res.ok and res.cost < self.best:
            self.best = res.cost
            self.c.write_best_params(entry)
        self._advance()

    # -- progress bar ---------------------------------------------------------------------------------
    def _open_progress(self) -> None:
        if not self.c.show_progress:
            return
        from tuner.progress import CampaignProgress

        self._progress = CampaignProgress(self.cfg, done=len(self.history), wall0=self.wall0, best=self.best)
        self._progress.start()

    def _advance(self) -> None:
        if self._progress is not None:
            self._progress.update(len(self.history), self.wall_s(), self.best)

    def close_progress(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
