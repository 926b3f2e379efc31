"""``tuner pick``: one point of a front exported as a .params file; in a run folder, the preferred
point that holds on held-out flights and passes ``tuner verify``."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

from tuner.campaign.config import CampaignConfig
from tuner.campaign.readiness import Checker
from tuner.errors import TunerError
from tuner.objectives.pareto import FrontRow, ParetoError, parse_bounds, ranked, read_front
from tuner.runs.run_dir import read_config_snapshot


def pick_and_export(front_path: str | Path, out: str | Path, *, knee: bool = False, minimize: str | None = None,
                    maxima: Sequence[str] = (), verifier=None, log=None) -> FrontRow:
    """Pick one row of a front file (see :func:`pick`) and write its parameters as a QGroundControl .params file.

    Every input is checked (front, objectives, bounds, parameter values, output
    folder) before anything is written. In a run directory (``campaign.json`` beside the
    front) the choice is made on what holds and what flies: the held-out validation's values
    replace the training objectives where ``validation.json`` has them, and the preferred point
    that passes ``tuner verify`` is exported (:func:`pick_verified`; ``verifier``
    and ``log`` pass through), never a failing one.
    """
    from sitl.params.store import validate, write_params_file

    bounds = parse_bounds(maxima)
    front_path = Path(front_path)
    rows = read_front(front_path)
    run_dir = front_path.parent
    in_run = (run_dir / "campaign.json").is_file()
    if in_run:
        rows = _held_rows(run_dir, rows)
    order = ranked(rows, knee=knee, minimize=minimize, maxima=bounds)
    out = Path(out)
    if not out.parent.is_dir():
        raise ParetoError(f"{out}: folder {out.parent} does not exist")
    if out.is_dir():
        raise ParetoError(f"{out}: is a folder, not a .params file")
    row, fixed = order[0], {}
    if in_run:
        row = pick_verified(run_dir, order, verifier=verifier, log=log)
        # the set as verified and flown: the campaign's fixed parameters under the point's, as best.params
        # holds them (m300: MC_ROLLRATE_K 0.56 is fixed; without it the file flies other rate gains)
        fixed = CampaignConfig.from_snapshot(read_config_snapshot(run_dir), str(run_dir / "campaign.json")).fixed_params
    params = {k: validate(k, v, source=f"{front_path} (point #{row.index})") for k, v in {**fixed, **row.params}.items()}
    write_params_file(out, params, names=list(params))
    return row


def _held_rows(run_dir: Path, rows: list[FrontRow]) -> list[FrontRow]:
    """The rows with their objectives as the held-out validation measured them (where it did)."""
    from dataclasses import replace as dc_replace

    path = run_dir / "validation.json"
    if not path.is_file():
        return rows
    try:
        sets = json.loads(path.read_text()).get("sets") or {}
    except json.JSONDecodeError:
        raise ParetoError(f"{path}: not valid JSON") from None
    out = []
    for r in rows:
        held = (sets.get(str(r.index)) or {}).get("validated") or {}
        obj = {k: (float(held[k]) if held.get(k) is not None else v) for k, v in r.objectives.items()}
        out.append(dc_replace(r, objectives=obj))
    return out


def pick_verified(run_dir: Path, rows: list, verifier=None, log=None):
    """The first of ``rows`` (front rows, in the order ``tuner pick`` prefers them) that passes verify.

    Results the campaign already has (summary.json's ``readiness.results``) are reused; each
    failing point is reported through ``log`` (one line). Raises a one-line TunerError when the
    first ``verify.candidates`` points all fail.
    """
    cfg = CampaignConfig.from_snapshot(read_config_snapshot(run_dir), str(Path(run_dir) / "campaign.json"))
    if not cfg.verify.get("enabled"):
        return rows[0] if rows else None
    checker = Checker(cfg, verifier)
    summary = Path(run_dir) / "summary.json"
    if summary.is_file():
        try:
            for r in (json.loads(summary.read_text()).get("readiness") or {}).get("results") or []:
                checker.results[int(r["index"])] = r | {"roles": list(r.get("roles") or [])}
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            pass
    for row in rows[: cfg.verify["candidates"]]:
        ok = checker.check({"index": row.index, "params": row.params}, "pick")
        if ok is None:
            raise TunerError(f"{run_dir}: point #{row.index}: {checker.unavailable}; nothing exported")
        if ok:
            return row
        if log is not None:
            log(f"point #{row.index} fails tuner verify ({checker.failing_criteria(row.index)}): skipped")
    tried = ", ".join(f"#{r.index}" for r in rows[: cfg.verify["candidates"]])
    raise TunerError(f"{run_dir}: no point passes tuner verify among the {min(len(rows), cfg.verify['candidates'])} "
                     f"that fit ({tried}); nothing exported")
