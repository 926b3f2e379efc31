"""`sitl acoustics train`: fit an emission model and score it on held-out rows.

Protocols (the report's `split`):
- window_grouped_kfold (default): the flight windows (rows sharing manoeuvre and RPM1..4,
  i.e. one time window heard by every microphone) are shuffled once (seeded) and cut into k
  folds, so no window has rows on both sides; each fold's model is fitted on the other folds
  only (the DNN early-stops on a sixth of those). This is "flights the model has not seen".
- leave_one_mic_out: one split per microphone (distinct radiation angle), all its rows held
  out: "angles the model has not seen".
- test_file: fitted on the whole data file, scored on --test.
Reported figures are means over splits, so no scored row was ever trained on. --out writes
a model fitted on every data row (the one the flight model ships).

Metrics, on the 63 measured bands (per band): SMAPE 100 mean(2|y - p| / (|y| + |p|)) %,
RMSE and MAE in dB. level_*: the same on each row's level, the arithmetic mean of its 63
band levels in dB - the paper's public code scores this. baseline_*: the per-(manoeuvre,
microphone) mean spectrum of the training rows on the same held-out rows, interpolated
linearly in zeta (held beyond the ends) where the held-out angle has no microphone.
"""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from sitl.acoustics.dataset import MeasurementSet, load_measurements
from sitl.acoustics.directivity import fit_directivity
from sitl.acoustics.dnn import DnnModel, features
from sitl.acoustics.poly import fit_poly
from sitl.errors import ConfigError

VAL_FRACTION = 1.0 / 6.0  # paper: 147 fit / 31 validation of 178 training rows
MODELS = ("directivity", "dnn", "poly")
SPLITS = ("window_grouped_kfold", "leave_one_mic_out", "test_file")
METRIC_KEYS = ("smape_pct", "rmse_dB", "mae_dB", "level_smape_pct", "level_rmse_dB", "level_mae_dB")


def fit_metrics(y: np.ndarray, p: np.ndarray) -> dict:
    y, p = np.asarray(y, dtype=float), np.asarray(p, dtype=float)
    e = y - p
    return {"smape_pct": float(100.0 * np.mean(2.0 * np.abs(e) / (np.abs(y) + np.abs(p)))),
            "rmse_dB": float(np.sqrt(np.mean(e**2))), "mae_dB": float(np.mean(np.abs(e)))}


def scores(y: np.ndarray, p: np.ndarray, prefix: str = "") -> dict:
    """Per-band metrics and level_* metrics (of the rows' mean band level in dB) of
    predictions p (n, 63) of levels y (n, 63), keys prefixed."""
    y, p = np.asarray(y, dtype=float), np.asarray(p, dtype=float)
    level = {f"level_{k}": v for k, v in fit_metrics(y.mean(axis=1), p.mean(axis=1)).items()}
    return {f"{prefix}{k}": v for k, v in {**fit_metrics(y, p), **level}.items()}


def group_mean_baseline(train: MeasurementSet, test: MeasurementSet) -> np.ndarray:
    """(n_test, 63) dB: per manoeuvre, the training rows' mean spectrum per microphone,
    interpolated linearly in zeta (held beyond the outermost microphones) at each test row's
    angle. A manoeuvre absent from training uses all training rows."""
    out = np.empty((len(test), test.levels_dB.shape[1]))
    for name in np.unique(test.manoeuvre):
        rows = train.manoeuvre == name
        g = train.subset(np.flatnonzero(rows if rows.any() else np.ones(len(train), dtype=bool)))
        keys = np.unique(g.mic)
        angles = np.array([g.zeta_rad[g.mic == k].mean() for k in keys])
        order = np.argsort(angles)
        means = np.stack([g.levels_dB[g.mic == k].mean(axis=0) for k in keys])[order]
        sel = test.manoeuvre == name
        out[sel] = np.stack([np.interp(test.zeta_rad[sel], angles[order], means[:, b])
                             for b in range(means.shape[1])], axis=1)
    return out


def window_folds(ms: MeasurementSet, k: int, seed: int) -> list[np.ndarray]:
    """Test-row indices of k folds of whole flight windows (seeded shuffle of the windows)."""
    windows = np.unique(ms.window)
    if k > windows.size:
        raise ConfigError(f"--folds {k} exceeds the {windows.size} flight windows of {ms.path}")
    parts = np.array_split(np.random.default_rng(seed).permutation(windows), k)
    return [np.flatnonzero(np.isin(ms.window, part)) for part in parts]


