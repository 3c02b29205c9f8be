"""Design optimisation: pymoo's NSGA-II / NSGA-III / GA driven generation by generation through
the sweep runner, with a resumable store, the Pareto front, its hypervolume and a knee point.

Why ask/tell (docs/optimisation.md): pymoo proposes a generation (``ask``), the generation is run
as one sweep by :func:`alpc.studies.runner.run_designs` (local processes, ``--dask-local``,
``--scheduler``), and the metrics go back (``tell``). Each generation has its own sweep store
(``generations/gen-NNN/``), so ``resume`` replays the stored generations through the same
ask/tell sequence: pymoo's random generator is seeded once and consumes the same draws, the
stored metrics read back bit for bit (JSON ``repr``), so the run continues exactly where an
uninterrupted one would be. pymoo's own checkpoints are not used.

Everything is minimised inside (a "max" objective is negated). A design is feasible when it
simulated, every objective and constrained metric is a finite number, and every constraint
holds; a failed design stays in the table, infeasible, and the search goes on.

The engine (:func:`optimise`) takes any ``evaluate(generation, designs) -> frame`` so the
analytic test problems run through the same loop as the model.
"""
from __future__ import annotations

import hashlib
import json
import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from alpc.studies.optimize_spec import Constraint, Objective
from alpc.studies.spec import ParameterRange

#: Reference point of the hypervolume in normalised objective space (0 = best, 1 = worst of the
#: final front on each objective, every objective minimised).
REFERENCE = 1.1
GENERATIONS_DIR = "generations"


def from_unit(r: ParameterRange, u: float) -> float:
    """A point u in [0, 1] -> the parameter's value [SI] (log-uniform for scale = "log"). A
    catalogue (``values``: standard bores, strokes, tank sizes) splits [0, 1] into as many equal
    bins, one value each, as pymoo rounds an integer variable: the search stays continuous, each
    design is one of the values."""
    if r.values is not None:
        k = len(r.values)
        return float(r.values[min(max(int(u * k), 0), k - 1)])
    value = r.low * (r.high / r.low) ** u if r.scale == "log" else r.low + u * (r.high - r.low)
    return float(min(max(value, r.low), r.high))


def to_unit(r: ParameterRange, value: float) -> float:
    """Inverse of :func:`from_unit` (a catalogue's value -> its bin's centre, the nearest value's)."""
    if r.values is not None:
        k = int(np.argmin(np.abs(np.asarray(r.values, float) - value)))
        return (k + 0.5) / len(r.values)
    if r.scale == "log":
        return math.log(value / r.low) / math.log(r.high / r.low)
    return (value - r.low) / (r.high - r.low)


@dataclass(frozen=True)
class Problem:
    """What is searched: ranges, objectives, constraints, and the algorithm's settings."""

    parameters: tuple[ParameterRange, ...]
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...] = ()
    method: str = "nsga2"
    population: int = 40
    generations: int = 25
    seed: int = 1

    @classmethod
    def from_spec(cls, spec) -> "Problem":
        return cls(spec.parameters, spec.objectives, spec.constraints, spec.method, spec.population,
                   spec.generations, spec.seed)


@dataclass
class Outcome:
    """An optimisation's data: every evaluation (table), the front, convergence and the choice."""

    problem: Problem
    evaluations: object            # pandas DataFrame, one row per design, all generations
    F: np.ndarray                  # objectives, minimised, one row per evaluation (NaN if undefined)
    feasible: np.ndarray           # bool per evaluation
    front: np.ndarray              # indices into evaluations of the feasible non-dominated designs
    convergence: object            # pandas DataFrame, one row per generation
    ideal: np.ndarray              # normalisation of the objective space (minimised sense)
    nadir: np.ndarray
    chosen: int                    # index of the knee point (or the single-objective optimum)
    attrs: dict = field(default_factory=dict)


