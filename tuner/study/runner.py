"""A study from start (or resume) to report: campaigns, generalisation, tables, report.

The study directory (``logs/<study>-<time>/``) holds ``study_config.json`` (the
resolved study and its fingerprint), ``campaigns/<test case>/<optimizer>-s<seed>/``
(ordinary campaign run directories), ``generalisation/``, ``study.json``,
``report.md``, ``figures/`` and ``study.rrd``. ``--resume DIR`` reloads the study
file named in ``study_config.json`` with the same seeds and scale and refuses a
directory whose fingerprint differs (another study, or its files changed).
"""
from __future__ import annotations

import fcntl
import json
import sys
from datetime import datetime
from pathlib import Path

from tuner.errors import TunerError
from tuner.study import files


def new_study_dir(study, out: str | None) -> Path:
    root = Path(out) if out else Path("logs") / f"{study.name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    if root.exists() and (not root.is_dir() or any(root.iterdir())):
        raise TunerError(f"{root}: study directory exists and is not empty (use --resume {root} to continue it)")
    return root


def study_for_resume(root: Path, config: str | None = None, *, backend: str | None = None,
                     workers: int | None = None):
    """The study a directory was started with (from ``config`` if given), checked against its fingerprint."""
    from tuner.study.config import load_study

    snap_path = root / files.CONFIG
    if not snap_path.is_file():
        raise TunerError(f"{root}: not a study directory (no {files.CONFIG})")
    try:
        snap = json.loads(snap_path.read_text())
    except json.JSONDecodeError:
        raise TunerError(f"{snap_path}: not valid JSON") from None
    if not isinstance(snap, dict) or snap.get("format") != 1:
        raise TunerError(f"{snap_path}: not written by tuner study")
    study = load_study(config or snap["source"], seeds=len(snap["seeds"]), scale=snap["scale"],
                       backend=backend or snap["backend"], workers=workers or snap["workers"])
    if study.fingerprint() != snap["fingerprint"] or study.seed_list() != snap["seeds"]:
        raise TunerError(f"{root}: a directory of another study ({snap['name']}, fingerprint {snap['fingerprint']}; "
                         f"{study.source} gives {study.fingerprint()})")
    return study


def run_study(study, root: Path, *, resume: bool, progress: bool = True) -> dict:
    """Run what is missing and write study.json, report.md, figures and study.rrd; returns study.json's content."""
    from tuner.study import wall_time

    root.mkdir(parents=True, exist_ok=True)
    lock = open(root / ".lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        lock.close()
        raise TunerError(f"{root}: in use by another tuner study") from None
    try:
        if not resume:
            files.atomic_write_json(root / files.CONFIG, study.snapshot())
        print(f"study directory: {root} ({len(study.campaigns)} campaigns, {study.workers} at once)", file=sys.stderr)
        wall_time.begin(root, resume)
        how = "failed"
        try:
            res = write_outputs(study, root, _fly(study, root, progress))
            how = "finished"
            return res
        except KeyboardInterrupt:
            how = "interrupted"
            raise
        finally:
            wall_time.end(root, how)
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()


def _fly(study, root: Path, progress: bool) -> dict:
    """The campaigns still missing, then the generalisation flights (their results); the workers stop on any error."""
    from tuner.study.generalise import run_generalisation
    from tuner.study.schedule import make_pool, run_campaigns, stop_pool

    pool = make_pool(study.workers)
    try:
        run_campaigns(study.campaigns, root, pool, progress=progress)
        gen = run_generalisation(study, root, pool)
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return gen


def write_outputs(study, root: Path, gen: dict | None) -> dict:
    from tuner.study import render, tables

    res = tables.build(study, root, gen)
    files.atomic_write_json(root / files.RESULTS, res)
    figs = root / "figures"
    figs.mkdir(exist_ok=True)
    render.plot_progress(res, root, figs)
    render.plot_best_cost(res, figs)
    case_cfg = next(c.cfg for c in study.campaigns if c.test_case == study.generalisation.test_case)
    render.plot_waypoints({f"training: {case_cfg.mission.get('name', '')}": case_cfg.mission,
                           f"test: {study.generalisation.mission.get('name', '')}": study.generalisation.mission}, figs)
    render.plot_unseen(root, res, figs / "unseen")
    tmp = root / (files.REPORT + ".tmp")
    tmp.write_text(render.markdown(res))
    tmp.replace(root / files.REPORT)
    try:
        render.write_rrd(res, root, root / files.RRD)
    except ImportError as exc:
        print(f"tuner: warning: no {files.RRD} (rerun-sdk not available: {exc})", file=sys.stderr)
    return res
