"""A lean record (Simulation(full_record=False)): the scored fields of the same flight, nothing else."""
import numpy as np
import pytest

from conftest import CONFIGS, MISSIONS
from sitl.sim.record import FIELDS, LEAN_FIELDS
from sitl.sim.simulation import Simulation
from sitl.control.nav_state import MODE_MISSION


def _flight(full: bool, **params):
    sim = Simulation(params=params, seed=3, wind=True, full_record=full)
    sim.set_mission(str(MISSIONS / "composite_train.yaml"))
    sim.arm()
    sim.set_mode(MODE_MISSION)
    sim.run(40.0)
    return sim


def test_the_lean_record_is_the_full_records_scored_fields_bit_for_bit():
    full, lean = _flight(True), _flight(False)
    a, b = full.record(), lean.record()
    assert set(a.arrays) == set(FIELDS) and set(b.arrays) == set(LEAN_FIELDS)
    for name in LEAN_FIELDS:
        assert a.arrays[name].tobytes() == b.arrays[name].tobytes(), name
    assert a.meta == b.meta
    # a field it does not hold is refused, not read from rows the kernel never wrote
    with pytest.raises(KeyError, match="accel_body_m_s2"):
        lean.view("accel_body_m_s2")
    with pytest.raises(AttributeError):
        b.accel_body_m_s2


@pytest.mark.parametrize("params", [{}, {"MPC_THR_MAX": 0.3}], ids=["flown", "aborted"])
def test_an_evaluation_returning_no_record_scores_exactly_as_one_returning_it(params):
    from tuner.backends.base import EvalRequest
    from tuner.backends.evaluation import evaluate_in_process
    from tuner.campaign.config import load_campaign

    setup = load_campaign(CONFIGS / "campaigns" / "testcase3_warm_turbulence.yaml").eval_setup()
    lean = evaluate_in_process(setup, EvalRequest(0, params))
    full = evaluate_in_process(setup, EvalRequest(0, params, want_record=True))
    assert lean.ok and full.ok and lean.record is None and set(full.record.arrays) == set(FIELDS)
    assert (lean.cost, lean.terms, lean.raw) == (full.cost, full.terms, full.raw)
    assert lean.metrics == full.metrics
