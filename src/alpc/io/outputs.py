"""Writing a run's files atomically: everything goes to a temporary folder beside the target
and is moved into place only when all of it was written, so a failure leaves nothing half-done."""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


def _clean(value):
    """JSON-safe copy: NaN/inf -> None, numpy scalars -> Python numbers."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path, data) -> None:
    Path(path).write_text(json.dumps(_clean(data), indent=2) + "\n", encoding="utf-8")


@contextmanager
def staged_output(out_dir):
    """Yield a temporary folder; on success move its files into ``out_dir`` (created if needed)."""
    out = Path(out_dir)
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".alpc-stage-", dir=parent))
    try:
        yield stage
        out.mkdir(parents=True, exist_ok=True)
        for item in stage.iterdir():
            target = out / item.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            os.replace(item, target)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _round_significant(values, digits: int = 9):
    """Round a column to ``digits`` significant digits of its largest magnitude, so the CSV
    carries the solver's precision without 17-digit noise (about half the file size)."""
    import numpy as np

    peak = np.max(np.abs(values)) if len(values) else 0.0
    if not np.isfinite(peak) or peak == 0.0:
        return values
    return np.round(values, int(digits - 1 - np.floor(np.log10(peak))))


def write_table_csv(frame, path) -> None:
    """A DataFrame of floats as CSV through pyarrow (8x faster than pandas' formatted writer)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    rounded = frame.apply(lambda column: _round_significant(column.to_numpy()))
    pacsv.write_csv(pa.Table.from_pandas(rounded, preserve_index=False), str(path))


def write_result(result, folder, plot: bool = True) -> list[Path]:
    """timeseries.csv, summary.json and overview.png of ``result`` into ``folder``."""
    folder = Path(folder)
    written = []
    frame = result.to_dataframe()
    write_table_csv(frame, folder / "timeseries.csv")
    written.append(folder / "timeseries.csv")
    write_json(folder / "summary.json", result.summary())
    written.append(folder / "summary.json")
    (folder / "parameters.toml").write_text(result.parameters.to_toml(), encoding="utf-8")
    written.append(folder / "parameters.toml")
    if plot:
        result.plot(folder / "overview.png")
        written.append(folder / "overview.png")
    return written
