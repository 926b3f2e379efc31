"""A study's own wall time, over every run of it (the first and each ``--resume``).

Each run appends its start and its end to ``study_runs.jsonl`` in the study directory. A run
killed outright (SIGKILL, a power cut) writes no end: its end is taken as the last write in the
study directory before the next run started (every evaluation appends to a history, so that is
within one evaluation of the kill). The run in progress counts up to ``now``.
"""
from __future__ import annotations

import json
import time
from datetime import datetime, timezone
from pathlib import Path

RUNS = "study_runs.jsonl"


def _append(root: Path, entry: dict) -> None:
    with open(Path(root) / RUNS, "a") as f:
        f.write(json.dumps(entry) + "\n")


def _utc(unix_s: float) -> str:
    return datetime.fromtimestamp(unix_s, timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def begin(root: Path, resumed: bool) -> None:
    now = time.time()
    _append(root, {"event": "start", "unix_s": now, "utc": _utc(now), "resumed": bool(resumed)})


def end(root: Path, how: str) -> None:
    """``how``: finished, interrupted or failed."""
    now = time.time()
    _append(root, {"event": "end", "unix_s": now, "utc": _utc(now), "how": how})


def _last_write_before(root: Path, limit_s: float) -> float | None:
    times = [m for p in Path(root).rglob("*") if p.is_file() and p.name != RUNS
             for m in (p.stat().st_mtime,) if m < limit_s]
    return max(times, default=None)


def summary(root: Path, now: float | None = None) -> dict:
    """{wall_s, runs, killed_runs, first_start_utc, last_end_utc}: the study's wall time summed over its runs."""
    now = time.time() if now is None else now
    path = Path(root) / RUNS
    events = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                e = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill
            if isinstance(e, dict) and e.get("event") in ("start", "end") and isinstance(e.get("unix_s"), (int, float)):
                events.append(e)
    runs, killed = [], 0
    for i, e in enumerate(events):
        if e["event"] != "start":
            continue
        nxt = events[i + 1] if i + 1 < len(events) else None
        if nxt is not None and nxt["event"] == "end":
            stop = nxt["unix_s"]
        elif nxt is None:
            stop = now  # this run
        else:
            killed += 1
            stop = _last_write_before(root, nxt["unix_s"])
            stop = e["unix_s"] if stop is None or stop < e["unix_s"] else stop
        runs.append((e["unix_s"], stop))
    return {"wall_s": sum(b - a for a, b in runs), "runs": len(runs), "killed_runs": killed,
            "first_start_utc": _utc(runs[0][0]) if runs else None,
            "last_end_utc": _utc(runs[-1][1]) if runs else None}
