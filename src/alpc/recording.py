"""A run written to a folder as it is simulated: ``timeseries.csv``, ``summary.json``,
``parameters.toml`` and ``overview.png``, with memory that does not grow with the duration.

:func:`record` takes the samples from :func:`alpc.simulation.simulate_blocks` one block at a
time and sends every block to the CSV (every sample, every signal, exact), to
:class:`alpc.analysis.streaming.WindowStatistics` (the summary's statistics, exact) and to a
min/max envelope for the figure (:class:`alpc.plotting.Envelope`); the full-resolution samples
of the last two blocks are kept for the figure's detail of the last cycles. A one-hour run at
the default 1 ms step holds about 40 MB instead of 5.6 GB.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from alpc.analysis.streaming import WindowStatistics
from alpc.io.outputs import CsvStream, write_json
from alpc.plotting import DISPLAY_BUCKETS, LONG_RUN_S, Envelope, last_cycles, plot_overview
from alpc.results import display_unit
from alpc.simulation import BLOCK_SAMPLES, METRIC_STEP, metric_stride, simulate_blocks  # METRIC_STEP: re-exported

_SUMMARY_TAGS = {"torque": "Nm", "speed": "rpm", "flow": "lpm", "pressure": "MPa"}  # as analysis.summary


@dataclasses.dataclass
class Recording:
    """What :func:`record` kept: the run as an envelope (``result``, for figures and counts),
    its exact ``summary``, the full-resolution ``detail`` of the last blocks, and the largest
    number of samples any part held at once (``peak_samples``, for the memory check)."""

    result: object
    summary: dict
    detail: object
    peak_samples: int
    blocks: int


def record(parameters, scenario, folder, plot: bool = True, on_progress=None, block: int = BLOCK_SAMPLES,
           figure=None) -> Recording:
    """Simulate ``parameters`` under ``scenario`` and write the run's files into ``folder``.

    The run is sampled at ``output_step / k`` with the smallest whole ``k`` that makes it at most
    :data:`METRIC_STEP`; the summary, figure and detail use every sample, and the CSV every k-th,
    which is the ``output_step`` grid itself.

    ``figure``: a :class:`alpc.io.figure_process.FigureProcess` that draws overview.png (the CLI
    forks one at its start, so matplotlib loads while this simulates) while the summary is written
    and the CSV finished here; it is closed before this returns, so when ``folder`` is removed after
    a failure no drawing can still be writing into it. By default the figure is drawn here."""
    folder = Path(folder)
    stride = metric_stride(scenario.output_step)
    written = scenario
    if stride > 1:
        scenario = dataclasses.replace(scenario, output_step=scenario.output_step / stride)
    n_total = int(round(scenario.duration / scenario.output_step)) + 1
    statistics = WindowStatistics()
    envelope = Envelope(-(-n_total // DISPLAY_BUCKETS))
    state = {"csv": None, "tail": [], "blocks": 0, "peak": 0}

    def on_block(t, signals, reversals):
        if state["csv"] is None:
            factors = {name: display_unit(name, _si_unit(name)) for name in signals}
            state["factors"] = factors
            headers = ["time [s]"] + [f"{name} [{unit or '-'}]" for name, (unit, _) in factors.items()]
            state["csv"] = CsvStream(folder / "timeseries.csv", headers, background=True)
        # fresh arrays (the product), so the background writer may read them while we go on
        keep = slice(None) if stride == 1 else (np.rint(t / scenario.output_step).astype(np.int64) % stride == 0)
        state["csv"].write([t[keep]] + [values[keep] * state["factors"][name][1] for name, values in signals.items()])
        statistics.add(t, signals, reversals)
        envelope.add(t, signals)
        state["tail"] = (state["tail"] + [(t.copy(), {k: v.copy() for k, v in signals.items()})])[-2:]
        state["blocks"] += 1
        state["peak"] = max(state["peak"], len(t) + statistics.kept_samples + sum(len(b[0]) for b in state["tail"]))

    try:  # the CSV's last block is formatted in the background while the summary and figure are made
        meta = simulate_blocks(parameters, scenario, on_block, block=block, on_progress=on_progress)
        t, signals = envelope.result()
        shown = dataclasses.replace(meta, t=t, signals=signals, scenario=written)  # the step asked for
        summary = shown.summary()
        _exact_statistics(summary, statistics)
        tail_t = np.concatenate([b[0] for b in state["tail"]])
        tail = {k: np.concatenate([b[1][k] for b in state["tail"]]) for k in signals}
        detail = last_cycles(dataclasses.replace(meta, t=tail_t, signals=tail))
        if plot and figure is not None:  # drawn by the other process while this one writes the rest
            drawn = _drawable(shown), _drawable(detail) if float(t[-1] - t[0]) > LONG_RUN_S else None
            figure.submit(plot_overview, drawn[0], folder / "overview.png", name="overview.png", summary=summary,
                          detail=drawn[1])
        write_json(folder / "summary.json", summary)
        (folder / "parameters.toml").write_text(meta.parameters.to_toml(), encoding="utf-8")
        if plot and figure is None:
            plot_overview(shown, folder / "overview.png", summary=summary, detail=detail)
        if state["csv"] is not None:
            state["csv"].close()
        if plot and figure is not None:
            figure.wait()
    finally:
        if state["csv"] is not None:
            state["csv"].close()
        if figure is not None:
            figure.close()
    return Recording(shown, summary, detail, state["peak"], state["blocks"])


def _drawable(result):
    """``result`` as the figure's process receives it (pickled): without the parameter set, whose
    label the title needs (a ParameterSet does not pickle: its values are read-only mappings), and
    without the scenario (the child would import the simulation, numba and all, to unpickle it)."""
    return dataclasses.replace(result, parameters=SimpleNamespace(label=result.parameters.label), scenario=None)


def _si_unit(name: str) -> str:
    from alpc.model import layout as L

    units = {slot.name: slot.unit for slot in L.STATES + L.SIGNALS}
    return units.get(name, "")


def _exact_statistics(summary: dict, statistics: WindowStatistics) -> None:
    """Replace the summary's sample statistics (computed on the envelope) by the exact ones."""
    summary["peak_pressure_whole_run_MPa"] = statistics.peak_delivery_pressure * 1e-6
    if summary.get("metric_cycles") is None:
        return
    for key, tag in _SUMMARY_TAGS.items():
        whole = statistics.window(key)
        summary[f"mean_{key}_{tag}"] = whole["mean"]
        summary[f"variance_{key}"] = whole["variance"]
        summary[f"cycle_means_{key}"] = list(statistics.cycle[key]["mean"])
        summary[f"cycle_variances_{key}"] = list(statistics.cycle[key]["variance"])
    summary["peak_pressure_MPa"] = statistics.window("pressure")["max"]
