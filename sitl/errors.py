"""Exceptions that carry a user-facing, one-line message."""
import sys


class SitlError(Exception):
    """Base for errors caused by user input (files, parameters, missions).

    The CLI prints ``str(exc)`` as one line and exits non-zero; the message must
    name the file, field or value at fault.
    """


class ParamError(SitlError):
    """Unknown parameter name, wrong type, NaN/inf or out-of-range value."""


class ConfigError(SitlError):
    """Malformed YAML, CSV or .params file, or a missing/invalid field."""


class MissionError(ConfigError):
    """Malformed mission definition."""


def finite_float(value, where: str, error: type[SitlError] = ConfigError) -> float:
    """``value`` as a finite float, or ``error`` naming ``where`` (a file/line/column, an option)."""
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{where}: not a number: {value!r}") from None
    if not math.isfinite(v):
        raise error(f"{where}: value must be finite, got {value!r}")
    return v


def stdout_closed() -> bool:
    """True when nobody reads our stdout any more (a pipe whose reader has exited): a CLI's
    BrokenPipeError is then `| head` and the like, not an error (sitl and tuner both ask)."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False
