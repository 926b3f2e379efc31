"""Reading YAML files with errors a user can act on (file, line, what is wrong).

Parsed files are kept by content hash (``~/.cache/sitl-numba/yaml/``, marshal): importing
PyYAML alone costs ~40 ms of a vehicle's or a ``tuner fly``'s start-up, and every process
reads the same few airframe, mission, cost and acoustics files.
"""
from __future__ import annotations

import hashlib
import marshal
import os
from pathlib import Path

from sitl._numba_cache import cache_root
from sitl.errors import ConfigError

_FORMAT = b"sitl-yaml-1"  # bump when the loader below changes what a file parses to


def _cache_dir() -> Path:
    return cache_root() / "yaml"


def read_yaml(path, what: str = "file", error=ConfigError):
    """Parse ``path``; a missing file or malformed YAML raises ``error`` with one line naming it."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: {what} not found")
    try:
        raw = p.read_bytes()
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start})") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror})") from None
    cached = _cache_dir() / f"{hashlib.sha1(_FORMAT + raw).hexdigest()}.marshal"
    try:
        with open(cached, "rb") as f:
            return marshal.load(f)
    except (OSError, EOFError, ValueError, TypeError):
        pass
    data = _parse(p, text, error)
    _keep(cached, data)
    return data


def _parse(p: Path, text: str, error):
    import yaml

    try:
        # libyaml's loader when present: 5-10x faster than the pure-Python one, same result.
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f":{mark.line + 1}" if mark is not None else ""
        raise error(f"{p}{at}: malformed YAML ({getattr(exc, 'problem', None) or exc})") from None


def _keep(cached: Path, data) -> None:
    try:
        blob = marshal.dumps(data)
    except ValueError:  # a type marshal does not hold (a YAML timestamp): parsed every time
        return
    try:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_name(f"{cached.stem}.{os.getpid()}.tmp")
        tmp.write_bytes(blob)
        tmp.replace(cached)
    except OSError:
        pass
