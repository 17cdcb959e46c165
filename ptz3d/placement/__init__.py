"""Where the cameras go: mounts, a model for each, and their pointing, chosen together (``ptz3d plan``).

A **candidate** is a camera that could be installed: a mount (a pole, a wall
bracket, a roof edge, or where a scene camera stands now) with one camera
model that fits it, at the mount's centre. Its cost is the mount's plus the
model's. A plan chooses at most one candidate per mount and a pose for each,
to maximise the requirement score (:meth:`Problem.requirement_score`, the one
objective of :mod:`ptz3d.requirements`) under one of three goals:

* ``cameras = N``: the best score with at most N cameras;
* ``score = S``: the fewest cameras whose score reaches S;
* ``budget = B``: the best score whose cost is at most B.

How (:func:`plan`):

1. **Candidates and their poses.** Every candidate takes the pose grid of
   ``greedy`` (24 pans x 9 tilts), with the poses aimed at zones that ask
   more than detection (:func:`~ptz3d.control.requirement_counts.level_candidates`),
   each scored at every requirement's density: one incidence over all
   (candidate, pose) pairs.
2. **Greedy.** Lazy greedy on the score: each step adds the (candidate, pose)
   of the largest gain (per unit cost, for a budget) on a mount not used
   yet, until the goal is met or nothing adds more. The score after each step
   is the curve's first estimate of the best score with that many cameras.
3. **Relocation.** Each chosen camera in turn is taken out and put back at
   the best (candidate, pose) of its own mount or any free one, given the
   others, when that raises the score: a camera may move to another pole, or
   take another model, or re-aim. Sweeps repeat until none moves.
4. **Fewer cameras** (``score``): the camera whose removal costs least is
   dropped, the rest relocated; while the score still reaches S, again.
5. **Pointing.** ``local-search`` refines the chosen cameras' continuous pan,
   tilt and zoom (``init = current``), which can only raise the score.

:func:`exact_plan` solves the same choice over the same (candidate, pose)
pairs as a MILP (HiGHS), for small instances and to measure against;
:func:`set_cover_greedy` is the plain baseline (greedy alone, step 2, what a
placement tool without pointing amounts to). Coverage overlap is not in the
objective (its weight is 0 by default): what a camera adds is what it newly
meets.
"""

from ptz3d.placement.candidates import DEFAULT_MODEL, MOUNT_SOURCES, Candidate, make_candidates, plan_candidates, scene_models
from ptz3d.placement.choice import Choice, RowGains, ceiling_score, greedy_choice, prepare, relocate
from ptz3d.placement.exact import MILP_TIME_LIMIT, ExactPlan, exact_fewest, exact_plan
from ptz3d.placement.goal import GAIN_TOL, SCORE_TOL, Goal, check_goal, knee_of
from ptz3d.placement.plan import (
    Plan, PlanOptions, check_plan_budget, plan, prune_by_effectiveness, refine_pointing, set_cover_greedy,
)
from ptz3d.placement.coarse import grown_zones, planning_interval, planning_site

__all__ = ["DEFAULT_MODEL", "MOUNT_SOURCES", "Candidate", "make_candidates", "plan_candidates", "scene_models", "Choice",
           "RowGains", "ceiling_score", "greedy_choice", "prepare", "relocate", "MILP_TIME_LIMIT", "ExactPlan",
           "exact_fewest", "exact_plan", "GAIN_TOL", "SCORE_TOL", "Goal", "check_goal", "knee_of", "Plan", "PlanOptions",
           "check_plan_budget", "plan", "planning_interval", "planning_site", "prune_by_effectiveness", "refine_pointing",
           "set_cover_greedy", "grown_zones"]
