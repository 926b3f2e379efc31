"""How low can a held-out error on the M300 data go? Prints reference predictors on the
same 5 window-grouped folds as `sitl acoustics train` (seed 0), to read the models' figures against.

- per-(manoeuvre, microphone) mean: the best a model of (zeta, manoeuvre) alone can do,
  per band and on the row level (mean of the 63 band levels in dB, the paper's metric);
  the folds hold out whole flight windows, so no held-out window's other microphones are
  in training (with row-shuffled folds they were, and a model keyed on RPM1..4 could look
  the window up);
- the Gaussian conditional-variance bound: the in-sample RMSE left when a window's
  deviation at one microphone is predicted from all six others.

    .venv/bin/python benchmarks/acoustics_data_floor.py
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "acoustics" / "m300_noise_measurements.csv"


def main() -> None:
    from sitl.acoustics.dataset import load_measurements
    from sitl.acoustics.training import fit_metrics, window_folds

    ms = load_measurements(DATA, "dnn")
    y = ms.levels_dB
    group = ms.is_reference.astype(int) * 10 + ms.mic
    window = ms.window
    folds = window_folds(ms, 5, 0)
    res = []
    for test in folds:
        train = np.setdiff1d(np.arange(len(ms)), test)
        mu = {g: y[train][group[train] == g].mean(axis=0) for g in np.unique(group)}
        p_mean = np.array([mu[group[i]] for i in test])
        res.append({**fit_metrics(y[test], p_mean),
                    **{f"level_{k}": v for k, v in fit_metrics(y[test].mean(1), p_mean.mean(1)).items()}})
    m = {k: np.mean([f[k] for f in res]) for k in res[0]}
    print(f"{'group mean':>16}: per band SMAPE {m['smape_pct']:.2f} %  RMSE {m['rmse_dB']:.2f} dB  "
          f"MAE {m['mae_dB']:.2f} dB; level SMAPE {m['level_smape_pct']:.2f} %  RMSE {m['level_rmse_dB']:.2f} dB  "
          f"MAE {m['level_mae_dB']:.2f} dB")

    cond = []
    for man in (True, False):
        rows = ms.is_reference == man
        angles = np.unique(np.round(ms.zeta_rad[rows], 6))
        wins = np.unique(window[rows])
        a = np.zeros((angles.size, wins.size, y.shape[1]))
        for ia, ang in enumerate(angles):
            for iw, w in enumerate(wins):
                a[ia, iw] = y[rows & (window == w) & np.isclose(ms.zeta_rad, ang, atol=1e-6)][0]
        dev = (a - a.mean(axis=1, keepdims=True)).reshape(angles.size, -1)
        c = np.cov(dev)
        for k in range(angles.size):
            o = [j for j in range(angles.size) if j != k]
            cond.append(c[k, k] - c[k, o] @ np.linalg.solve(c[np.ix_(o, o)], c[o, k]))
    print(f"{'cond. variance':>16}: RMSE >= {np.sqrt(np.mean(cond)):.2f} dB (in-sample, every sibling known)")
    print(f"{'paper target':>16}: SMAPE 3.29 %  RMSE 2.50 dB  MAE 1.90 dB")


if __name__ == "__main__":
    main()