def objective_matrix(values: dict[str, np.ndarray], objectives: Sequence[Objective]) -> np.ndarray:
    """Metric columns -> the objective matrix in minimised sense (max objectives negated)."""
    return np.column_stack([values[o.metric] * (-1.0 if o.direction == "max" else 1.0) for o in objectives])


def violations(values: dict[str, np.ndarray], status: np.ndarray, objectives, constraints) -> np.ndarray:
    """pymoo inequality constraints (<= 0 is satisfied): one per constraint, relative to its bound,
    and a last one that is 1 for a design that failed or has an undefined objective or metric."""
    n = len(status)
    undefined = status != "ok"
    for name in [o.metric for o in objectives] + [c.metric for c in constraints]:
        undefined = undefined | ~np.isfinite(values[name])
    columns = []
    for c in constraints:
        scale = abs(c.bound) if c.bound != 0.0 else 1.0
        g = (values[c.metric] - c.bound) / scale if c.operator == "<=" else (c.bound - values[c.metric]) / scale
        columns.append(np.where(undefined, 1.0, g))
    columns.append(np.where(undefined, 1.0, -1.0))
    return np.column_stack(columns) if columns else np.zeros((n, 0))


def make_algorithm(problem: Problem, n_obj: int):
    """NSGA-II (2-3 objectives), NSGA-III with Das-Dennis directions (4+) or a real-coded GA (one),
    each with pymoo's defaults (SBX crossover, polynomial mutation, duplicate elimination)."""
    if problem.method == "ga":
        from pymoo.algorithms.soo.nonconvex.ga import GA

        return GA(pop_size=problem.population, eliminate_duplicates=True)
    if problem.method == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3
        from pymoo.util.ref_dirs import get_reference_directions

        partitions = 1
        while math.comb(partitions + 1 + n_obj - 1, n_obj - 1) <= problem.population:
            partitions += 1
        directions = get_reference_directions("das-dennis", n_obj, n_partitions=partitions)
        return NSGA3(ref_dirs=directions, pop_size=max(problem.population, len(directions)))
    from pymoo.algorithms.moo.nsga2 import NSGA2

    return NSGA2(pop_size=problem.population, eliminate_duplicates=True)


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Row indices of the non-dominated rows of ``F`` (minimised), duplicates kept once."""
    if len(F) == 0:
        return np.zeros(0, dtype=int)
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    front = NonDominatedSorting().do(F, only_non_dominated_front=True)
    _, first = np.unique(F[front], axis=0, return_index=True)
    return np.sort(np.asarray(front)[first])


def normalise(F: np.ndarray, ideal: np.ndarray, nadir: np.ndarray) -> np.ndarray:
    span = np.where(nadir - ideal > 0.0, nadir - ideal, 1.0)
    return (F - ideal) / span


def hypervolume(F: np.ndarray, ideal: np.ndarray, nadir: np.ndarray, reference: float = REFERENCE) -> float:
    """Hypervolume of the points ``F`` (minimised) in the space normalised so that ``ideal`` -> 0
    and ``nadir`` -> 1 on every axis, against the reference point (``reference``, ..., ``reference``)
    (pymoo.indicators.hv.HV). Points beyond the reference add nothing."""
    if len(F) == 0:
        return 0.0
    from pymoo.indicators.hv import HV

    return float(HV(ref_point=np.full(F.shape[1], reference))(normalise(F, ideal, nadir)))


def knee_point(F: np.ndarray) -> int:
    """Index (into ``F``, a front, minimised) of the knee: the point farthest below the hyperplane
    through the front's extreme points once the front is normalised to [0, 1] per objective, i.e.
    the least sum of normalised objectives; for one objective, the optimum."""
    if F.shape[1] == 1:
        return int(np.argmin(F[:, 0]))
    ideal, nadir = F.min(axis=0), F.max(axis=0)
    return int(np.argmin(normalise(F, ideal, nadir).sum(axis=1)))


def _bounds(F, feasible, front):
    """Ideal and nadir of the final front; where the front is flat on an objective (one objective,
    a single point), the range of every feasible design instead."""
    ideal, nadir = F[front].min(axis=0), F[front].max(axis=0)
    flat = ~(nadir > ideal)
    if flat.any() and feasible.any():
        ideal = np.where(flat, F[feasible].min(axis=0), ideal)
        nadir = np.where(flat, F[feasible].max(axis=0), nadir)
    return ideal, nadir


def optimise(problem: Problem, evaluate: Callable, metric_column: Callable[[str], str] = lambda m: m,
             bounds: tuple | None = None, on_generation: Callable | None = None) -> Outcome:
    """Run the search. ``evaluate(generation, designs)`` gets the designs ({name: SI value}) of one
    generation and returns a table (pandas DataFrame) with a row per design in that order, columns
    ``metric_column(metric)`` for every objective and constraint, and ``status`` ('ok' or not).
    ``bounds`` (ideal, nadir in minimised sense) fixes the hypervolume's normalisation; by default
    it is the final front's. ``on_generation(g, frame)`` is called after each generation."""
    import pandas as pd
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.core.termination import NoTermination
    from pymoo.problems.static import StaticProblem

    objectives, constraints = problem.objectives, problem.constraints
    n_var, n_obj = len(problem.parameters), len(objectives)
    space = PymooProblem(n_var=n_var, n_obj=n_obj, n_ieq_constr=len(constraints) + 1,
                         xl=np.zeros(n_var), xu=np.ones(n_var))
    algorithm = make_algorithm(problem, n_obj)
    algorithm.setup(space, termination=NoTermination(), seed=problem.seed, verbose=False)
    metrics = list(dict.fromkeys([o.metric for o in objectives] + [c.metric for c in constraints]))
    frames, Fs, Gs = [], [], []
    for generation in range(problem.generations):
        population = algorithm.ask()
        X = population.get("X")
        designs = [{r.name: from_unit(r, float(u)) for r, u in zip(problem.parameters, x)} for x in X]
        frame = evaluate(generation, designs).reset_index(drop=True)
        values = {m: frame[metric_column(m)].to_numpy(dtype=float) for m in metrics}
        status = frame["status"].to_numpy(dtype=object)
        F = objective_matrix(values, objectives)
        G = violations(values, status, objectives, constraints)
        Evaluator().eval(StaticProblem(space, F=np.nan_to_num(F, nan=0.0, posinf=0.0, neginf=0.0), G=G),
                         population)
        algorithm.tell(infills=population)
        frame.insert(0, "generation", generation)
        frame["feasible"] = (G <= 0.0).all(axis=1)
        frame["violation"] = np.maximum(G, 0.0).sum(axis=1)
        frames.append(frame)
        Fs.append(F)
        Gs.append(G)
        if on_generation:
            on_generation(generation, frame)
    table = pd.concat(frames, ignore_index=True)
    F = np.vstack(Fs)
    feasible = table["feasible"].to_numpy(dtype=bool)
    index = np.flatnonzero(feasible)
    front = index[non_dominated(F[index])]
    if len(front) == 0:
        from alpc.errors import SolverError

        failed = int((table["status"] != "ok").sum())
        raise SolverError(f"no feasible design in {len(table)} evaluations ({failed} failed to simulate); "
                          f"widen the constraints or the ranges, or simulate longer")
    ideal, nadir = (np.asarray(bounds[0], float), np.asarray(bounds[1], float)) if bounds else \
        _bounds(F, feasible, front)
    generation_of = table["generation"].to_numpy()
    rows = []
    for g in range(problem.generations):
        seen = index[generation_of[index] <= g]
        so_far = seen[non_dominated(F[seen])] if len(seen) else seen
        row = {"generation": g, "evaluations": int((generation_of <= g).sum()),
               "feasible": len(seen), "front_size": len(so_far),
               "hypervolume": hypervolume(F[so_far], ideal, nadir),
               "reference_point": "(" + ", ".join([f"{REFERENCE:g}"] * n_obj) + ") normalised"}
        for j, o in enumerate(objectives):
            best = F[seen, j].min() if len(seen) else math.nan
            row[f"best_{o.metric}"] = -best if o.direction == "max" else best
        rows.append(row)
    chosen = int(front[knee_point(F[front])])
    return Outcome(problem, table, F, feasible, front, pd.DataFrame(rows), ideal, nadir, chosen)


