"""The design explorer: ``explore(parameters, scenario)`` (framework-free, :mod:`alpc.explore.core`),
the latest-wins runner (:mod:`alpc.explore.runner`) and the Panel page over them
(:mod:`alpc.explore.app`, imported only by ``alpc explore``)."""
from alpc.explore.core import (MAX_DURATION_S, PAPER_PARAMETERS, Exploration, Metric, SliderRange, Trace,
                               apply_changes, explore, explorer_scenario, slider_range)
from alpc.explore.runner import LatestOnly

__all__ = ["Exploration", "LatestOnly", "MAX_DURATION_S", "Metric", "PAPER_PARAMETERS", "SliderRange", "Trace",
           "apply_changes", "explore", "explorer_scenario", "slider_range"]
