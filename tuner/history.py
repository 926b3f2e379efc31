"""``history.jsonl``: one JSON object per finished evaluation, appended and flushed as it finishes.

The file is only ever appended to. A line cut short by a kill mid-write is the
only damage a crash can do; :func:`read_history` drops such a tail (and
``repair=True`` truncates the file to its last complete line before appending
again), so that evaluation is simply flown again on resume.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tuner.errors import TunerError


def json_safe(obj):
    """Plain JSON types for meta dicts (numpy scalars/bools/arrays, NaN -> None)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


class HistoryWriter:
    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._f = open(self.path, "a", encoding="utf-8")

    def append(self, entry: dict) -> None:
        line = json.dumps(json_safe(entry), allow_nan=False, separators=(",", ":"))
        self._f.write(line + "\n")
        # Flushed to the OS at once: a killed process loses nothing (fsync would only add power-loss safety).
        self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def read_history(path: Path, repair: bool = False) -> list[dict]:
    """Entries of a history file; a torn last line is dropped (and cut off with ``repair``)."""
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    entries: list[dict] = []
    lines = data.split(b"\n")
    good_end = 0
    # The last piece has no newline after it: empty for a sound file, a torn line otherwise.
    for lineno, raw in enumerate(lines[:-1], start=1):
        if raw.strip():
            try:
                entries.append(json.loads(raw))
            except json.JSONDecodeError:
                raise TunerError(f"{path}:{lineno}: not valid JSON (the history is damaged)") from None
        good_end += len(raw) + 1
    if repair and good_end < len(data):
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return entries


def cost_of(entry: dict) -> float:
    c = entry.get("cost")
    return math.inf if c is None else float(c)
