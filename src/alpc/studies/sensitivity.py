"""Global sensitivity: SALib's Sobol' (S1, ST with bootstrap intervals, S2 on request) and Morris
(mu*, sigma) on design metrics, the sample run through the sweep runner (docs/sensitivity.md).

The sample is drawn in the unit cube and mapped to each parameter's range (log-uniform for
``scale = "log"``), so the indices are those of the inputs as sampled. SALib cannot use failed
runs: a Sobol' sample with any failed or undefined (NaN) value is not analysed; the failures are
counted and located (:class:`SampleFailure`, exit 3). For Morris, whole trajectories holding a
failure are dropped and the report says how many.

A ``[drive]`` table in place of ``[scenario]`` makes every design a drive of the car, and the
drive's metrics (``tank_exergy_per_distance``, ``range``, ...) the ones analysed.

The engine (:func:`analyse_sample`, :func:`run_sensitivity`) takes any
``evaluate(designs) -> frame`` so the Ishigami function runs through the same code as the model.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from alpc.errors import ScenarioError, SolverError
from alpc.io.files import read_config
from alpc.parameters import ParameterSet
from alpc.simulation import Scenario
from alpc.studies.optimize import from_unit
from alpc.studies.optimize_spec import check_metric, parse_parameters
from alpc.studies.spec import (MAX_DESIGNS, MAX_SEED, ParameterRange, ScenarioMetrics, _integer, _load_base,
                               metric_units, parse_run_scenario, settings_table)

METHODS = ("sobol", "morris")
_TABLES = ("sensitivity", "scenario", "drive", "parameters", "metrics")
_KEYS = ("method", "base", "samples", "seed", "second_order", "levels", "resamples")
MAX_LEVELS = 1000       # Morris grid levels
MAX_RESAMPLES = 100_000  # bootstrap resamples of the confidence intervals
SETTLED = 0.05  # an index has settled when it moves by at most this between N/2 and N


class SampleFailure(SolverError):
    """Designs of a Sobol' sample failed: the indices would be wrong, so none are returned."""


@dataclass(frozen=True)
class SensitivitySpec(ScenarioMetrics):
    origin: str
    method: str
    base: ParameterSet | None
    parameters: tuple[ParameterRange, ...]
    scenario: Scenario | None
    metrics: tuple[str, ...]
    samples: int = 512
    seed: int = 1
    second_order: bool = False
    levels: int = 4
    resamples: int = 100


@dataclass
class SensitivityOutcome:
    spec: SensitivitySpec
    sample: object                  # pandas DataFrame: the sample table (sweep-table columns)
    indices: object                 # pandas DataFrame: one row per metric and parameter
    convergence: object             # pandas DataFrame: indices at N/4, N/2, N
    second_order: object = None     # pandas DataFrame (Sobol' with second_order) or None
    dropped: int = 0                # Morris trajectories dropped for failures
    warnings: list = field(default_factory=list)


