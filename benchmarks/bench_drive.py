"""The car on WLTC class 1 and a full range run of the default car, timed in one run.

    python benchmarks/bench_drive.py [--params city-car] [--skip-range] [--repeat 1] [--baseline OTHER/src]

After one warm-up (compilation is cached on disk; reported as ``first_call_s``) one WLTC class 1
is timed (targets: under 10 s; ``realtime_factor`` = simulated seconds per wall second) and one
``--repeat until-empty`` range run (target: under 2 minutes). The last printed line is one JSON
object. Wall times depend on the machine's load: compare runs made together.

``--baseline OTHER/src`` times another source tree too (e.g. ``git archive COMMIT | tar -x -C
/tmp/old``), each measurement a fresh process, the two trees alternating ``--repeat`` times: the
JSON then has each tree's medians (the other's prefixed ``baseline_``), their ratio ``speedup``
(baseline / this tree, of the WLTC wall time and of its CPU time, which another process on a
shared core does not inflate as much) and both trees' CVODE work counts.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

WORK = ("steps", "rhs_evaluations", "jacobian_rhs_evaluations", "jacobian_evaluations", "linear_solver_setups",
        "error_test_failures", "nonlinear_convergence_failures", "reversals")


def measure(params: str, skip_range: bool) -> dict:
    from alpc import DriveScenario, simulate
    from alpc.parameters.cycles import DriveCycle, load_cycle

    def drive(cycle, repeat=1):
        return simulate(params, DriveScenario(cycle, repeat))

    started = time.perf_counter()
    warm = load_cycle("wltc-class1")
    drive(DriveCycle("warm-up", warm.time[:30], warm.speed[:30]))
    first_call = time.perf_counter() - started

    t0, c0 = time.perf_counter(), time.process_time()
    r = drive("wltc-class1")
    wltc_wall, wltc_cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {"first_call_s": round(first_call, 2), "wltc_class1_wall_s": round(wltc_wall, 2),
           "wltc_class1_cpu_s": round(wltc_cpu, 2), "realtime_factor": round(float(r.t[-1]) / wltc_wall, 1),
           "wltc_class1_steps": r.statistics["steps"], "wltc_class1_reversals": r.statistics["reversals"],
           "work": {key: r.statistics[key] for key in WORK}}
    if not skip_range:
        t0 = time.perf_counter()
        s = drive("wltc-class1", "until-empty").summary()
        out.update(range_run_wall_s=round(time.perf_counter() - t0, 2), range=round(s["range"], 3),
                   range_end_reason=s["end_reason"], range_cycles=round(s["cycles_completed"], 3))
    return out


def compare(args) -> dict:
    """Both trees, alternating, each run a fresh process of this script."""
    here = str(Path(__file__).resolve().parents[1] / "src")
    trees = {"": here, "baseline_": str(Path(args.baseline).resolve())}
    runs = {prefix: [] for prefix in trees}
    for _ in range(args.repeat):
        for prefix, src in trees.items():
            command = [sys.executable, __file__, "--params", args.params] + (["--skip-range"] if args.skip_range else [])
            done = subprocess.run(command, capture_output=True, text=True, check=True,
                                  env=dict(os.environ, PYTHONPATH=src))
            runs[prefix].append(json.loads(done.stdout.strip().splitlines()[-1]))
    out = {}
    for prefix, found in runs.items():
        for key in found[0]:
            values = [run[key] for run in found]
            out[prefix + key] = (round(statistics.median(values), 2) if isinstance(values[0], (int, float))
                                 and not isinstance(values[0], bool) else values[-1])
        out[prefix + "wltc_class1_wall_runs"] = [run["wltc_class1_wall_s"] for run in found]
    for key in ("wltc_class1_wall_s", "wltc_class1_cpu_s") + (() if args.skip_range else ("range_run_wall_s",)):
        out[f"speedup_{key}"] = round(out["baseline_" + key] / out[key], 2)
    out["repeat"] = args.repeat
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--params", default="city-car")
    parser.add_argument("--skip-range", action="store_true")
    parser.add_argument("--baseline", help="another tree's src folder to time alongside, alternating")
    parser.add_argument("--repeat", type=int, default=1, help="rounds with --baseline (medians)")
    args = parser.parse_args()
    print(json.dumps(compare(args) if args.baseline else measure(args.params, args.skip_range)))


if __name__ == "__main__":
    main()
