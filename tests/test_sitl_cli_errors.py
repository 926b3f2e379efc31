"""`sitl` command-line errors: one line, never a traceback (issue 11 items 11 and 13)."""
from __future__ import annotations

import subprocess

import pytest

from conftest import MISSIONS, in_process, one_line_error, sitl_cmd


# The two errors below are found before anything flies: sitl.cli.main in this process (no process start);
# the exit status and the one stderr line are what a shell sees (test_output_piped... keeps the process).
def test_a_mission_file_that_is_not_utf8_is_one_line(tmp_path, capsys):
    from sitl.cli import main

    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("name: caf\xe9\nitems: []\n".encode("latin-1"))
    one_line_error(in_process(main, ["simulate", "--mission", bad], capsys), str(bad), "not UTF-8", program="sitl")


def test_save_into_a_missing_directory_is_one_line_before_flying(tmp_path, capsys):
    from sitl.cli import main

    target = tmp_path / "no" / "such" / "rec.npz"
    r = in_process(main, ["simulate", "--mission", MISSIONS / "hover.yaml", "--save", target], capsys)
    one_line_error(r, "--save", "does not exist", program="sitl")
    assert r.stdout == ""  # refused before flying: no summary printed


def test_output_piped_into_head_ends_quietly(tmp_path):
    p = subprocess.Popen(sitl_cmd("simulate", "--mission", str(MISSIONS / "hover.yaml"), "--duration", "2", "--json"),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()  # the reader is gone before the summary is printed
    err = p.stderr.read()
    assert p.wait(300) == 0 and "Traceback" not in err and err.strip() == ""


def test_a_broken_pipe_that_is_not_stdout_is_an_error(monkeypatch, capsys):
    import sitl.cli

    def boom(args):
        raise BrokenPipeError(32, "Broken pipe (a socket)")

    monkeypatch.setattr("sitl.sim.cli._simulate", boom)
    assert sitl.cli.main(["simulate", "--mission", "x.yaml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sitl: error: broken pipe")


@pytest.mark.parametrize("bind,key,warns", [("0.0.0.0", None, True), ("127.0.0.1", None, False),
                                            ("0.0.0.0", "a passphrase", False)])
def test_binding_beyond_loopback_without_signing_warns(bind, key, warns, capsys):
    from sitl.cli import build_parser
    from sitl.mavlink.cli import config_from_args

    argv = ["--udp", "14550", "--bind", bind] + (["--signing-key", key] if key else [])
    config_from_args(build_parser().parse_args(argv))
    err = capsys.readouterr().err
    assert ("warning: --bind 0.0.0.0 without --signing-key" in err) == warns
