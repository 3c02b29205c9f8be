"""The paper's one-factor studies driven in the car: ``alpc study stroke --drive wltc-class1``.

The paper asks what stroke, area ratio and orifice do to the convertor's torque; a car designer
asks what they do to consumption, range and how well the car follows the cycle. Here each value of
a study is one drive of the car (``alpc.simulate`` with a car's set and a ``DriveScenario``), and
the report shows the drive's metrics against the parameter (docs/drive.md#studies). There are no
verdicts: the paper makes no claims about a car. The input-pressure study does not apply, because
the car's regulator sets the supply pressure (``regulator.max_set_pressure``), so
``supply.pressure`` is not an input of the drive.
"""
from __future__ import annotations

import math

import numpy as np

from alpc.errors import ScenarioError
from alpc.studies.paper_report import _display_factor, _ok, trend_figure
from alpc.studies.spec import metric_units, scenario_text
from alpc.io.columns import column

#: Studies whose parameter is an input of the car; the input-pressure study is not (see above).
DRIVE_STUDIES = ("stroke", "area_ratio", "orifice")


def check_drive_study(key: str) -> None:
    """Refuse a study whose parameter the car does not use, saying what to do instead."""
    if key not in DRIVE_STUDIES:
        raise ScenarioError(f"study {key} with --drive: the car's regulator sets the supply pressure, so "
                            f"supply.pressure is not an input of a drive; vary regulator.max_set_pressure with "
                            f"alpc sweep instead (docs/drive.md#sweeps); --drive takes {', '.join(DRIVE_STUDIES)} "
                            f"or paper (those three)")


def drive_panels(scenario) -> tuple[str, ...]:
    """The metrics drawn against the parameter: the range first on a range run, else the trace."""
    if scenario.repeat == "until-empty":
        return ("range", "tank_exergy_per_distance", "air_mass_per_distance", "rmsse")
    return ("tank_exergy_per_distance", "air_mass_per_distance", "rmsse", "time_outside_band")


def plot_drive_trends(res):
    """The drive's metrics against the study parameter (the paper's values as markers)."""
    units = metric_units(res.scenario)
    panels = [(column(m, units[m]),) * 2 for m in drive_panels(res.scenario)]
    return trend_figure(res, panels, f"{res.study.title} in the car: {scenario_text(res.scenario)} per design",
                        line_label="values run")


def _status(row, scenario, units) -> str:
    """'ok', or why the row is short: a failed run's message, or a drive that ended before the
    cycles asked for (the car lost the trace or the tank could not feed the regulator)."""
    if row["status"] != "ok":
        return f"{row['status']}: {row['message']}"
    done = row.get(column("cycles_completed", units["cycles_completed"]), math.nan)
    if scenario.repeat != "until-empty" and done < float(scenario.repeat) - 1e-9:
        return f"ok, but stopped after {done:.3g} of {scenario.repeat} cycles (car stalled, tank empty or tank cold)"
    return "ok"


def _table_block(res):
    units = metric_units(res.scenario)
    metrics = drive_panels(res.scenario) + ("distance_driven", "cycles_completed")
    factor = _display_factor(res)
    headers = [column(res.study.title, res.study.unit)] + [column(m, units[m]) for m in metrics] + ["status"]
    rows = []
    for _, row in res.table.iterrows():
        x = row[res.parameter_column()]
        mark = " (paper)" if np.any(np.isclose(x, res.paper_values)) else ""
        rows.append([f"{x / factor:g}{mark}"] + [row.get(column(m, units[m]), math.nan) for m in metrics]
                    + [_status(row, res.scenario, units)])
    return ("table", headers, rows)


def drive_report_blocks(results: dict, base_name: str, command: str) -> list:
    """The report of studies driven in the car, as blocks (alpc.io.report): per study a table of
    the drive's metrics and their trends."""
    from datetime import datetime, timezone

    from alpc.io.report import figure_png
    from alpc.version import __version__

    scenario = next(iter(results.values())).scenario
    blocks = [("h1", "alpc: the paper's studies driven in the car"),
              ("p", f"alpc {__version__}; `{command}`; run on {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC. "
                    f"Base set '{base_name}', {scenario_text(scenario)} per design (output step "
                    f"{scenario.output_step:g} s, rtol {scenario.rtol:g}); "
                    f"each design changes one parameter of the base set. The paper studies the convertor on a "
                    f"test bench and makes no claims about a car, so there are no verdicts here; the metrics "
                    f"are those of alpc drive (docs/drive.md).")]
    for key, res in results.items():
        failed = int((res.table["status"] != "ok").sum())
        blocks += [("h2", f"Study: {res.study.title}"), _table_block(res)]
        if failed:
            blocks.append(("warn", f"{failed} of {len(res.table)} drives failed; their rows say why"))
        if len(_ok(res)) >= 2:
            blocks.append(("img", f"study_{key}/drive_trends.png", f"{res.study.title}: the drive's metrics",
                           figure_png(plot_drive_trends(res))))
    return blocks
