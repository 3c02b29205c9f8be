"""The car on WLTC class 1 and a full range run of the default car, timed in one run, with the
detailed and the mean-value convertor (docs/theory/mean_value.md) side by side.

    python benchmarks/bench_drive.py [--params city-car] [--skip-range] [--fidelity both]
                                     [--repeat 1] [--baseline OTHER/src]

After one warm-up (compilation is cached on disk; reported as ``first_call_s``) one WLTC class 1
is timed (targets: under 10 s; ``realtime_factor`` = simulated seconds per wall second) and one
``--repeat until-empty`` range run (target: under 2 minutes). ``--fidelity both`` (the default)
does so for the detailed convertor (keys as before) and then for the mean-value one (keys
prefixed ``mean_value_``; its WLTC class 1 the median of :data:`MEAN_VALUE_RUNS` runs, its warm-up
also loads or builds the convertor's map: ``mean_value_map_s``, ``mean_value_map_detailed_runs``),
and reports the ratios ``speed_ratio_wltc_class1_wall`` and ``..._cpu`` (detailed / mean-value;
target at least 100) and the mean-value car's differences of range, tank exergy per km and RMSSE
(``mean_value_difference_*``, relative to the detailed). The last printed line is one JSON
object. Wall times depend on the machine's load: compare runs made together.

``--baseline OTHER/src`` times another source tree too (e.g. ``git archive COMMIT | tar -x -C
/tmp/old``), each measurement a fresh process of ``--fidelity`` (``detailed`` for a tree
without the mean-value convertor), the two trees alternating ``--repeat`` times: the JSON then
has each tree's medians (the other's prefixed ``baseline_``), their ratios ``speedup_*``
(baseline / this tree, of the WLTC wall time and of its CPU time, which another process on a
shared core does not inflate as much, for each fidelity timed) and both trees' CVODE work counts.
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


MEAN_VALUE_RUNS = 3


def measure(params: str, skip_range: bool, fidelity: str = "detailed") -> dict:
    """One fidelity's numbers; ``detailed`` drives the set as it is (so a tree without fidelities
    can be the baseline)."""
    from alpc import DriveScenario, simulate
    from alpc.parameters import load_parameter_set
    from alpc.parameters.cycles import DriveCycle, load_cycle

    if fidelity != "detailed":
        params = load_parameter_set(params).with_values({"convertor.fidelity": fidelity}, origin="bench_drive")

    def drive(cycle, repeat=1):
        return simulate(params, DriveScenario(cycle, repeat))

    out = {}
    if fidelity == "mean_value":
        from alpc.models.mean_value_map import convertor_map

        t0 = time.perf_counter()
        table = convertor_map(params)
        out.update(map_s=round(time.perf_counter() - t0, 2), map_detailed_runs=table.detailed_runs)
    started = time.perf_counter()
    warm = load_cycle("wltc-class1")
    drive(DriveCycle("warm-up", warm.time[:30], warm.speed[:30]))
    first_call = time.perf_counter() - started

    walls, cpus = [], []
    for _ in range(MEAN_VALUE_RUNS if fidelity == "mean_value" else 1):
        t0, c0 = time.perf_counter(), time.process_time()
        r = drive("wltc-class1")
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wltc_wall, wltc_cpu = statistics.median(walls), statistics.median(cpus)
    digits = 3 if fidelity == "mean_value" else 2
    out.update({"first_call_s": round(first_call, 2), "wltc_class1_wall_s": round(wltc_wall, digits),
           "wltc_class1_cpu_s": round(wltc_cpu, digits), "realtime_factor": round(float(r.t[-1]) / wltc_wall, 1),
           "wltc_class1_steps": r.statistics["steps"], "wltc_class1_reversals": r.statistics["reversals"],
           "work": {key: r.statistics[key] for key in WORK}})
    if not skip_range:
        t0 = time.perf_counter()
        s = drive("wltc-class1", "until-empty").summary()
        out.update(range_run_wall_s=round(time.perf_counter() - t0, 2), range=round(s["range"], 3),
                   range_end_reason=s["end_reason"], range_cycles=round(s["cycles_completed"], 3),
                   tank_exergy_per_distance=round(s["tank_exergy_per_distance"], 2), rmsse=round(s["rmsse"], 4))
    return out


def both(params: str, skip_range: bool) -> dict:
    """The detailed car's numbers, the mean-value car's (prefixed) and their ratios."""
    out = measure(params, skip_range)
    mean_value = measure(params, skip_range, "mean_value")
    out.update({f"mean_value_{key}": value for key, value in mean_value.items()})
    for key in ("wall", "cpu"):
        out[f"speed_ratio_wltc_class1_{key}"] = round(out[f"wltc_class1_{key}_s"] / mean_value[f"wltc_class1_{key}_s"],
                                                      1)
    if not skip_range:
        out["speed_ratio_range_run_wall"] = round(out["range_run_wall_s"] / mean_value["range_run_wall_s"], 1)
        for key in ("range", "tank_exergy_per_distance", "rmsse"):
            out[f"mean_value_difference_{key}"] = f"{mean_value[key] / out[key] - 1:+.2%}"
    return out


def compare(args) -> dict:
    """Both trees, alternating, each run a fresh process of this script."""
    here = str(Path(__file__).resolve().parents[1] / "src")
    trees = {"": here, "baseline_": str(Path(args.baseline).resolve())}
    runs = {prefix: [] for prefix in trees}
    for _ in range(args.repeat):
        for prefix, src in trees.items():
            command = [sys.executable, __file__, "--params", args.params, "--fidelity", args.fidelity] + (
                ["--skip-range"] if args.skip_range else [])
            done = subprocess.run(command, capture_output=True, text=True, check=True,
                                  env=dict(os.environ, PYTHONPATH=src))
            runs[prefix].append(json.loads(done.stdout.strip().splitlines()[-1]))
    out = {}
    for prefix, found in runs.items():
        for key in found[0]:
            values = [run[key] for run in found]
            out[prefix + key] = (round(statistics.median(values), 3) if isinstance(values[0], (int, float))
                                 and not isinstance(values[0], bool) else values[-1])
        for key in ("wltc_class1_wall_s", "mean_value_wltc_class1_wall_s"):
            if key in found[0]:
                out[prefix + key.replace("_s", "_runs")] = [run[key] for run in found]
    timed = ("wltc_class1_wall_s", "wltc_class1_cpu_s") + (() if args.skip_range else ("range_run_wall_s",))
    for key in timed + tuple("mean_value_" + key for key in timed):
        if key in out and "baseline_" + key in out:
            out[f"speedup_{key}"] = round(out["baseline_" + key] / out[key], 2)
    out["repeat"] = args.repeat
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--params", default="city-car")
    parser.add_argument("--skip-range", action="store_true")
    parser.add_argument("--baseline", help="another tree's src folder to time alongside, alternating")
    parser.add_argument("--repeat", type=int, default=1, help="rounds with --baseline (medians)")
    parser.add_argument("--fidelity", default="both", choices=("both", "detailed", "mean_value"),
                        help="which convertor (both: side by side, with the ratio; with --baseline in each "
                             "tree: detailed for a tree without the mean-value convertor)")
    args = parser.parse_args()
    if args.baseline:
        print(json.dumps(compare(args)))
    elif args.fidelity == "both":
        print(json.dumps(both(args.params, args.skip_range)))
    else:
        print(json.dumps(measure(args.params, args.skip_range, args.fidelity)))


if __name__ == "__main__":
    main()
