"""configs/campaigns/noise_front_refine.yaml: noise_front.yaml's space and scoring, warm-started from the v4 knee."""
from pathlib import Path

import pytest

from sitl.params.store import read_params_file
from tuner.campaign.config import load_campaign

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGNS = ROOT / "configs" / "campaigns"


def test_refine_is_noise_front_but_its_warm_start():
    base, refine = load_campaign(CAMPAIGNS / "noise_front.yaml"), load_campaign(CAMPAIGNS / "noise_front_refine.yaml")
    # the same bounds, ties, objectives, seeds and aggregate
    assert refine.space_data["parameters"] == base.space_data["parameters"]
    assert refine.space_data["tied"] == base.space_data["tied"]
    assert (refine.objectives, refine.flight_seeds, refine.aggregate) == (base.objectives, base.flight_seeds, base.aggregate)
    assert base.flight_seeds == [0, 1, 2, 3, 4, 5] and base.aggregate == "mean"
    assert "flyable" in refine.constraints and "completed" in refine.constraints
    # the warm start is the v4 knee's file, inside the bounds
    knee = read_params_file(ROOT / "configs" / "warm_starts" / "noise_front_v4_knee.params")
    space = refine.space()
    warm = space.to_params(space.warm_start)
    assert all(warm[k] == pytest.approx(knee[k], rel=1e-5) for k in space.names)
    assert all(0.0 <= u <= 1.0 for u in space.warm_start)


def test_refine_time_bound_is_fifteen_percent_over_zn():
    # The absolute bound stands for 1.15 x ZN's training mission time, the mean over the flight seeds.
    import sitl

    refine = load_campaign(CAMPAIGNS / "noise_front_refine.yaml")
    bound = next(float(c.split("<=")[1]) for c in refine.constraints if c.startswith("mission_time"))
    zn = read_params_file(ROOT / "configs" / "baselines" / "zn_paper_quad.params")
    mission = CAMPAIGNS.parent / "missions" / "composite_train.yaml"
    times = [sitl.simulate(mission, params=zn, seed=s, wind=True, acoustics=None).t_s[-1] for s in refine.flight_seeds]
    assert bound == pytest.approx(1.15 * sum(times) / len(times), abs=0.01)
