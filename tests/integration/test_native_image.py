"""The native image (alpc.solver.native_image): numba's machine code for the convertor, loaded
at start-up without numba, must give the runs numba gives, and must never load when it does not
match.

Oracles: numba itself (the same run with ``ALPC_NATIVE_IMAGE=0``, which loads the functions
through numba: files byte for byte, the solver's wall time left out); the modules a process has
loaded (``sys.modules``); the image's key and checksums (a changed byte, key or length is refused).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from alpc import numba_cache
from alpc.solver import callbacks, compiled, native_image

SRC = Path(__file__).resolve().parents[2] / "src"
pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the image is Linux-only (ELF)")


def _run(argv, env_image: str, cwd=None, code=None):
    env = dict(os.environ, PYTHONPATH=str(SRC), ALPC_NATIVE_IMAGE=env_image)
    command = [sys.executable, "-c", code] if code else [sys.executable, "-m", "alpc.cli", *map(str, argv)]
    return subprocess.run(command, env=env, cwd=cwd, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def image(tmp_path_factory) -> Path:
    """An image written from this process's numba functions into a private folder."""
    folder = tmp_path_factory.mktemp("image")
    written = native_image.save({name: getattr(callbacks, name) for name in compiled.FUNCTIONS},
                                targets=[folder / "convertor.alpc-image"])
    assert written is not None, "the image could not be written here"
    return written


def test_a_run_from_the_image_equals_the_run_from_numba(tmp_path):
    """``alpc simulate`` loading the image (the first run writes it if missing) and the same
    command through numba write identical timeseries.csv and summary.json, and the image run
    never imports numba."""
    show = ("import sys, alpc; r = alpc.simulate('paper', duration=2.0); from alpc.solver.compiled import convertor; "
            "print(convertor().origin, 'numba' in sys.modules)")
    assert _run([], "1", code=show).returncode == 0  # writes the image when there is none yet
    probe = _run([], "1", code=show)
    assert probe.stdout.split() == ["native", "image", "False"], probe.stdout + probe.stderr
    for setting, folder in (("1", "image"), ("0", "numba")):
        done = _run(["simulate", "--duration", "12s", "--no-plot", "--out", tmp_path / folder], setting)
        assert done.returncode == 0, done.stderr
    assert (tmp_path / "image" / "timeseries.csv").read_bytes() == (tmp_path / "numba" / "timeseries.csv").read_bytes()
    summaries = [json.loads((tmp_path / name / "summary.json").read_text()) for name in ("image", "numba")]
    for summary in summaries:
        summary["solver"].pop("wall_time_s")
    assert summaries[0] == summaries[1]


def test_the_image_loads_and_its_functions_are_numbas(image):
    """The image's ``signals`` at a state away from the start equals numba's ``signals`` there,
    bit for bit, and all four functions have addresses."""
    addresses = native_image.load(compiled.FUNCTIONS, path=image)
    assert addresses is not None and all(addresses.values())
    t, y, P, modes = native_image._sample()
    y = y * 1.01  # another state than the one the image was checked at
    ours = compiled.Compiled(0, 0, 0, addresses["signals"], "image").signals(t, y, P, modes[:1], modes[1:2], modes[2:])
    numbas = compiled.Compiled(0, 0, 0, callbacks.signals.address, "numba").signals(
        t, y, P, modes[:1], modes[1:2], modes[2:])
    assert np.isfinite(numbas).all() and ours.tobytes() == numbas.tobytes()


@pytest.mark.parametrize("damage", ["object byte", "truncated", "key", "magic"])
def test_a_damaged_or_foreign_image_is_refused(image, tmp_path, damage):
    """Checksums and key: an image with one object byte changed, cut short, written for another
    installation (key) or not an image at all is not loaded (None: numba is used)."""
    data = bytearray(image.read_bytes())
    if damage == "object byte":
        data[-100] ^= 0xFF
    elif damage == "truncated":
        data = data[:-10]
    elif damage == "key":
        start = data.index(b'"key": "') + len(b'"key": "')
        data[start:start + 4] = b"0000" if data[start:start + 4] != b"0000" else b"1111"
    else:
        data[:5] = b"hello"
    bad = tmp_path / "bad.alpc-image"
    bad.write_bytes(bytes(data))
    assert native_image.load(compiled.FUNCTIONS, path=image) is not None  # the intact image loads
    assert native_image.load(compiled.FUNCTIONS, path=bad) is None


def test_the_key_follows_the_compiled_sources_and_numbas_settings(monkeypatch):
    """The key changes when alpc's compiled sources change (their digest) or a NUMBA_ setting
    is added, so an image of other code is never loaded; the cache folder's place does not count."""
    import llvmlite.binding as llvm

    base = native_image.key(llvm)
    monkeypatch.setitem(numba_cache._DIGEST, "sources", "0" * 64)
    assert native_image.key(llvm) != base
    monkeypatch.undo()
    assert native_image.key(llvm) == base
    monkeypatch.setenv("NUMBA_OPT", "0")
    assert native_image.key(llvm) != base
    monkeypatch.delenv("NUMBA_OPT")
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/elsewhere")
    assert native_image.key(llvm) == base


def test_the_check_refuses_an_image_that_evaluates_differently(image):
    """The child's evaluation must equal numba's bytes: with other expected bytes the check says no."""
    sample = native_image._sample()
    expected = compiled.Compiled(0, 0, 0, callbacks.signals.address, "numba").signals(
        sample[0], sample[1], sample[2], sample[3][:1], sample[3][1:2], sample[3][2:]).tobytes()
    assert native_image._checked_in_child(image, sample, expected)
    wrong = bytearray(expected)
    wrong[0] ^= 1
    assert not native_image._checked_in_child(image, sample, bytes(wrong))


def test_switched_off_nothing_is_loaded_or_written(image, monkeypatch, tmp_path):
    """ALPC_NATIVE_IMAGE=0: load gives None even for a valid image, save writes nothing."""
    monkeypatch.setenv("ALPC_NATIVE_IMAGE", "0")
    assert native_image.load(compiled.FUNCTIONS, path=image) is None
    target = tmp_path / "x.alpc-image"
    assert native_image.save({name: getattr(callbacks, name) for name in compiled.FUNCTIONS},
                             targets=[target]) is None
    assert not target.exists()


def test_a_refused_image_is_remembered_not_rechecked_at_every_start(monkeypatch, tmp_path):
    """When the child's check fails, the key is recorded as refused: load gives None and the next
    save returns at once without running the check again (counted)."""
    checks = []
    monkeypatch.setattr(native_image, "_checked_in_child", lambda *args: checks.append(args) or False)
    functions = {name: getattr(callbacks, name) for name in compiled.FUNCTIONS}
    target = tmp_path / "convertor.alpc-image"
    assert native_image.save(functions, targets=[target]) is None and len(checks) == 1
    assert target.exists() and native_image.load(compiled.FUNCTIONS, path=target) is None
    assert native_image.save(functions, targets=[target]) is None and len(checks) == 1


def test_a_check_that_could_not_run_is_not_a_refusal(monkeypatch, tmp_path):
    """A check that could not be run to its end (None: a timeout on a busy machine) writes
    nothing, so the next start tries again."""
    monkeypatch.setattr(native_image, "_checked_in_child", lambda *args: None)
    target = tmp_path / "convertor.alpc-image"
    assert native_image.save({name: getattr(callbacks, name) for name in compiled.FUNCTIONS},
                             targets=[target]) is None
    assert not target.exists() and list(tmp_path.iterdir()) == []
