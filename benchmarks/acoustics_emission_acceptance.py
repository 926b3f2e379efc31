"""Issue 14's acceptance for the emission models, on the M300 campaign: runs `sitl acoustics
train`'s scoring under the window-grouped 5-fold and the leave-one-mic-out protocols and
prints every figure with its check.

- window-grouped 5-fold (flight windows the model has not seen): row level SMAPE <= 3.29 %
  and RMSE <= 2.5 dB (the paper's); per band SMAPE and RMSE <= 1.0x the per-(manoeuvre, mic)
  mean-spectrum baseline's on the same folds;
- leave-one-mic-out (angles the model has not seen): per band SMAPE and RMSE below the
  baseline's (the other microphones' means interpolated in zeta), for every microphone.

    .venv/bin/python benchmarks/acoustics_emission_acceptance.py [--models directivity,poly,dnn]

The DNN trains with torch for several minutes per protocol; the default runs the shipped
flight model only.
"""
from __future__ import annotations

import argparse
from pathlib import Path

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "acoustics" / "m300_noise_measurements.csv"
PAPER_LEVEL_SMAPE, PAPER_LEVEL_RMSE = 3.29, 2.5


def _line(rep: dict, prefix: str) -> str:
    return (f"per band SMAPE {rep[prefix + 'smape_pct']:.2f} %  RMSE {rep[prefix + 'rmse_dB']:.2f} dB; "
            f"level SMAPE {rep[prefix + 'level_smape_pct']:.2f} %  RMSE {rep[prefix + 'level_rmse_dB']:.2f} dB  "
            f"MAE {rep[prefix + 'level_mae_dB']:.2f} dB")


def check(name: str, ok: bool) -> bool:
    print(f"    [{'PASS' if ok else 'FAIL'}] {name}")
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="directivity", help="comma-separated: directivity, poly, dnn")
    args = ap.parse_args()
    from sitl.acoustics.training import train

    for model in args.models.split(","):
        wg = train(DATA, model=model, split="window_grouped_kfold")
        print(f"{model}: {wg['evaluation']}")
        print(f"  model    {_line(wg, '')}")
        print(f"  baseline {_line(wg, 'baseline_')}")
        ok = check(f"level SMAPE {wg['level_smape_pct']:.2f} <= {PAPER_LEVEL_SMAPE} % and RMSE "
                   f"{wg['level_rmse_dB']:.2f} <= {PAPER_LEVEL_RMSE} dB",
                   wg["level_smape_pct"] <= PAPER_LEVEL_SMAPE and wg["level_rmse_dB"] <= PAPER_LEVEL_RMSE)
        r = wg["vs_baseline"]
        ok &= check(f"per band vs baseline: SMAPE {r['smape_pct']:.3f}x, RMSE {r['rmse_dB']:.3f}x (<= 1.0x)",
                    r["smape_pct"] <= 1.0 and r["rmse_dB"] <= 1.0)
        lomo = train(DATA, model=model, split="leave_one_mic_out")
        print(f"  {lomo['evaluation']}")
        print(f"  model    {_line(lomo, '')}")
        print(f"  baseline {_line(lomo, 'baseline_')}")
        for m in lomo["per_mic"]:
            ok &= check(f"{m['mic']}: SMAPE {m['smape_pct']:.2f} % < {m['baseline_smape_pct']:.2f} %, RMSE "
                        f"{m['rmse_dB']:.2f} dB < {m['baseline_rmse_dB']:.2f} dB", m["beats_baseline"])
        print(f"  {model}: {'all acceptance checks hold' if ok else 'some acceptance checks FAIL'}")


if __name__ == "__main__":
    main()