def parse_sensitivity_spec(data: dict, origin: str = "sensitivity spec", folder: Path | str = ".",
                           duration: float | None = None) -> SensitivitySpec:
    data = dict(data)
    labels = data.pop(_OVERRIDDEN, {})  # --samples: named as the user wrote it
    settings = settings_table(data, _TABLES, "sensitivity", _KEYS, origin)
    where = f"{origin} [sensitivity]"
    method = settings.get("method", "sobol")
    if method not in METHODS:
        raise ScenarioError(f"{where} method = {method!r} must be \"sobol\" or \"morris\"")
    for key, owner in (("levels", "morris"), ("second_order", "sobol")):  # a key of the other method
        if key in settings and method != owner:
            other = "Morris" if owner == "morris" else "Sobol'"
            raise ScenarioError(f"{where} {key} is for method = \"{owner}\" ({other}), not {method!r}; remove it "
                                f"or set method = \"{owner}\"")
    samples = _integer(settings.get("samples", 512), labels.get("samples", f"{where} samples"), 2, MAX_DESIGNS)
    if method == "sobol" and samples & (samples - 1):
        below = 1 << (samples.bit_length() - 1)
        raise ScenarioError(f"{labels.get('samples', f'{where} samples')} = {samples} must be a power of two for "
                            f"Sobol' (Saltelli) "
                            f"sampling; did you mean {below} or {below * 2}?")
    seed = _integer(settings.get("seed", 1), f"{where} seed", 0, MAX_SEED)
    second = settings.get("second_order", False)
    if not isinstance(second, bool):
        raise ScenarioError(f"{where} second_order = {second!r} must be true or false")
    levels = _integer(settings.get("levels", 4), f"{where} levels", 2, MAX_LEVELS)
    resamples = _integer(settings.get("resamples", 100), f"{where} resamples", 10, MAX_RESAMPLES)
    base = _load_base(settings.get("base", "paper"), origin, Path(folder))
    scenario = parse_run_scenario(data, origin, base, duration)
    parameters = parse_parameters(base, data.get("parameters"), origin)
    if len(parameters) < 2:
        raise ScenarioError(f"{origin} [parameters] has {len(parameters)} range; sensitivity needs at least two")
    D = len(parameters)
    runs = samples * ((2 * D + 2 if second else D + 2) if method == "sobol" else D + 1)
    if runs > MAX_DESIGNS:  # counted before the sample is drawn
        per = f"(2D + 2) = {2 * D + 2}" if method == "sobol" and second else (
            f"(D + 2) = {D + 2}" if method == "sobol" else f"(D + 1) = {D + 1}")
        raise ScenarioError(f"{labels.get('samples', f'{where} samples')} = {samples} needs {samples} x {per} = "
                            f"{runs} runs, more than {MAX_DESIGNS}; use fewer samples")
    table = data.get("metrics", {})
    names = table.get("names") if isinstance(table, dict) else None
    if not isinstance(names, list) or not names:
        raise ScenarioError(f"{origin} [metrics] needs names = [\"{next(iter(metric_units(scenario)))}\", ...]")
    metrics = tuple(check_metric(n, f"{origin} [metrics] names", metric_units(scenario)) for n in names)
    return SensitivitySpec(origin, method, base, parameters, scenario, metrics, samples, seed, second, levels,
                           resamples)


def read_sensitivity_spec(path, duration: float | None = None, samples: int | None = None) -> SensitivitySpec:
    """Read and check a sensitivity spec file (docs/sensitivity.md)."""
    path = Path(path)
    data = read_config(path, f"sensitivity spec {path}", ScenarioError)
    _override(data, samples)
    return parse_sensitivity_spec(data, origin=str(path), folder=path.parent, duration=duration)


_OVERRIDDEN = object()  # key of the labels of the values an option put into the spec's data


def _override(data: dict, samples) -> None:
    if samples is not None and isinstance(data.get("sensitivity", {}), dict):
        data.setdefault("sensitivity", {})["samples"] = samples
        data[_OVERRIDDEN] = {"samples": "--samples"}


#: ``alpc sensitivity paper``: the paper's four parameters over its own ranges.
PAPER_SPEC = {
    "sensitivity": {"method": "sobol", "base": "paper", "samples": 128, "seed": 1},
    # every design averaged over the same three cycles after start-up, however slow it is
    "scenario": {"cycles": 3, "duration": "60 s"},
    "parameters": {"convertor.stroke": {"min": "0.7 m", "max": "1.1 m"},
                   "convertor.area_ratio": {"min": 6, "max": 10},
                   "hydraulics.orifice_diameter": {"min": "2.5 mm", "max": "3.5 mm"},
                   "supply.pressure": {"min": "0.5 MPa", "max": "0.7 MPa"}},
    "metrics": {"names": ["torque_mean", "torque_cycle_variance", "speed_mean", "air_mass_per_cycle",
                          "efficiency_shaft_over_air_exergy"]},
}


def paper_spec(duration: float | None = None, samples: int | None = None) -> SensitivitySpec:
    import copy

    data = copy.deepcopy(PAPER_SPEC)
    _override(data, samples)
    return parse_sensitivity_spec(data, origin="paper", duration=duration)


