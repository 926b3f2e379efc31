"""Measurement loading (bad data -> one clear error), the polynomial and DNN models, `sitl acoustics train`."""
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, sitl_cmd
from sitl.acoustics.bands import MEASURED_K, fine_centres_Hz
from sitl.acoustics.dataset import load_measurements
from sitl.acoustics.poly import fit_poly
from sitl.errors import ConfigError

COLUMNS = ["test_num", "manoeuvre_name", "mic_num", "time", "freqs[Hz]", "Lws[dB]", "zeta[rad]", "velX[m/s]",
           "velY[m/s]", "velZ[m/s]", "RPM1", "RPM2", "RPM3", "RPM4", "X_e[m]", "Y_e[m]", "Z_e[m]", "delta_RPM1",
           "delta_RPM2", "delta_RPM3", "delta_RPM4", "delta_zeta", "C_proc", "Lw_Ref"]
ZETAS = [0.0, 0.32, 0.59, 0.785, 1.25, 1.5708]
REF_RPM = np.array([2900.0, 2650.0, 2530.0, 2800.0])


def synthetic_rows(n_per=4, seed=0):
    """Rows whose levels follow an exact Wunderli-form law (so the fit is checkable)."""
    rng = np.random.default_rng(seed)
    f = fine_centres_Hz(MEASURED_K)
    l_ref = 90.0 - 20.0 * np.log10(f / 315.0)
    a1, a2 = np.linspace(-2, -8, 63), np.linspace(1, 2, 63)
    b, g = np.linspace(0.5, 1.5, 63), np.full(63, 1.0)
    rows = []
    for man, cp in (("Hover", 0.0), ("Yaw", -3.8)):
        for z in ZETAS:
            for _ in range(n_per):
                d = rng.normal(0, 40, 4)
                do = d.mean() / 100.0
                lev = l_ref + a1 * z + a2 * z * z + b * do + g * cp
                rows.append({"test_num": len(rows) + 1, "manoeuvre_name": man, "mic_num": "mic_1", "time": 0.0,
                             "freqs[Hz]": json.dumps(list(f)), "Lws[dB]": json.dumps(list(lev)), "zeta[rad]": z,
                             "velX[m/s]": 0, "velY[m/s]": 0, "velZ[m/s]": 0,
                             **{f"RPM{i + 1}": REF_RPM[i] + d[i] for i in range(4)}, "X_e[m]": 0, "Y_e[m]": 0,
                             "Z_e[m]": 0, **{f"delta_RPM{i + 1}": d[i] for i in range(4)}, "delta_zeta": z,
                             "C_proc": cp, "Lw_Ref": json.dumps(list(l_ref))})
    return rows


def write_csv(path, rows, columns=COLUMNS):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path


def test_loads_the_campaign_file(shared_data):
    ms = load_measurements(shared_data / "acoustics" / "m300_noise_measurements.csv", "poly")
    assert len(ms) == 210 and ms.levels_dB.shape == (210, 63)
    assert sorted(set(np.round(ms.zeta_rad, 3))) == [0.0, 0.321, 0.59, 0.785, 1.25, 1.571, 1.574]
    assert np.allclose(ms.delta_zeta, ms.zeta_rad)  # reference angle 0 = straight below


