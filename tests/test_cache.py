"""The on-disk cache: an accelerator keyed by inputs and code, never a source of failure."""

from __future__ import annotations

import pytest

from colony_abm.runtime import cache


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_an_entry_put_is_got_back_whole(folder):
    name = cache.key("test", [1, "a", 2.5], ("errors.py",))
    assert cache.get(name) is None
    cache.put(name, {"x": [0.1, 0.2, 1e-17], "n": 3})
    assert cache.get(name) == {"x": [0.1, 0.2, 1e-17], "n": 3}
    assert [p.name for p in folder.iterdir()] == [f"{name}.json"]  # no temporary file left


def test_the_key_names_inputs_and_code():
    base = cache.key("test", [1, 2], ("errors.py",))
    assert base == cache.key("test", [1, 2], ("errors.py",))
    assert base != cache.key("test", [1, 3], ("errors.py",))
    assert base != cache.key("other", [1, 2], ("errors.py",))
    assert base != cache.key("test", [1, 2], ("fields.py",))  # other code, another entry


def test_off_reads_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, cache.OFF)
    assert cache.folder() is None
    cache.put("x", {"a": 1})
    assert cache.get("x") is None


def test_without_the_variable_it_follows_xdg(tmp_path, monkeypatch):
    monkeypatch.delenv(cache.ENV_VAR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache.folder() == tmp_path / "colony_abm"


def test_a_corrupt_or_foreign_entry_is_missing(folder):
    folder.mkdir()
    (folder / "bad.json").write_text("{not json")
    (folder / "list.json").write_text("[1, 2]")
    assert cache.get("bad") is None
    assert cache.get("list") is None


def test_an_unwritable_cache_fails_nothing(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "file" / "cache"))  # a folder under a file
    cache.put("x", {"a": 1})
    assert cache.get("x") is None
