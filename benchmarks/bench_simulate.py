"""Fast path versus readable reference on the default scenario, side by side in one run.

    python benchmarks/bench_simulate.py [--duration 30] [--repeat 5] [--baseline OTHER/src [--rounds 3]]

The fast path is timed after one warm-up call (compilation is cached on disk and reported
separately as ``first_call_s``); the reference (plain numpy right-hand side, scipy BDF, as a
user would write it) is timed once per repeat as well. The last printed line is one JSON object
with fast_s, reference_s, speedup and the agreement of the per-cycle means.

``--baseline OTHER/src`` times another source tree's fast path too, each tree in fresh processes
that alternate ``--rounds`` times (``--repeat`` runs each): the JSON adds ``baseline_fast_s``
(the median of all its runs), ``speedup_over_baseline`` (baseline / this tree, also of the CPU
time: ``..._cpu``) and the baseline's speedup over the same reference.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def fast_only(args) -> dict:
    """This tree's fast path alone (a worker of --baseline): medians of wall and CPU time."""
    from alpc.parameters import load_parameter_set
    from alpc.simulation import simulate

    pset = load_parameter_set(args.params)
    fast = simulate(pset, duration=args.duration)
    walls, cpus = [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fast = simulate(pset, duration=args.duration)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return {"walls": walls, "cpus": cpus, "steps": fast.statistics["steps"],
            "work": {k: fast.statistics[k] for k in ("steps", "rhs_evaluations", "jacobian_rhs_evaluations",
                                                     "jacobian_evaluations", "linear_solver_setups")}}


def against_baseline(args, result: dict) -> None:
    here = str(Path(__file__).resolve().parents[1] / "src")
    trees = {"": here, "baseline_": str(Path(args.baseline).resolve())}
    found = {prefix: {"walls": [], "cpus": []} for prefix in trees}
    for _ in range(args.rounds):
        for prefix, src in trees.items():
            done = subprocess.run([sys.executable, __file__, "--fast-only", "--params", args.params, "--duration",
                                   str(args.duration), "--repeat", str(args.repeat)], capture_output=True, text=True,
                                  check=True, env=dict(os.environ, PYTHONPATH=src))
            run = json.loads(done.stdout.strip().splitlines()[-1])
            found[prefix]["walls"] += run["walls"]
            found[prefix]["cpus"] += run["cpus"]
            found[prefix]["work"] = run["work"]
    for prefix, runs in found.items():
        result[prefix + "fast_s_processes"] = round(statistics.median(runs["walls"]), 4)
        result[prefix + "fast_cpu_s"] = round(statistics.median(runs["cpus"]), 4)
        result[prefix + "work"] = runs["work"]
    result["baseline_fast_s"] = result.pop("baseline_fast_s_processes")
    result["speedup_over_baseline"] = round(result["baseline_fast_s"] / result["fast_s_processes"], 2)
    result["speedup_over_baseline_cpu"] = round(result["baseline_fast_cpu_s"] / result["fast_cpu_s"], 2)
    result["baseline_speedup"] = round(result["reference_s"] / result["baseline_fast_s"], 1)
    result["speedup_processes"] = round(result["reference_s"] / result["fast_s_processes"], 1)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--reference-repeat", type=int, default=2)
    parser.add_argument("--params", default="paper")
    parser.add_argument("--baseline", help="another tree's src folder to time alongside, alternating")
    parser.add_argument("--rounds", type=int, default=3, help="alternations with --baseline")
    parser.add_argument("--fast-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.fast_only:
        print(json.dumps(fast_only(args)))
        return

    started = time.perf_counter()
    from alpc.analysis import metrics
    from alpc.parameters import load_parameter_set
    from alpc.model.reference import simulate_reference
    from alpc.simulation import simulate

    pset = load_parameter_set(args.params)
    fast = simulate(pset, duration=args.duration)
    first_call = time.perf_counter() - started
    fast_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        fast = simulate(pset, duration=args.duration)
        fast_times.append(time.perf_counter() - t0)
    ref_times = []
    for _ in range(args.reference_repeat):
        t0 = time.perf_counter()
        ref = simulate_reference(pset, args.duration, t_eval=fast.t)
        ref_times.append(time.perf_counter() - t0)

    agreement = {}
    for signal in ("output_torque", "motor_speed", "motor_flow"):
        a = metrics.cycle_statistics(fast.t, fast[signal], fast.reversal_times)["mean"]
        b = metrics.cycle_statistics(ref.t, ref.signals[signal], ref.reversal_times)["mean"]
        agreement[f"{signal}_mean_rel_diff"] = abs(a - b) / abs(b)
    fast_s, reference_s = statistics.median(fast_times), statistics.median(ref_times)
    result = dict(
        params=args.params, duration=args.duration, fast_s=round(fast_s, 4), fast_runs=[round(t, 4) for t in fast_times],
        reference_s=round(reference_s, 3), reference_runs=[round(t, 3) for t in ref_times],
        speedup=round(reference_s / fast_s, 1), first_call_s=round(first_call, 2),
        fast_steps=fast.statistics["steps"], reference_nfev=ref.nfev, reversals=len(fast.reversal_times),
        max_reversal_time_diff_s=float(np.max(np.abs(np.array(ref.reversal_times) - fast.reversal_times))),
        **{k: float(f"{v:.2e}") for k, v in agreement.items()},
    )
    if args.baseline:
        against_baseline(args, result)
    print(f"fast path: median {fast_s:.3f} s over {args.repeat} runs; reference: {reference_s:.2f} s", file=sys.stderr)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