def salib_problem(spec) -> dict:
    return {"num_vars": len(spec.parameters), "names": [r.name for r in spec.parameters],
            "bounds": [[0.0, 1.0]] * len(spec.parameters)}


def unit_sample(spec) -> np.ndarray:
    """The sample in the unit cube: Saltelli/Sobol' (N (D + 2) rows, N (2D + 2) with second order;
    rows grouped per base point) or Morris (``samples`` trajectories of D + 1 rows)."""
    problem = salib_problem(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if spec.method == "sobol":
            from SALib.sample import sobol

            return sobol.sample(problem, spec.samples, calc_second_order=spec.second_order, scramble=True,
                                seed=spec.seed)
        from SALib.sample import morris

        return morris.sample(problem, spec.samples, num_levels=spec.levels, seed=spec.seed)


def designs_of(spec, X: np.ndarray) -> list[dict]:
    return [{r.name: from_unit(r, float(u)) for r, u in zip(spec.parameters, x)} for x in X]


def _analyse(spec, X, Y, count: int | None = None) -> dict:
    """SALib on the first ``count`` base points (Sobol') or trajectories (Morris) of one metric."""
    problem = salib_problem(spec)
    D = len(spec.parameters)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if spec.method == "sobol":
            from SALib.analyze import sobol

            step = 2 * D + 2 if spec.second_order else D + 2
            n = count * step if count else len(Y)
            return sobol.analyze(problem, Y[:n], calc_second_order=spec.second_order, num_resamples=spec.resamples,
                                 conf_level=0.95, seed=spec.seed)
        from SALib.analyze import morris

        n = count * (D + 1) if count else len(Y)
        return morris.analyze(problem, X[:n], Y[:n], num_resamples=spec.resamples, conf_level=0.95,
                              num_levels=spec.levels, seed=spec.seed)


def _rows(spec, metric, result, n) -> list[dict]:
    rows = []
    for j, r in enumerate(spec.parameters):
        row = {"metric": metric, "parameter": r.name, "N": n}
        keys = ("S1", "S1_conf", "ST", "ST_conf") if spec.method == "sobol" else ("mu_star", "mu_star_conf", "sigma", "mu")
        row.update({k: float(result[k][j]) for k in keys})
        rows.append(row)
    return rows


def failure_summary(spec, X: np.ndarray, bad: np.ndarray) -> str:
    """Where the failed designs sit: per parameter, the share of them in the lower and upper
    quarter of its range; the parameters where they crowd are named first."""
    parts = []
    for j, r in enumerate(spec.parameters):
        u = X[bad, j]
        low, high = float(np.mean(u < 0.25)), float(np.mean(u > 0.75))
        parts.append((max(low, high), f"{r.name}: {high:.0%} in the upper and {low:.0%} in the lower quarter"))
    parts.sort(key=lambda p: -p[0])
    return "; ".join(p[1] for p in parts)


def analyse_sample(spec, X: np.ndarray, frame, metric_column: Callable[[str], str] = lambda m: m) -> SensitivityOutcome:
    """Indices of every metric from the sample ``X`` (unit cube) and its evaluated table ``frame``."""
    import pandas as pd

    D = len(spec.parameters)
    values = {m: frame[metric_column(m)].to_numpy(dtype=float) for m in spec.metrics}
    bad = frame["status"].to_numpy(dtype=object) != "ok"
    for m in spec.metrics:
        bad = bad | ~np.isfinite(values[m])
    dropped, notes = 0, []
    keep = np.ones(len(X), dtype=bool)
    if bad.any():
        if spec.method == "sobol":
            first = frame[bad].iloc[0]
            message = str(first.get("message", "")) or "undefined metric (NaN)"
            raise SampleFailure(f"{int(bad.sum())} of {len(X)} designs of the Sobol' sample failed or gave NaN "
                                f"metrics, so no indices are returned; they cluster at {failure_summary(spec, X, bad)}. "
                                f"First: {first.get('design_id', '')}: {message}. Narrow the ranges or simulate "
                                f"longer (failures.csv lists them)")
        trajectories = bad.reshape(-1, D + 1).any(axis=1)
        dropped = int(trajectories.sum())
        if dropped == len(trajectories) or len(trajectories) - dropped < 2:
            raise SampleFailure(f"{dropped} of {len(trajectories)} Morris trajectories hold failed designs; fewer "
                                f"than two remain. They cluster at {failure_summary(spec, X, bad)}")
        keep = np.repeat(~trajectories, D + 1)
        notes.append(f"{dropped} of {len(trajectories)} Morris trajectories were dropped because they hold "
                     f"{int(bad.sum())} failed designs ({failure_summary(spec, X, bad)}); the indices use the other "
                     f"{len(trajectories) - dropped}")
    Xk = X[keep]
    total = spec.samples if spec.method == "sobol" else int(keep.sum()) // (D + 1)
    rows, conv, second = [], [], []
    for m in spec.metrics:
        Y = values[m][keep]
        result = _analyse(spec, Xk, Y)
        rows += _rows(spec, m, result, total)
        if spec.method == "sobol" and spec.second_order:
            for i in range(D):
                for j in range(i + 1, D):
                    second.append({"metric": m, "parameter_1": spec.parameters[i].name,
                                   "parameter_2": spec.parameters[j].name, "S2": float(result["S2"][i, j]),
                                   "S2_conf": float(result["S2_conf"][i, j])})
        for count in sorted({max(total // 4, 2), max(total // 2, 2), total}):
            sub = result if count == total else _analyse(spec, Xk, Y, count)
            conv += _rows(spec, m, sub, count)
    indices = pd.DataFrame(rows).drop(columns="N")
    convergence = pd.DataFrame(conv)
    key = "ST" if spec.method == "sobol" else "mu_star"
    for m in spec.metrics:
        c = convergence[convergence["metric"] == m]
        half, full = sorted(c["N"].unique())[-2:] if c["N"].nunique() > 1 else (None, None)
        if half is None:
            continue
        a = c[c["N"] == half].set_index("parameter")[key]
        b = c[c["N"] == full].set_index("parameter")[key]
        scale = 1.0 if spec.method == "sobol" else max(float(b.abs().max()), 1e-300)
        moved = ((a - b).abs() / scale)
        for name, change in moved.items():
            if change > SETTLED:
                notes.append(f"{m}: {key} of {name} moved by {change:.3f}{'' if spec.method == 'sobol' else ' of the largest'} "
                             f"between N = {half} and N = {full}: not settled; use more samples")
    return SensitivityOutcome(spec, frame, indices, convergence, pd.DataFrame(second) if second else None,
                              dropped, notes)


def run_sensitivity(spec, evaluate: Callable, metric_column: Callable[[str], str] = lambda m: m) -> SensitivityOutcome:
    """Draw the sample, run ``evaluate(designs) -> frame`` (one row per design, in order) and analyse."""
    X = unit_sample(spec)
    frame = evaluate(designs_of(spec, X)).reset_index(drop=True)
    try:
        return analyse_sample(spec, X, frame, metric_column)
    except SampleFailure as exc:
        exc.sample = frame
        raise


def model_evaluator(spec, out_dir, resume=False, workers=None, scheduler=None, dask_local=None, progress=True):
    """``evaluate(designs)`` for the model: one resumable sweep into ``out/sample``."""
    from alpc.studies.runner import run_designs

    def evaluate(designs):
        return run_designs(spec.base, designs, spec.scenario, workers=workers, scheduler=scheduler,
                           dask_local=dask_local, out_dir=Path(out_dir) / "sample", resume=resume,
                           progress=f"alpc sensitivity: {spec.method} sample" if progress else False)

    return evaluate


def model_sample_size(spec) -> int:
    D = len(spec.parameters)
    if spec.method == "sobol":
        return spec.samples * ((2 * D + 2) if spec.second_order else (D + 2))
    return spec.samples * (D + 1)

