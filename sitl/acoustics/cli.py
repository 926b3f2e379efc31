"""`sitl acoustics train` and `sitl acoustics absorption`.

Only argparse here: numpy, torch and the models load inside the handlers.
"""
from __future__ import annotations

import argparse
import json
import math


def register(sub) -> None:
    p = sub.add_parser("acoustics", help="train the emission model, atmospheric absorption",
                       description="Acoustic model: train/score the emission surrogate; ISO 9613-1 absorption.")
    asub = p.add_subparsers(dest="acoustics_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])

    t = asub.add_parser("train", help="fit and score the directivity model, the DNN or the Wunderli polynomial",
                        description="Fit the emission model on a measurement CSV and print its held-out error and "
                                    "that of the per-(manoeuvre, mic) mean spectrum on the same rows (k folds of "
                                    "whole flight windows, one microphone left out at a time, or on --test).")
    t.add_argument("--data", required=True, help="measurement CSV (M300 campaign format)")
    t.add_argument("--test", help="score on this CSV instead of cross-validating")
    t.add_argument("--model", choices=("directivity", "dnn", "poly"), default="directivity",
                   help="model to fit (default directivity: mic means joined across angle + rpm residual)")
    t.add_argument("--split", choices=("window-grouped", "leave-one-mic-out"),
                   help="held-out protocol without --test (default window-grouped: k folds of flight windows)")
    t.add_argument("--out", help="write the model fitted on every --data row to this .npz")
    t.add_argument("--folds", type=int, default=5, help="window-grouped folds (default 5)")
    t.add_argument("--seed", type=int, default=0, help="seed of the fold split and the DNN (default 0)")
    t.add_argument("--epochs", type=int, help="DNN: maximum epochs (default 10000)")
    t.add_argument("--patience", type=int, help="DNN: early-stopping patience in epochs (default 800)")
    t.add_argument("--poly-degree", type=int, default=2, help="polynomial: degree in delta-zeta (default 2)")
    t.add_argument("--json", action="store_true", help="print the report as JSON")
    t.set_defaults(func=_train)

    a = asub.add_parser("absorption", help="ISO 9613-1 absorption coefficients",
                        description="Pure-tone atmospheric absorption (ISO 9613-1) in dB/km.")
    a.add_argument("--temperature", type=float, required=True, help="air temperature, degC")
    a.add_argument("--humidity", type=float, required=True, help="relative humidity, %%")
    a.add_argument("--pressure", type=float, default=101.325, help="atmospheric pressure, kPa (default 101.325)")
    a.add_argument("--freq", required=True, help="comma-separated frequencies, Hz")
    a.add_argument("--json", action="store_true", help="print a JSON list")
    a.set_defaults(func=_absorption)


def _train(args: argparse.Namespace) -> int:
    from sitl.acoustics.training import train
    from sitl.errors import ParamError

    for name in ("epochs", "patience"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise ParamError(f"--{name} must be a positive integer, got {v}")
    split = {None: None, "window-grouped": "window_grouped_kfold", "leave-one-mic-out": "leave_one_mic_out"}
    if args.split is not None and args.test is not None:
        raise ParamError(f"--split {args.split} and --test exclude each other (--test scores on that file)")
    rep = train(args.data, model=args.model, test=args.test, out=args.out, split=split[args.split],
                folds=args.folds, seed=args.seed, max_epochs=args.epochs, patience=args.patience,
                poly_degree=args.poly_degree)
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print(f"{rep['model']}: {rep['evaluation']} (split {rep['split']})")
        for who, p in (("model", ""), ("baseline", "baseline_")):
            print(f"  {who:8s} per band SMAPE {rep[p + 'smape_pct']:.2f} %  RMSE {rep[p + 'rmse_dB']:.2f} dB  "
                  f"MAE {rep[p + 'mae_dB']:.2f} dB; level SMAPE {rep[p + 'level_smape_pct']:.2f} %  "
                  f"RMSE {rep[p + 'level_rmse_dB']:.2f} dB  MAE {rep[p + 'level_mae_dB']:.2f} dB")
        print(f"  (n_train {rep['n_train']}, n_test {rep['n_test']}; baseline: {rep['baseline']})")
        for m in rep.get("per_mic", []):
            print(f"  {m['mic']}: SMAPE {m['smape_pct']:.2f} % (baseline {m['baseline_smape_pct']:.2f})  "
                  f"RMSE {m['rmse_dB']:.2f} dB (baseline {m['baseline_rmse_dB']:.2f})")
        if "out" in rep:
            print(f"  wrote {rep['out']}")
    return 0


def parse_freq_list(text: str) -> list[float]:
    from sitl.errors import ParamError

    vals = []
    for part in text.replace(" ", "").split(","):
        if not part:
            continue
        try:
            v = float(part)
        except ValueError:
            raise ParamError(f"--freq: {part!r} is not a number") from None
        if not (math.isfinite(v) and v > 0):
            raise ParamError(f"--freq: frequencies must be positive Hz, got {part}")
        vals.append(v)
    if not vals:
        raise ParamError("--freq: give at least one frequency, e.g. --freq 125,1000,8000")
    return vals


def _absorption(args: argparse.Namespace) -> int:
    from sitl.acoustics.atmosphere import absorption_dB_per_m
    from sitl.errors import ParamError

    if not (math.isfinite(args.temperature) and -50.0 <= args.temperature <= 60.0):
        raise ParamError(f"--temperature must be within -50..60 degC, got {args.temperature}")
    if not (math.isfinite(args.humidity) and 0.0 < args.humidity <= 100.0):
        raise ParamError(f"--humidity must be a relative humidity in (0, 100] %, got {args.humidity}")
    if not (math.isfinite(args.pressure) and 10.0 <= args.pressure <= 200.0):
        raise ParamError(f"--pressure must be within 10..200 kPa, got {args.pressure}")
    freqs = parse_freq_list(args.freq)
    alpha = absorption_dB_per_m(freqs, args.temperature, args.humidity, args.pressure) * 1e3
    rows = [{"frequency_Hz": f, "alpha_dB_per_km": float(a)} for f, a in zip(freqs, alpha)]
    if args.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(f"{r['frequency_Hz']:>10.1f} Hz  {r['alpha_dB_per_km']:10.4f} dB/km")
    return 0