@contextmanager
def shared_cluster(scheduler=None, dask_local=None, workers=None):
    """Yield (scheduler, dask_local) for a run of many sweeps: with ``dask_local`` one local Dask
    cluster is started here and shared by every sweep (a cluster per generation costs seconds each);
    a local run shares one process pool the same way (:func:`alpc.studies.runner.shared_pool`)."""
    if not dask_local:
        if scheduler:
            yield scheduler, None
        else:
            from alpc.studies.runner import shared_pool

            with shared_pool(workers):
                yield None, None
        return
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=dask_local, threads_per_worker=1, processes=True, dashboard_address=":0")
    try:
        yield cluster.scheduler_address, None
    finally:
        cluster.close()


# --- the model: each generation is one sweep --------------------------------------------------

def problem_fingerprint(spec) -> str:
    """Digest of everything that decides the run (ranges, objectives, constraints, settings, base
    values, scenario): a resumed run must be the same problem."""
    data = {"parameters": [repr(r) for r in spec.parameters], "objectives": [repr(o) for o in spec.objectives],
            "constraints": [repr(c) for c in spec.constraints], "method": spec.method,
            "population": spec.population, "generations": spec.generations, "seed": spec.seed,
            "base": sorted(spec.base.values.items()), "scenario": spec.scenario.to_dict()}
    return hashlib.sha256(json.dumps(data, allow_nan=True, default=str).encode()).hexdigest()


