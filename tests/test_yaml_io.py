"""sitl.yaml_io: parsed files kept by content, so a warm process never imports PyYAML; errors as before."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sitl.errors import ConfigError
from sitl.yaml_io import read_yaml

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_a_file_read_again_comes_from_the_cache_without_pyyaml(tmp_path, cache_home):
    f = tmp_path / "m.yaml"
    f.write_text("name: x\nitems: [1, 2.5, {a: null}]\n")
    assert read_yaml(f) == {"name": "x", "items": [1, 2.5, {"a": None}]}
    probe = ("import sys; from sitl.yaml_io import read_yaml; d = read_yaml(sys.argv[1]); "
             "print(d['items'][1], 'yaml' in sys.modules)")
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home))
    out = subprocess.run([sys.executable, "-c", probe, str(f)], cwd=REPO, env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["2.5", "False"]


def test_an_edited_file_is_parsed_afresh(tmp_path, cache_home):
    f = tmp_path / "m.yaml"
    f.write_text("k: 1\n")
    assert read_yaml(f) == {"k": 1}
    f.write_text("k: 2\n")  # same size, maybe the same mtime: the content decides
    assert read_yaml(f) == {"k": 2}


def test_malformed_yaml_is_still_one_line_naming_the_file_and_line(tmp_path, cache_home):
    f = tmp_path / "bad.yaml"
    f.write_text("a: 1\nb: [1, 2\n")
    for _ in range(2):
        with pytest.raises(ConfigError, match=r"bad\.yaml:\d+: malformed YAML"):
            read_yaml(f)


def test_what_marshal_cannot_hold_is_parsed_every_time(tmp_path, cache_home):
    f = tmp_path / "d.yaml"
    f.write_text("day: 2026-12-17\n")
    assert str(read_yaml(f)["day"]) == "2026-12-17"
    assert str(read_yaml(f)["day"]) == "2026-12-17"
    assert not list((cache_home / "sitl-numba" / "yaml").glob("*.marshal"))
