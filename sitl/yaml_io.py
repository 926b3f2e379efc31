"""Reading YAML files with errors a user can act on (file, line, what is wrong)."""
from __future__ import annotations

from pathlib import Path

from sitl.errors import ConfigError


def read_yaml(path, what: str = "file", error=ConfigError):
    """Parse ``path``; a missing file or malformed YAML raises ``error`` with one line naming it."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: {what} not found")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start})") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror})") from None
    try:
        # libyaml's loader when present: 5-10x faster than the pure-Python one, same result.
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f":{mark.line + 1}" if mark is not None else ""
        raise error(f"{p}{at}: malformed YAML ({getattr(exc, 'problem', None) or exc})") from None