class ModelEvaluator:
    """``evaluate(generation, designs)`` for the model: one :func:`run_designs` sweep per generation
    into ``out/generations/gen-NNN`` (the store makes it resumable), ids prefixed ``gNNN-``."""

    def __init__(self, spec, out_dir, resume=False, workers=None, scheduler=None, dask_local=None,
                 progress=True):
        self.spec, self.out = spec, Path(out_dir)
        self.resume, self.progress = resume, progress
        self.executor = dict(workers=workers, scheduler=scheduler, dask_local=dask_local)
        self.resumed = 0
        self.seconds = 0.0

    def check_out(self) -> None:
        """Refuse an output folder that holds another problem (or this one without --resume)."""
        from alpc.errors import ScenarioError
        from alpc.io.outputs import write_json

        marker = self.out / "optimize-fingerprint.json"
        fingerprint = problem_fingerprint(self.spec)
        if marker.exists():
            stored = json.loads(marker.read_text(encoding="utf-8")).get("fingerprint")
            if stored != fingerprint:
                raise ScenarioError(f"{self.out} holds a different optimisation (other ranges, objectives, "
                                    f"settings, base set or scenario); choose another --out")
            if not self.resume and (self.out / GENERATIONS_DIR).exists():
                raise ScenarioError(f"{self.out} already holds this optimisation; pass --resume to continue "
                                    f"it, or choose another --out")
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            write_json(marker, {"fingerprint": fingerprint, "spec": self.spec.origin})
        except OSError as exc:  # a read-only or full disk: one line, before any run
            raise ScenarioError(f"--out {self.out}: the optimisation store cannot be created there "
                                f"({exc.strerror})") from None

    def __call__(self, generation: int, designs):
        from alpc.studies.runner import run_designs

        folder = self.out / GENERATIONS_DIR / f"gen-{generation:03d}"
        label = f"alpc optimize: generation {generation + 1} of {self.spec.generations}"
        frame = run_designs(self.spec.base, designs, self.spec.scenario, out_dir=folder, resume=self.resume,
                            progress=label if self.progress else False, write_tables=False, **self.executor)
        self.resumed += frame.attrs.get("resumed", 0)
        self.seconds += frame.attrs.get("seconds", 0.0)
        frame["design_id"] = [f"g{generation:03d}-{i}" for i in frame["design_id"]]
        return frame


