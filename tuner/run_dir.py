"""The run directory ``logs/<run>/``: its file names, the lock that keeps one tuner in it, atomic writes, checkpoints.

* ``campaign.json``: the resolved configuration (mission, space and cost inlined).
* ``history.jsonl``: one line per finished evaluation (:mod:`tuner.history`).
* ``checkpoint.pkl``: the optimizer's ``state_dict()`` (its pending candidates
  included), the campaign clock and the session count, replaced atomically.
* ``best.params`` (QGroundControl format), ``summary.json``, ``run.rrd``,
  ``best_flight.npz`` and ``first_flight.npz`` (flight records): :mod:`tuner.summary`.
"""
from __future__ import annotations

import fcntl
import json
import os
import pickle
from datetime import datetime
from pathlib import Path

from tuner.errors import TunerError

CHECKPOINT_FORMAT = 1

# attribute -> file name inside the run directory
FILES = {
    "config": "campaign.json",
    "history": "history.jsonl",
    "checkpoint": "checkpoint.pkl",
    "best_params": "best.params",
    "summary": "summary.json",
    "rrd": "run.rrd",
    "best_flight": "best_flight.npz",
    "first_flight": "first_flight.npz",
}


class RunPaths:
    """``root`` and one attribute per file of :data:`FILES` (``paths.history``, ...)."""

    def __init__(self, root) -> None:
        self.root = Path(root)
        for attr, name in FILES.items():
            setattr(self, attr, self.root / name)


def default_run_dir(cfg, base: Path = Path("logs"), now=datetime.now) -> Path:
    """``logs/<campaign>-<optimizer>-s<seed>-<local time>``; ``now`` returns that time."""
    return base / f"{cfg.name}-{cfg.optimizer}-s{cfg.seed}-{now().strftime('%Y%m%d-%H%M%S')}"


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Replace ``path`` with ``data`` so a kill leaves the old content or the new, never half of it."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def read_config_snapshot(root: Path) -> dict:
    """The ``campaign.json`` of run directory ``root`` (a TunerError naming the file when it is not one)."""
    path = RunPaths(root).config
    if not path.is_file():
        raise TunerError(f"{root}: not a run directory (no campaign.json)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        raise TunerError(f"{path}: not valid JSON") from None


class RunDir:
    """One campaign's hold on its directory: checked, locked for the session, checkpointed.

    ``resume``: the directory holds a run to continue; otherwise it must be new or empty.
    """

    def __init__(self, root, *, resume: bool = False) -> None:
        self.paths = RunPaths(root)
        self.resume = resume
        self._lock_file = None

    def check(self) -> None:
        """Refuse a directory this run can't use (before anything is written)."""
        root = self.paths.root
        if self.resume:
            if not self.paths.checkpoint.is_file():
                raise TunerError(f"{root}: no {self.paths.checkpoint.name} to resume from")
        elif root.exists() and (not root.is_dir() or any(root.iterdir())):
            raise TunerError(f"{root}: run directory exists and is not empty (use --resume {root} to continue it)")

    def acquire(self, snapshot: dict) -> None:
        """Check, make and lock the directory; a new run writes its configuration ``snapshot`` there."""
        root = self.paths.root
        self.check()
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
            atomic_write_text(self.paths.config, json.dumps(snapshot, indent=1))

    def release(self) -> None:
        if self._lock_file is not None:
            fcntl.flock(self._lock_file, fcntl.LOCK_UN)
            self._lock_file.close()
            self._lock_file = None

    def read_checkpoint(self) -> dict:
        """``{"optimizer": state_dict, "wall_s": campaign clock, "sessions": sessions so far}``."""
        path = self.paths.checkpoint
        try:
            ck = pickle.loads(path.read_bytes())
        except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as exc:
            raise TunerError(f"{path}: unreadable checkpoint ({exc})") from None
        if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
            raise TunerError(f"{path}: not a checkpoint written by this tuner")
        return {"optimizer": ck["optimizer"], "wall_s": float(ck["wall_s"]), "sessions": int(ck.get("sessions", 1))}

    def write_checkpoint(self, optimizer_state: dict, wall_s: float, sessions: int) -> None:
        ck = {"format": CHECKPOINT_FORMAT, "optimizer": optimizer_state, "wall_s": float(wall_s),
              "sessions": int(sessions)}
        atomic_write_bytes(self.paths.checkpoint, pickle.dumps(ck, protocol=pickle.HIGHEST_PROTOCOL))
