"""How fast the command line answers, as a user starts it: each command a separate process.

    python benchmarks/bench_cli.py [--repeat 5]

Runs ``alpc --help``, ``alpc params show``, ``alpc simulate --no-plot`` and ``alpc simulate``
(warm: one untimed run first fills numba's on-disk cache), each ``--repeat`` times into fresh
temporary folders, and ``python -c "import numpy"`` as the floor no Python command can beat.
Prints one JSON line with the median wall time of each [s] and the targets of issue 7:
``--help`` within 0.3 s of the floor, warm ``simulate --no-plot`` under 1.0 s, ``simulate`` under
1.6 s. The machine's load average is printed too: on a busy machine the times are not the code's.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ALPC = [sys.executable, "-m", "alpc.cli"]
COMMANDS = {
    "numpy_floor_s": [sys.executable, "-c", "import numpy"],
    "help_s": ALPC + ["--help"],
    "params_show_s": ALPC + ["params", "show"],
    "simulate_no_plot_s": ALPC + ["simulate", "--no-plot", "--out", "{out}"],
    "simulate_s": ALPC + ["simulate", "--out", "{out}"],
}


def wall_time(command: list[str], workdir: Path) -> float:
    """Seconds from start to exit of one process; fails loudly if the command fails."""
    out = Path(tempfile.mkdtemp(dir=workdir)) / "out"
    argv = [a.replace("{out}", str(out)) for a in command]
    started = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    workdir = Path(tempfile.mkdtemp(prefix="alpc-bench-cli-"))
    try:
        wall_time(COMMANDS["simulate_s"], workdir)  # warm: numba's cache and the OS file cache
        medians = {}
        for key, command in COMMANDS.items():
            times = [wall_time(command, workdir) for _ in range(args.repeat)]
            medians[key] = round(statistics.median(times), 3)
            print(f"{key:20s} median {medians[key]:.3f} s  ({', '.join(f'{t:.2f}' for t in times)})",
                  file=sys.stderr)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    medians["help_above_floor_s"] = round(medians["help_s"] - medians["numpy_floor_s"], 3)
    medians["targets_met"] = (medians["help_above_floor_s"] <= 0.3 and medians["simulate_no_plot_s"] < 1.0
                              and medians["simulate_s"] < 1.6)
    medians["load_average_1min"] = round(os.getloadavg()[0], 2)
    print(json.dumps(medians))


if __name__ == "__main__":
    main()
