"""Refactors leave flights and campaigns bit-identical: compared against references stored before them."""
import json
import tempfile
from pathlib import Path

import pytest

import golden


@pytest.fixture(scope="module")
def stored():
    return json.loads(golden.GOLDEN.read_text())


@pytest.mark.parametrize("name", sorted(golden.FLIGHTS))
def test_flight_records_are_bit_identical_to_the_stored_ones(stored, name):
    now = golden.flight_hashes(golden.FLIGHTS[name])
    ref = stored["flights"][name]
    assert now["rows"] == ref["rows"]
    assert [k for k in ref if now.get(k) != ref[k]] == []


@pytest.mark.parametrize("optimizer", sorted(golden.CAMPAIGNS))
def test_campaign_histories_are_bit_identical_to_the_stored_ones(stored, optimizer):
    with tempfile.TemporaryDirectory() as d:
        now = golden.campaign_history(optimizer, golden.CAMPAIGNS[optimizer], Path(d))
    ref = stored["campaigns"][optimizer]
    assert len(now) == len(ref)
    for a, b in zip(now, ref):
        assert a == b, f"evaluation {b['index']} differs"
