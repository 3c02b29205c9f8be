"""The sweep store (alpc.studies.store) on a temporary folder: write, read back, resume,
refuse, lock, and the atomic file replacement. Oracle: the contract in the module docstring and
docs/sweeps.md (one committed row per design, floats back bit for bit, a store is resumed only by
its own sweep and only with resume=True)."""
import math
import sqlite3

import pytest

from alpc.errors import ScenarioError
from alpc.studies.store import STORE_NAME, SweepStore, read_store, replace_file


def _row(i, value, status="ok"):
    return {"design_id": f"d{i:03d}", "status": status, "torque_mean [N m]": value, "message": ""}


def test_rows_read_back_bit_for_bit(tmp_path):
    """Floats that do not survive a decimal round trip at 15 digits, NaN and infinity come back
    exactly (repr-based JSON), by position, from the store and from read_store."""
    values = [0.1 + 0.2, 1 / 3, 2.0750909952075984, math.nan, math.inf, -0.0]
    with SweepStore(tmp_path, "fp", len(values), resume=False) as store:
        for i, v in enumerate(values):
            store.add(i, _row(i, v))
        back = store.rows()
    on_disk = read_store(tmp_path)
    assert sorted(back) == list(range(len(values))) == [r["position"] for r in on_disk]
    for i, v in enumerate(values):
        for got in (back[i]["torque_mean [N m]"], on_disk[i]["row"]["torque_mean [N m]"]):
            assert (math.isnan(got) and math.isnan(v)) or (got == v and math.copysign(1, got) == math.copysign(1, v))
    assert {r["session"] for r in on_disk} == {1}
    assert all(r["design_id"] == f"d{r['position']:03d}" and r["status"] == "ok" for r in on_disk)


def test_a_used_store_is_refused_without_resume_and_resumed_with_it(tmp_path):
    """A store holding rows refuses a new sweep unless resume=True; resuming keeps the first
    session's rows untouched, numbers the new session 2, and stores its rows with it."""
    with SweepStore(tmp_path, "fp", 4, resume=False) as store:
        store.add(0, _row(0, 1.0))
        store.add(2, _row(2, 3.0, status="failed"))
    first = read_store(tmp_path)
    with pytest.raises(ScenarioError, match=r"already holds a sweep \(2 designs in sweep-store.sqlite\); pass --resume"):
        SweepStore(tmp_path, "fp", 4, resume=False)
    with SweepStore(tmp_path, "fp", 4, resume=True) as store:
        assert store.session == 2
        assert sorted(store.rows()) == [0, 2]
        store.add(1, _row(1, 2.0))
    after = read_store(tmp_path)
    assert [r for r in after if r["session"] == 1] == first
    assert [(r["position"], r["session"]) for r in after] == [(0, 1), (1, 2), (2, 1)]
    assert after[2]["status"] == "failed"


def test_another_sweep_cannot_resume_it(tmp_path):
    """The fingerprint (base set, designs, scenario) must match to resume."""
    with SweepStore(tmp_path, "fingerprint A", 2, resume=False) as store:
        store.add(0, _row(0, 1.0))
    with pytest.raises(ScenarioError, match="holds a different sweep"):
        SweepStore(tmp_path, "fingerprint B", 2, resume=True)


def test_an_empty_store_is_started_afresh(tmp_path):
    """A store without rows (the first run never finished a design) is no obstacle, and takes
    the new sweep's fingerprint: the old one no longer binds it."""
    SweepStore(tmp_path, "fingerprint A", 2, resume=False).close()
    with SweepStore(tmp_path, "fingerprint B", 2, resume=False) as store:
        store.add(0, _row(0, 1.0))
    with SweepStore(tmp_path, "fingerprint B", 2, resume=True) as store:
        assert sorted(store.rows()) == [0]


def test_one_position_is_stored_once(tmp_path):
    """A design is one row: storing the same position twice is refused by the table's key."""
    with SweepStore(tmp_path, "fp", 2, resume=False) as store:
        store.add(0, _row(0, 1.0))
        with pytest.raises(sqlite3.IntegrityError, match="UNIQUE constraint failed"):
            store.add(0, _row(0, 2.0))
        assert store.rows()[0]["torque_mean [N m]"] == 1.0


def test_a_running_sweep_locks_its_folder(tmp_path):
    """While one store is open a second sweep on the same folder is refused; after close it may open."""
    with SweepStore(tmp_path, "fp", 2, resume=False):
        with pytest.raises(ScenarioError, match="another sweep is running in"):
            SweepStore(tmp_path, "fp", 2, resume=True)
    SweepStore(tmp_path, "fp", 2, resume=True).close()


def test_a_file_that_is_not_a_store_is_one_clear_error(tmp_path):
    (tmp_path / STORE_NAME).write_bytes(b"this is not SQLite" * 100)
    with pytest.raises(ScenarioError, match=f"{STORE_NAME} is not a usable sweep store"):
        SweepStore(tmp_path, "fp", 2, resume=True)
    assert read_store(tmp_path / "nowhere") == []


def test_replace_file_is_atomic(tmp_path):
    """The target is either the old or the complete new file: a writer that fails leaves the old
    content and no temporary file behind."""
    target = tmp_path / "table.csv"
    target.write_text("old")

    def failing(path):
        path.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        replace_file(target, failing)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
    replace_file(target, lambda path: path.write_text("new"))
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
