"""Preset tours for too few cameras (``ptz3d patrol``): the tour model, its score over a cycle, and its design.

:mod:`~ptz3d.patrol.tours` holds the tours (stops, dwells, timed moves);
:mod:`~ptz3d.patrol.score` scores them over one cycle (the time-averaged
requirement score, each requirement's time share and share seen per cycle,
and the revisit gaps); :mod:`~ptz3d.patrol.design` designs them.
"""

from ptz3d.patrol.design import MIN_DWELL_S, PatrolOptions, check_cycle, design_tours, shortest_move_s
from ptz3d.patrol.score import CycleScore, RequirementTimes, cycle_score, stop_footprints
from ptz3d.patrol.tours import Stop, Tour, cameras_at, events, pan_order, file_tours, tours_of_file, travel_s

__all__ = ["MIN_DWELL_S", "PatrolOptions", "check_cycle", "design_tours", "shortest_move_s", "CycleScore",
           "RequirementTimes", "cycle_score", "stop_footprints", "Stop", "Tour", "cameras_at", "events", "pan_order",
           "file_tours", "tours_of_file", "travel_s"]
