"""A really full disk and a really read-only file system (small tmpfs mounts), not substitutes.

The tests run as root, where chmod does not stop a write, so a read-only folder is a tmpfs mounted
``ro`` and a full disk a tmpfs of a few hundred kB. Oracle: the CLI contract of
docs/reliability.md: exit 2, one line on stderr naming the output and the OS error (no traceback),
nothing left in the mount (the staged folder is removed), and a sweep stopped by the full disk
resumes to the complete table once there is room. These found tracebacks the substitutes missed: a
full disk hit in the CSV writer's thread (an OSError without a file name), a read-only parent at the
stage's creation, the FMU builder and the optimiser's store.

Skipped where tmpfs cannot be mounted (not root, or a container without CAP_SYS_ADMIN); the
substitutes in test_sweep_faults.py and test_cli_outputs.py run everywhere.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest


def _mount(path, options):
    path.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or done.returncode})")
    return path


@pytest.fixture
def mounts(tmp_path):
    made = []

    def make(name, options):
        made.append(_mount(tmp_path / name, options))
        return made[-1]

    yield make
    for path in made:
        subprocess.run(["umount", str(path)], capture_output=True)


def _alpc(*argv):
    return subprocess.run([sys.executable, "-m", "alpc.cli", *argv], capture_output=True, text=True,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})


def _one_line(done, *fragments):
    err = done.stderr.strip()
    assert done.returncode == 2, done.stderr
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err


@pytest.mark.parametrize("argv", [
    ["simulate"],
    ["simulate", "--no-plot", "--duration", "2s"],
    ["drive", "--cycle", "constant:30km/h:60s"],
])
def test_a_full_disk_gives_one_line_and_leaves_nothing(mounts, argv):
    """Oracle: the contract above; the OS's own ENOSPC text; the mount is empty afterwards."""
    disk = mounts("full", "size=256k")
    _one_line(_alpc(*argv, "--out", str(disk / "out")), f"--out {disk / 'out'}", "No space left on device")
    assert os.listdir(disk) == []


@pytest.mark.parametrize("argv, target", [
    (["simulate"], "out"),
    (["drive", "--cycle", "constant:30km/h:20s"], "out"),
    (["fmu"], "x.fmu"),
])
def test_a_read_only_file_system_gives_one_line(mounts, argv, target):
    """Oracle: the contract above; the OS's own EROFS text ("Read-only file system")."""
    disk = mounts("ro", "ro,size=1m")
    _one_line(_alpc(*argv, "--out", str(disk / target)), str(disk / target), "Read-only file system")


def test_validate_on_a_full_disk(mounts):
    """Oracle: the contract above, for the measured-data commands."""
    from alpc.data import synthetic_data_path

    disk = mounts("full", "size=128k")
    done = _alpc("validate", "--data", str(synthetic_data_path()), "--params", "paper-experiment",
                 "--encoder-pulses", "60", "--flow-lag", "50ms", "--out", str(disk / "v"))
    _one_line(done, "No space left on device")
    assert os.listdir(disk) == []


SPEC = """
[sweep]
method = "list"
[scenario]
duration = "1 s"
[parameters]
"convertor.stroke" = { values = ["0.7 m", "0.75 m", "0.8 m", "0.85 m", "0.9 m", "0.95 m", "1.0 m", "1.05 m"] }
"""


def test_a_sweep_stopped_by_a_full_disk_resumes_once_there_is_room(mounts, tmp_path):
    """Oracle: the store's promise (docs/reliability.md): the designs stored before the disk filled
    are kept, the message says to --resume and gives the OS's words for the full disk (ENOSPC's
    strerror, as every other command does, not SQLite's "database or disk is full" alone), and after the disk is enlarged (remount) the resumed
    sweep has every design, each row equal to the same sweep run on an ample disk."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    disk = mounts("full", "size=48k")
    done = _alpc("sweep", str(spec), "--out", str(disk / "sw"), "--workers", "1", "--no-progress")
    _one_line(done, "--resume", "No space left on device")  # the OS's words, not only SQLite's
    subprocess.run(["mount", "-o", "remount,size=16m", str(disk)], check=True)
    done = _alpc("sweep", str(spec), "--out", str(disk / "sw"), "--workers", "1", "--no-progress", "--resume")
    assert done.returncode == 0, done.stderr
    resumed = pd.read_csv(disk / "sw" / "sweep.csv")
    fresh = tmp_path / "fresh"
    assert _alpc("sweep", str(spec), "--out", str(fresh), "--workers", "1", "--no-progress").returncode == 0
    reference = pd.read_csv(fresh / "sweep.csv")
    assert list(resumed["status"]) == ["ok"] * 8
    columns = [c for c in reference.columns if c not in ("wall_s [s]", "wall_s")]
    pd.testing.assert_frame_equal(resumed[columns], reference[columns])


def test_an_optimisation_on_a_read_only_file_system(mounts, tmp_path):
    """Oracle: the contract above; refused before any run."""
    spec = tmp_path / "opt.toml"
    spec.write_text('[optimize]\npopulation = 4\ngenerations = 1\n[scenario]\nduration = "2 s"\n'
                    '[parameters]\n"convertor.area_ratio" = { min = 6, max = 10 }\n'
                    '[objectives]\ntorque_mean = "max"\n', encoding="utf-8")
    disk = mounts("ro", "ro,size=1m")
    _one_line(_alpc("optimize", str(spec), "--out", str(disk / "o"), "--no-progress"), "Read-only file system")
