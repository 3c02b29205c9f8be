"""Package data: the SYNTHETIC demonstration data set (made by the model, not measured); see
README.md in this folder and :mod:`alpc.data.make_synthetic`, which regenerates it."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

SYNTHETIC_DATA = "paper_experiment_synthetic.csv"


def synthetic_data_path() -> Path:
    """Path of the shipped synthetic test-station record ``paper_experiment_synthetic.csv``."""
    return Path(str(resources.files(__name__) / SYNTHETIC_DATA))