@pytest.mark.parametrize("corrupt, words", [
    ("drop_column", ["missing column 'RPM3'"]),
    ("nan_level", ["row 5", "column 'Lws[dB]'", "band 7", "nan"]),
    ("short_spectrum", ["row 3", "column 'Lws[dB]'", "62 bands, expected 63"]),
    ("bad_number", ["row 2", "column 'zeta[rad]'", "not a number"]),
    ("bad_freqs", ["row 1", "column 'freqs[Hz]'"]),
])
def test_bad_data_gives_one_clear_error(tmp_path, corrupt, words):
    rows = synthetic_rows(1)
    cols = list(COLUMNS)
    if corrupt == "drop_column":
        cols.remove("RPM3")
    elif corrupt == "nan_level":
        lev = json.loads(rows[4]["Lws[dB]"])
        lev[6] = float("nan")
        rows[4]["Lws[dB]"] = json.dumps(lev)
    elif corrupt == "short_spectrum":
        rows[2]["Lws[dB]"] = json.dumps(json.loads(rows[2]["Lws[dB]"])[:-1])
    elif corrupt == "bad_number":
        rows[1]["zeta[rad]"] = "north"
    elif corrupt == "bad_freqs":
        rows[0]["freqs[Hz]"] = json.dumps([2 * x for x in json.loads(rows[0]["freqs[Hz]"])])
    path = write_csv(tmp_path / "bad.csv", rows, cols)
    with pytest.raises(ConfigError) as exc:
        load_measurements(path, "dnn")
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg
    for w in words:
        assert w in msg
    # and through the CLI: exit 2, one line, no traceback
    out = subprocess.run(sitl_cmd("acoustics", "train", "--data", str(path), "--epochs", "1", "--json"),
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and out.stderr.startswith("sitl: error:") and words[0] in out.stderr


def test_poly_model_recovers_a_wunderli_law(tmp_path):
    ms = load_measurements(write_csv(tmp_path / "s.csv", synthetic_rows()), "poly")
    model = fit_poly(ms, degree=2)
    assert np.max(np.abs(model.levels(ms.zeta_rad, ms.rpm, ms.c_proc) - ms.levels_dB)) < 1e-6
    assert np.allclose(model.reference_rpm, REF_RPM)
    # saved and loaded without loss
    path = model.save(tmp_path / "p.npz")
    back = type(model).load(path)
    assert np.allclose(back.levels(ms.zeta_rad, ms.rpm), model.levels(ms.zeta_rad, ms.rpm))


def test_train_cli_poly_reports_held_out_scores(tmp_path):
    path = write_csv(tmp_path / "s.csv", synthetic_rows())
    out = subprocess.run(sitl_cmd("acoustics", "train", "--data", str(path), "--model", "poly", "--folds", "3",
                                  "--json"), capture_output=True, text=True, check=True)
    rep = json.loads(out.stdout)
    for key in ("smape_pct", "rmse_dB", "mae_dB", "n_train", "n_test"):
        assert key in rep
    assert rep["rmse_dB"] < 1e-6 and rep["n_train"] + rep["n_test"] == 48
    assert len(rep["folds"]) == 3


def test_train_cli_dnn_quick_run_and_numpy_forward_matches_torch(tmp_path, shared_data):
    torch = pytest.importorskip("torch")
    data = shared_data / "acoustics" / "m300_noise_measurements.csv"
    out_npz = tmp_path / "dnn.npz"
    out = subprocess.run(sitl_cmd("acoustics", "train", "--data", str(data), "--model", "dnn", "--folds", "2", "--epochs", "30",
                                  "--out", str(out_npz), "--json"), capture_output=True, text=True, check=True)
    rep = json.loads(out.stdout)
    assert rep["n_train"] == 105 and rep["n_test"] == 105 and len(rep["folds"]) == 2
    assert 0 < rep["smape_pct"] < 100 and rep["rmse_dB"] > rep["mae_dB"] > 0
    from sitl.acoustics.dnn import DnnModel, features

    m = DnnModel.load(out_npz)
    assert m.meta["score"]["smape_pct"] == pytest.approx(rep["smape_pct"])
    x = features(np.array([0.0, 0.7, 1.5]), np.tile(m.reference_rpm, (3, 1)))
    layers = []
    for i, (w, b) in enumerate(zip(m.weights, m.biases)):
        lin = torch.nn.Linear(*w.shape, dtype=torch.float64)
        lin.weight.data = torch.tensor(w.T)
        lin.bias.data = torch.tensor(b)
        layers += [lin] + ([torch.nn.LeakyReLU(0.01)] if i < len(m.weights) - 1 else [])
    net = torch.nn.Sequential(*layers)
    ref = net(torch.tensor((x - m.x_mean) / m.x_std)).detach().numpy() * m.y_std + m.y_mean
    assert np.allclose(m.predict_features(x), ref, atol=1e-9)


def test_shipped_models_carry_their_scores():
    from sitl.acoustics.config import AcousticsConfig
    from sitl.acoustics.emission import load_spectrum_model

    for kind in ("directivity", "dnn", "poly"):
        m = load_spectrum_model(kind)
        score = m.meta["score"]
        assert "cross-validation" in score["evaluation"] and score["n_test"] == 42
        assert m.levels(np.array([0.0]), m.reference_rpm[None]).shape == (1, 63)
    # the flight default: no worse than the mean-spectrum baseline on held-out flight windows,
    # and the paper's figures on the row level (issue 14)
    score = load_spectrum_model(AcousticsConfig().emission.model).meta["score"]
    assert score["split"] == "window_grouped_kfold"
    assert score["smape_pct"] <= score["baseline_smape_pct"] and score["rmse_dB"] <= score["baseline_rmse_dB"]
    assert score["level_smape_pct"] <= 3.29 and score["level_rmse_dB"] <= 2.5


def test_runtime_does_not_import_torch():
    code = ("import sys, numpy as np; from sitl.acoustics.flight import analyse_flight, emission_model_for;"
            "from sitl.acoustics.config import AcousticsConfig; from sitl.acoustics.geometry import RotorGeometry;"
            "emission_model_for(AcousticsConfig(), RotorGeometry.quad());"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    assert out.stdout.strip() == "False"


def tiny_set(zeta, manoeuvre, levels, rpm=None):
    """A MeasurementSet from literal rows (bands = len(levels[0])); windows from manoeuvre + rpm."""
    from sitl.acoustics.dataset import MeasurementSet

    zeta = np.asarray(zeta, dtype=float)
    n = zeta.shape[0]
    rpm = np.tile(REF_RPM, (n, 1)) if rpm is None else np.asarray(rpm, dtype=float)
    angles, mic = np.unique(np.round(zeta, 6), return_inverse=True)
    man = np.asarray(manoeuvre)
    _, window = np.unique(np.c_[np.unique(man, return_inverse=True)[1], rpm], axis=0, return_inverse=True)
    nan = np.full(n, np.nan)
    return MeasurementSet("tiny.csv", zeta, rpm, np.asarray(levels, dtype=float), np.zeros(1), man, nan,
                          np.full((n, 4), np.nan), nan, "", mic.reshape(-1), window.reshape(-1),
                          tuple(f"m{k}" for k in range(angles.size)))


def test_metrics_per_band_and_per_row_level_by_hand():
    from sitl.acoustics.training import scores

    y = np.array([[60.0, 62.0], [70.0, 70.0]])
    p = np.array([[61.0, 61.0], [70.0, 72.0]])
    s = scores(y, p, "x_")
    # per band: errors -1, +1, 0, -2
    assert s["x_rmse_dB"] == pytest.approx(np.sqrt(6.0 / 4.0))
    assert s["x_mae_dB"] == pytest.approx(1.0)
    assert s["x_smape_pct"] == pytest.approx(100.0 / 4.0 * (2.0 / 121.0 + 2.0 / 123.0 + 0.0 + 4.0 / 142.0))
    # row levels (mean band dB): measured 61, 70; predicted 61, 71
    assert s["x_level_rmse_dB"] == pytest.approx(np.sqrt(0.5))
    assert s["x_level_mae_dB"] == pytest.approx(0.5)
    assert s["x_level_smape_pct"] == pytest.approx(100.0 / 2.0 * (2.0 / 141.0))


def test_baseline_is_the_manoeuvre_mic_mean_interpolated_in_zeta():
    from sitl.acoustics.training import group_mean_baseline

    train = tiny_set([0.0, 0.0, 1.0, 0.0], ["Hover", "Hover", "Hover", "Yaw"], [[60.0], [62.0], [70.0], [50.0]])
    test = tiny_set([0.0, 0.5, 2.0, 1.0, 0.0], ["Hover", "Hover", "Hover", "Yaw", "Climb"], np.zeros((5, 1)))
    got = group_mean_baseline(train, test)[:, 0]
    # own mic mean; halfway between the two mics; held beyond the last; the only Yaw mic held;
    # an unseen manoeuvre: every training row's mic mean (60, 62, 50 at zeta 0)
    assert got == pytest.approx([61.0, 65.5, 70.0, 50.0, 172.0 / 3.0])


def test_window_folds_keep_each_window_on_one_side(shared_data):
    from sitl.acoustics.training import mic_splits, window_folds

    ms = load_measurements(shared_data / "acoustics" / "m300_noise_measurements.csv")
    assert np.unique(ms.window).size == 30 and np.all(np.bincount(ms.window) == 7)  # 7 mics hear each window
    folds = window_folds(ms, 5, 0)
    assert np.array_equal(np.sort(np.concatenate(folds)), np.arange(len(ms)))
    for test in folds:
        train = np.setdiff1d(np.arange(len(ms)), test)
        assert not set(ms.window[test]) & set(ms.window[train])
        assert len(test) == 42
    splits = mic_splits(ms)
    assert len(splits) == 7 and np.array_equal(np.sort(np.concatenate(splits)), np.arange(len(ms)))
    for test in splits:
        assert np.unique(np.round(ms.zeta_rad[test], 6)).size == 1 and len(test) == 30
        assert not set(ms.mic[test]) & set(np.delete(ms.mic, test))


def test_directivity_model_is_axisymmetric_continuous_and_round_trips(tmp_path):
    from sitl.acoustics.directivity import DirectivityModel, fit_directivity

    rng = np.random.default_rng(1)
    zetas = np.repeat([0.0, 0.3, 0.6, 0.9, 1.2, 1.5], 8)
    truth = lambda z: 70.0 + 6.0 * np.cos(2.0 * z)[:, None] + np.linspace(0, -20, 63)  # noqa: E731
    rpm = REF_RPM + rng.normal(0, 20, (zetas.size, 4))
    ms = tiny_set(zetas, ["Hover"] * zetas.size, truth(zetas) + rng.normal(0, 1.0, (zetas.size, 63)), rpm)
    m = fit_directivity(ms)
    z = np.array([0.1, 0.45, 1.05])
    assert np.allclose(m.reference_levels(z), m.reference_levels(-z))  # L(-zeta) = L(zeta)
    assert np.max(np.abs(m.reference_levels(z, energy_mean=False) - truth(z))) < 1.5  # between the mics
    at_mic = m.levels(np.array([0.6]), REF_RPM[None])
    near = m.reference_levels(np.array([0.6 - 1e-4, 0.6, 0.6 + 1e-4]), energy_mean=False)
    assert np.max(np.abs(near[1] - 0.5 * (near[0] + near[2]))) < 1e-4  # the flight table has no jump at a mic
    assert np.max(np.abs(at_mic - ms.levels_dB[ms.zeta_rad == 0.6].mean(axis=0))) < 1.0
    back = DirectivityModel.load(m.save(tmp_path / "d.npz"))
    assert np.allclose(back.levels(ms.zeta_rad, ms.rpm, ms.manoeuvre), m.levels(ms.zeta_rad, ms.rpm, ms.manoeuvre))
    with pytest.raises(ConfigError, match="'Yaw' not in"):
        m.levels(np.array([0.0]), REF_RPM[None], np.array(["Yaw"]))


def test_train_cli_leave_one_mic_out_reports_per_mic_and_baseline(tmp_path):
    path = write_csv(tmp_path / "s.csv", synthetic_rows())
    out = subprocess.run(sitl_cmd("acoustics", "train", "--data", str(path), "--split", "leave-one-mic-out",
                                  "--json"), capture_output=True, text=True, check=True)
    rep = json.loads(out.stdout)
    assert rep["split"] == "leave_one_mic_out" and len(rep["per_mic"]) == len(ZETAS) == len(rep["folds"])
    for key in ("level_smape_pct", "level_rmse_dB", "level_mae_dB", "baseline_smape_pct", "baseline_rmse_dB",
                "baseline_level_smape_pct", "baseline_level_rmse_dB"):
        assert np.isfinite(rep[key])
    assert sorted(m["zeta_rad"] for m in rep["per_mic"]) == pytest.approx(sorted(ZETAS))
    out = subprocess.run(sitl_cmd("acoustics", "train", "--data", str(path), "--test", str(path), "--split",
                                  "leave-one-mic-out"), capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.startswith("sitl: error:") and "--split" in out.stderr
    assert out.stderr.strip().count("\n") == 0