def reference_designs(spec) -> list[tuple[str, dict]]:
    """Designs marked on the front: the base set, and (for the paper's base) the paper's one-at-a-time
    values of the searched parameters and its recommended input pressure 0.65 MPa, where in range."""
    from alpc.studies.paper import STUDIES
    from alpc.parameters.units import to_si

    names = [r.name for r in spec.parameters]
    ranges = {r.name: r for r in spec.parameters}
    out = [("base", {names[0]: spec.base[names[0]]})]
    if spec.base.name != "paper":
        return out
    for study in STUDIES.values():
        if study.parameter not in ranges:
            continue
        factor = to_si(f"1 {study.unit}", study.spec, "") if study.unit else 1.0
        for v in study.paper_values:
            value = v * factor
            if not np.isclose(value, spec.base[study.parameter]) and \
                    ranges[study.parameter].low <= value <= ranges[study.parameter].high:
                out.append((paper_label(study, v), {study.parameter: value}))
    if "supply.pressure" in ranges and ranges["supply.pressure"].low <= 0.65e6 <= ranges["supply.pressure"].high:
        out.append(("paper choice 0.65 MPa", {"supply.pressure": 0.65e6}))
    return out


def paper_label(study, value: float) -> str:
    """Label of the paper's one-at-a-time design ``value`` (in the study's unit) of ``study``."""
    return f"paper {study.key} {value:g}{(' ' + study.unit) if study.unit else ''}"


def one_at_a_time_labels(spec, key: str) -> list[str]:
    """Labels of the paper's three designs of study ``key`` in the reference table (the base set's
    value is labelled "base")."""
    from alpc.studies.paper import STUDIES
    from alpc.parameters.units import to_si

    study = STUDIES[key]
    factor = to_si(f"1 {study.unit}", study.spec, "") if study.unit else 1.0
    return ["base" if np.isclose(v * factor, spec.base[study.parameter]) else paper_label(study, v)
            for v in study.paper_values]


def evaluate_references(spec, out_dir, resume, executor, progress):
    """Run :func:`reference_designs` as one small sweep (``out/reference``); a table with a label column."""
    from alpc.studies.runner import run_designs

    labelled = reference_designs(spec)
    frame = run_designs(spec.base, [d for _, d in labelled], spec.scenario, out_dir=Path(out_dir) / "reference",
                        resume=resume, progress="alpc: the reference designs" if progress else False, **executor)
    frame.insert(0, "label", [label for label, _ in labelled])
    return frame


def chosen_parameter_set(spec, outcome: Outcome, command: str):
    """The chosen design as a full parameter set with provenance (what ``alpc simulate --params`` reads)."""
    from alpc.parameters import ParameterSet
    from alpc.studies.runner import parameter_column
    from alpc.version import __version__

    row = outcome.evaluations.iloc[outcome.chosen]
    changes = {r.name: float(row[parameter_column(r.name)]) for r in spec.parameters}
    pset = spec.base.with_values(changes, origin=f"alpc optimize {spec.origin}")
    how = "knee point of the Pareto front" if len(spec.objectives) > 1 else "optimum of the single objective"
    objectives = ", ".join(f"{o.direction} {o.metric}" for o in spec.objectives)
    source = dict(spec.base.source)
    source.update(name=f"optimised-{spec.base.name}", title=f"{how} of {spec.origin}",
                  extends=None, optimisation=(f"{command}: {spec.method}, population {spec.population}, "
                                              f"generations {spec.generations}, seed {spec.seed}; objectives "
                                              f"{objectives}; design {row['design_id']} (generation "
                                              f"{int(row['generation'])}); alpc {__version__}"),
                  base_set=spec.base.name)
    source = {k: v for k, v in source.items() if v is not None}
    provenance = dict(pset.provenance)
    provenance.update({name: f"O: chosen by alpc optimize ({row['design_id']})" for name in changes})
    return ParameterSet(pset.name, pset.values, pset.origins, source, provenance)