def mic_splits(ms: MeasurementSet) -> list[np.ndarray]:
    """Test-row indices of each microphone's rows, one split per microphone."""
    mics = np.unique(ms.mic)
    if mics.size < 2:
        raise ConfigError(f"{ms.path}: leave-one-mic-out needs at least 2 microphones (radiation angles)")
    return [np.flatnonzero(ms.mic == m) for m in mics]


def energy_bias_dB(residual_dB: np.ndarray) -> np.ndarray:
    """Per band, 10 log10(mean(10^(e/10))) of held-out residuals e = measured - predicted
    (of the reference-condition rows, the condition the flight model evaluates).

    A regression on dB levels predicts their mean, which sits below the energy mean that
    exposure (Leq, SEL) adds up (by ~0.115 sigma^2 dB for a spread sigma); adding this
    offset makes the flight model's band energies unbiased. It is estimated on held-out
    rows only, and not applied when scoring (scores are on the dB levels, as the paper's).
    """
    return 10.0 * np.log10(np.mean(10.0 ** (np.asarray(residual_dB) / 10.0), axis=0))


def _split_val(rows: np.ndarray, rng: np.random.Generator):
    from sitl.acoustics.train_dnn import Member

    perm = rng.permutation(rows)
    n_val = max(1, int(round(len(rows) * VAL_FRACTION)))
    return Member(np.sort(perm[n_val:]), np.sort(perm[:n_val]))


def _dnn_from_member(res: dict, ms: MeasurementSet, rows: np.ndarray, meta: dict) -> DnnModel:
    train = ms.subset(rows)
    ref = train.rpm[train.is_reference].mean(axis=0)
    return DnnModel(tuple(res["weights"]), tuple(res["biases"]), res["x_mean"], res["x_std"], res["y_mean"],
                    res["y_std"], 0.01, ref, np.array([train.zeta_rad.min(), train.zeta_rad.max()]), meta)


def _fit_dnn(ms: MeasurementSet, row_sets: list[np.ndarray], hyper) -> list[tuple[DnnModel, dict]]:
    from sitl.acoustics.train_dnn import train_members

    rng = np.random.default_rng(hyper.seed + 1)
    members = [_split_val(rows, rng) for rows in row_sets]
    results = train_members(features(ms.zeta_rad, ms.rpm), ms.levels_dB, members, hyper)
    out = []
    for rows, mb, res in zip(row_sets, members, results):
        info = {"n_fit": len(mb.fit_idx), "n_val": len(mb.val_idx), "best_epoch": res["best_epoch"],
                "epochs_run": res["epochs_run"]}
        out.append((_dnn_from_member(res, ms, rows, {}), info))
    return out


def _fit(model: str, ms: MeasurementSet, row_sets, hyper, poly_degree):
    if model == "dnn":
        return _fit_dnn(ms, row_sets, hyper)
    if model == "poly":
        return [(fit_poly(ms.subset(rows), poly_degree), {"n_fit": len(rows)}) for rows in row_sets]
    out = []
    for rows in row_sets:
        m = fit_directivity(ms.subset(rows), hyper.seed)
        out.append((m, {"n_fit": len(rows), "length_rad": m.length_rad, "own_share": m.own_share,
                        "ridge": m.ridge}))
    return out


def _predict(model: str, mdl, held: MeasurementSet) -> np.ndarray:
    if model == "poly":
        return mdl.levels(held.zeta_rad, held.rpm, held.c_proc)
    if model == "directivity":
        return mdl.levels(held.zeta_rad, held.rpm, held.manoeuvre)
    return mdl.levels(held.zeta_rad, held.rpm)


