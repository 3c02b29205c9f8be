"""The FMU's numba cache guard (alpc.fmu.runtime.prepare_numba_cache).

Oracle: the rule in docs/fmu.md: NUMBA_CACHE_DIR is set to a writable user folder only when
numba is not loaded, the variable is unset and alpc's package folder is read-only.
"""
import os
import sys

import pytest

from alpc.fmu.runtime import prepare_numba_cache


@pytest.fixture
def no_numba(monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delitem(sys.modules, "numba", raising=False)  # restored after the test


def test_read_only_package_gets_a_user_cache(tmp_path, monkeypatch, no_numba):
    from alpc.fmu import runtime

    package = str(tmp_path / "site" / "alpc")
    real_access = os.access
    # the package folder reads as read-only (a chmod is no proof when the tests run as root)
    monkeypatch.setattr(runtime.os, "access", lambda path, mode: path != package and real_access(path, mode))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    folder = prepare_numba_cache(package)
    assert folder == str(tmp_path / "cache" / "alpc" / "numba")
    assert os.environ["NUMBA_CACHE_DIR"] == folder and os.path.isdir(folder)


def test_writable_package_or_preset_variable_is_left_alone(tmp_path, monkeypatch, no_numba):
    assert prepare_numba_cache(str(tmp_path)) is None  # writable: numba caches beside the sources
    assert "NUMBA_CACHE_DIR" not in os.environ
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert prepare_numba_cache("/nonexistent-read-only") is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
