"""`tuner study`: its arguments and handler (wired into tuner.cli)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

from tuner.errors import TunerError


def add_parser(sub) -> None:
    p = sub.add_parser("study", help="the paper's whole study: test cases x optimizers x seeds, then the report",
                       description="Run (or resume) a study: one campaign per test case, optimizer and seed, "
                                   "side by side; then the generalisation flights on the unseen mission, "
                                   "study.json, report.md, figures and study.rrd.")
    p.add_argument("--config", help="study YAML (configs/studies/paper.yaml, quick.yaml)")
    # Parsed here, not by argparse, so that a bad value is one error line like every other user error.
    p.add_argument("--seeds", metavar="N", help="optimizer seeds per cell (default: the study's)")
    p.add_argument("--scale", metavar="F", help="every budget x F (e.g. 0.1 for a quick look)")
    p.add_argument("--backend", metavar="local|mavlink", help="where flights run (default: the study's)")
    p.add_argument("--workers", metavar="N", help="campaigns side by side (default: the study's)")
    p.add_argument("--out", metavar="DIR", help="study directory (default logs/<study>-<time>)")
    p.add_argument("--resume", metavar="DIR", help="continue the study in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def _int(text, flag: str, lo: int):
    if text is None:
        return None
    try:
        v = int(text)
    except ValueError:
        raise TunerError(f"{flag}: expected an integer, got {text!r}") from None
    if v < lo:
        raise TunerError(f"{flag}: must be at least {lo}, got {v}")
    return v


def _scale(text):
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise TunerError(f"--scale: must be a positive number (budget x F), got {text!r}")
    return v


def run(args) -> int:
    from tuner.study.config import BACKENDS, load_study
    from tuner.study.runner import new_study_dir, run_study, study_for_resume

    seeds, scale, workers = _int(args.seeds, "--seeds", 1), _scale(args.scale), _int(args.workers, "--workers", 1)
    if args.backend is not None and args.backend not in BACKENDS:
        raise TunerError(f"--backend: unknown {args.backend!r} (expected {' or '.join(BACKENDS)})")
    if args.resume:
        if args.out or seeds is not None or scale is not None:
            raise TunerError("--resume takes the study's seeds, scale and directory; drop --seeds/--scale/--out")
        root = Path(args.resume)
        study = study_for_resume(root, args.config, backend=args.backend, workers=workers)
    else:
        if not args.config:
            raise TunerError("give --config FILE (or --resume DIR)")
        study = load_study(args.config, seeds=seeds, scale=scale, backend=args.backend, workers=workers)
        root = new_study_dir(study, args.out)
    try:
        run_study(study, root, resume=bool(args.resume), progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"tuner: interrupted; campaigns kept. Continue with: tuner study --resume {root}", file=sys.stderr)
        return 130
    print(f"report: {root / 'report.md'}")
    print(f"tables: {root / 'study.json'}")
    print(f"figures: {root / 'figures'}")
    print(f"rerun recording: {root / 'study.rrd'}")
    return 0