def train(data: str | Path, *, model: str = "directivity", test: str | Path | None = None,
          out: str | Path | None = None, split: str | None = None, folds: int = 5, seed: int = 0,
          max_epochs: int | None = None, patience: int | None = None, poly_degree: int = 2) -> dict:
    """Fit and score; returns the report printed by the CLI (figures in %, dB).

    split: window_grouped_kfold (default without test) or leave_one_mic_out; with test it
    is test_file."""
    from sitl.acoustics.train_dnn import DnnHyper

    if model not in MODELS:
        raise ConfigError(f"--model must be one of {', '.join(MODELS)}, got {model!r}")
    split = split or ("test_file" if test is not None else "window_grouped_kfold")
    if split not in SPLITS:
        raise ConfigError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    if (split == "test_file") != (test is not None):
        raise ConfigError("--test and --split leave-one-mic-out / window-grouped exclude each other"
                          if test is not None else "--split test_file needs --test")
    if split == "window_grouped_kfold" and folds < 2:
        raise ConfigError(f"--folds must be at least 2 for window-grouped cross-validation, got {folds}")
    if not 1 <= poly_degree <= 8:
        raise ConfigError(f"--poly-degree must be 1..8, got {poly_degree}")
    hyper = DnnHyper(seed=seed)
    if max_epochs is not None:
        hyper = DnnHyper(hyper.lr, hyper.batch_size, max_epochs, hyper.patience, seed)
    if patience is not None:
        hyper = DnnHyper(hyper.lr, hyper.batch_size, hyper.max_epochs, patience, seed)
    t0 = time.perf_counter()
    ms = load_measurements(data, model)
    ts = load_measurements(test, model) if test is not None else None
    all_rows = np.arange(len(ms))

    if split == "test_file":
        tests, row_sets = [None], [all_rows]
        evaluation = f"fitted on {ms.path}, scored on {ts.path}"
    else:
        tests = window_folds(ms, folds, seed) if split == "window_grouped_kfold" else mic_splits(ms)
        row_sets = [np.setdiff1d(all_rows, f) for f in tests]
        evaluation = (f"{folds}-fold cross-validation over flight windows (seed {seed})"
                      if split == "window_grouped_kfold" else
                      f"leave-one-mic-out cross-validation ({len(tests)} microphones)")
    final_needed = out is not None and ts is None
    fitted = _fit(model, ms, row_sets + ([all_rows] if final_needed else []), hyper, poly_degree)

    fold_reports, residuals = [], []
    for test_rows, train_rows, (mdl, info) in zip(tests, row_sets, fitted):
        held = ts if test_rows is None else ms.subset(test_rows)
        pred = _predict(model, mdl, held)
        base = group_mean_baseline(ms.subset(train_rows), held)
        # the flight model runs at the reference (hover) condition: correct for its scatter
        ref = held.is_reference if held.is_reference.any() else np.ones(len(held), dtype=bool)
        residuals.append((held.levels_dB - pred)[ref])
        rep = {**scores(held.levels_dB, pred), **scores(held.levels_dB, base, "baseline_"),
               "n_train": len(train_rows), "n_test": len(held), **info}
        if split == "leave_one_mic_out":
            rep = {"mic": ms.mic_names[int(held.mic[0])], "zeta_rad": float(held.zeta_rad[0]), **rep}
        fold_reports.append(rep)
    bias = energy_bias_dB(np.concatenate(residuals))
    report = {"model": model, "split": split, "evaluation": evaluation,
              "baseline": "per-(manoeuvre, mic) mean spectrum of the training rows"
                          + (", interpolated in zeta from the other microphones" if split == "leave_one_mic_out"
                             else "")}
    for key in METRIC_KEYS:
        report[key] = float(np.mean([f[key] for f in fold_reports]))
    for key in METRIC_KEYS:
        report[f"baseline_{key}"] = float(np.mean([f[f"baseline_{key}"] for f in fold_reports]))
    report["vs_baseline"] = {k: report[k] / report[f"baseline_{k}"] for k in ("smape_pct", "rmse_dB")}
    report["n_train"] = int(round(np.mean([f["n_train"] for f in fold_reports])))
    report["n_test"] = int(round(np.mean([f["n_test"] for f in fold_reports])))
    report["folds"] = fold_reports
    if split == "leave_one_mic_out":
        report["per_mic"] = [{k: f[k] for k in ("mic", "zeta_rad", "smape_pct", "rmse_dB", "baseline_smape_pct",
                                                "baseline_rmse_dB")}
                             | {"beats_baseline": f["smape_pct"] < f["baseline_smape_pct"]
                                and f["rmse_dB"] < f["baseline_rmse_dB"]} for f in fold_reports]
    if model == "dnn":
        report["hyper"] = {"lr": hyper.lr, "batch_size": hyper.batch_size, "max_epochs": hyper.max_epochs,
                           "patience": hyper.patience, "hidden": [13, 40], "inputs": "zeta, RPM1..4/2500"}
    elif model == "poly":
        report["poly_degree"] = poly_degree
    report["data"] = {"path": ms.path, "rows": len(ms), "sha256": ms.sha256}
    report["energy_bias_dB"] = {"mean": float(bias.mean()), "min": float(bias.min()), "max": float(bias.max())}

    if out is not None:
        mdl = fitted[-1][0]
        meta = {"trained_on": Path(ms.path).name, "sha256": ms.sha256, "rows": len(ms), "score": {
            k: report[k] for k in ("split", "evaluation", *METRIC_KEYS, "baseline_smape_pct", "baseline_rmse_dB",
                                   "n_train", "n_test")}}
        meta.update(fitted[-1][1])
        if model == "dnn":
            meta["hyper"] = report["hyper"]
        mdl = dataclasses.replace(mdl, meta=meta, energy_bias_dB=bias)
        report["out"] = str(mdl.save(out))
    report["seconds"] = round(time.perf_counter() - t0, 2)
    return report
