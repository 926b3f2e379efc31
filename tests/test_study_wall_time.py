"""A study's own wall time over its runs (tuner.study.wall_time): finished, interrupted, killed, in progress."""
import json
import os

import pytest

from tuner.study import wall_time


def _log(root, *events):
    (root / wall_time.RUNS).write_text("".join(json.dumps(e) + "\n" for e in events))


def test_finished_and_interrupted_runs_add_up(tmp_path):
    _log(tmp_path, {"event": "start", "unix_s": 1000.0}, {"event": "end", "unix_s": 1600.0, "how": "interrupted"},
         {"event": "start", "unix_s": 5000.0}, {"event": "end", "unix_s": 5900.0, "how": "finished"})
    s = wall_time.summary(tmp_path, now=9999.0)
    assert s["wall_s"] == pytest.approx(1500.0)  # the pause between runs does not count
    assert (s["runs"], s["killed_runs"]) == (2, 0)
    assert s["first_start_utc"] == "1970-01-01T00:16:40Z" and s["last_end_utc"] == "1970-01-01T01:38:20Z"


def test_a_killed_run_counts_to_its_last_write_and_the_run_in_progress_to_now(tmp_path):
    campaign = tmp_path / "campaigns" / "tc" / "gwo-s1"
    campaign.mkdir(parents=True)
    for name, mtime in (("history.jsonl", 1250.0), ("checkpoint.json", 1200.0), ("later.json", 3500.0)):
        (campaign / name).write_text("x")
        os.utime(campaign / name, (mtime, mtime))
    # the killed run's end is cut short: a half-written line is skipped
    _log(tmp_path, {"event": "start", "unix_s": 1000.0}, {"event": "start", "unix_s": 3000.0, "resumed": True})
    with open(tmp_path / wall_time.RUNS, "a") as f:
        f.write('{"event": "en')
    s = wall_time.summary(tmp_path, now=3100.0)
    assert s["wall_s"] == pytest.approx(250.0 + 100.0)
    assert (s["runs"], s["killed_runs"]) == (2, 1)


def test_begin_and_end_write_the_log_that_summary_reads(tmp_path):
    wall_time.begin(tmp_path, resumed=False)
    wall_time.end(tmp_path, "finished")
    s = wall_time.summary(tmp_path)
    assert (s["runs"], s["killed_runs"]) == (1, 0) and 0 <= s["wall_s"] < 5
    (tmp_path / "new").mkdir()
    assert wall_time.summary(tmp_path / "new") == {"wall_s": 0, "runs": 0, "killed_runs": 0, "first_start_utc": None,
                                                   "last_end_utc": None}
