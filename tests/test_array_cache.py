"""Derived arrays kept as .npy files and mapped back (sitl.array_cache)."""
import numpy as np

from sitl.aot import type_key
from sitl.array_cache import cached_arrays

NAMES = ("table", "index")


def test_derived_once_then_mapped_back_equal_and_typed_like_any_array(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    calls = []

    def derive():
        calls.append(1)
        return {"table": np.arange(12.0).reshape(3, 4), "index": np.array([3, 1, 2], dtype=np.int32)}

    first = cached_arrays("demo", "ab" * 20, NAMES, derive)
    again = cached_arrays("demo", "ab" * 20, NAMES, derive)
    assert len(calls) == 1
    for name, a in first.items():
        assert np.array_equal(again[name], a) and again[name].dtype == a.dtype
        assert type(again[name]) is np.ndarray and type_key(again[name]) == type_key(np.array(a))
    # a write to a mapped array stays in this process (copy on write)
    again["table"][0, 0] = 99.0
    assert cached_arrays("demo", "ab" * 20, NAMES, derive)["table"][0, 0] == 0.0
    # another key derives afresh
    cached_arrays("demo", "cd" * 20, NAMES, derive)
    assert len(calls) == 2


def test_a_half_written_directory_is_not_read_and_no_cache_means_derived(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    (tmp_path / "sitl-numba" / "arrays" / ".demo-x.tmp").mkdir(parents=True)  # a writer killed mid-way
    assert np.array_equal(cached_arrays("demo", "ef" * 20, ("a",), lambda: {"a": np.ones(2)})["a"], np.ones(2))
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))  # a cache root that cannot be a directory
    assert np.array_equal(cached_arrays("demo", "ef" * 20, ("a",), lambda: {"a": np.zeros(2)})["a"], np.zeros(2))
