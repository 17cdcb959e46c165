"""The plan: its options, its stages in order (:func:`plan`), the budget check, and the pruning baseline."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Sequence

import numpy as np

from ptz3d import defaults
from ptz3d.budget import human, memory_budget
from ptz3d.camera import PTZCamera
from ptz3d.control.base import Problem
from ptz3d.control.candidates import CandidateOptions
from ptz3d.control.local_search import LocalSearch, LocalSearchOptions
from ptz3d.errors import BudgetError, UsageError
from ptz3d.placement.candidates import Candidate
from ptz3d.placement.coarse import planning_interval, planning_site
from ptz3d.placement.choice import Choice, ceiling_score, drop_one, fewer_cameras, greedy_choice, prepare, relocate, restore
from ptz3d.placement.goal import SCORE_TOL, Goal, check_goal, knee_of
from ptz3d.scene import Mount
from ptz3d.site import Site, estimate_bytes


@dataclasses.dataclass(frozen=True)
class PlanOptions(CandidateOptions):
    """Options of a plan: the candidate pose grid (:class:`~ptz3d.control.candidates.CandidateOptions`) and

    overlap_weight : float
        lambda >= 0, the price of a sample seen twice, in the greedy and
        relocation objective ``score - lambda * overlap`` (default 0: the score alone).
    refine : bool
        Refine the chosen cameras' pointing with ``local-search`` (default True).
    relocate : bool
        Run the relocation sweeps (default True; False leaves greedy's choice, the baseline).
    pan_step_deg, tilt_values_deg, zooms
        The pose grid (default pan every 15 degrees, :data:`~ptz3d.defaults.PLAN_TILTS_DEG`,
        :data:`~ptz3d.defaults.PLAN_ZOOMS`: zoomed poses low on the horizon are what reach far).
    interval : float or None
        The sampling step the choice is made on; None: the scene's, or coarser when the
        candidates' poses would be too many (:func:`planning_interval`).
    """

    overlap_weight: float = 0.0
    refine: bool = True
    relocate: bool = True
    pan_step_deg: float = 15.0
    tilt_values_deg: tuple[float, ...] = defaults.PLAN_TILTS_DEG
    zooms: tuple[float, ...] = defaults.PLAN_ZOOMS
    interval: float | None = None


@dataclasses.dataclass
class Plan:
    """A chosen set of cameras and what it scores.

    candidates : every candidate of the plan.
    chosen : candidate numbers chosen, in the order they were placed.
    cameras : the chosen cameras, posed, named after their mounts.
    score : the requirement score of ``cameras`` (the one model, :meth:`Problem.requirement_score`).
    curve : per number of cameras k = 1, 2, ..., ``{"cameras", "cost", "score"}``: the
        best score found with k cameras (greedy's prefixes, improved where relocation found better).
    ceiling : the score of every candidate at every pose at once: the most any plan of them reaches.
    stages : seconds per stage, and counts of the moves made.
    """

    candidates: list[Candidate]
    chosen: list[int]
    cameras: tuple[PTZCamera, ...]
    score: float
    curve: list[dict]
    ceiling: float
    goal: Goal
    stages: dict = dataclasses.field(default_factory=dict)

    @property
    def cost(self) -> float:
        return float(sum(self.candidates[c].cost for c in self.chosen))

    def section(self, mounts: Sequence[Mount], source: str, installed: Sequence[PTZCamera] = ()) -> dict:
        """The ``plan`` section of result.json (read back by :func:`ptz3d.files.results.read_plan_section`).

        ``mounts`` : the plan's mounts in candidate order (:func:`~ptz3d.placement.plan_candidates`);
        ``source`` : ``--mounts``; ``installed`` : the scene's cameras (those the plan does not keep are ``removable``).
        Angles in degrees, positions in metres.
        """
        chosen, used = [], set()
        for c, cam in zip(self.chosen, self.cameras):
            cand = self.candidates[c]
            m = mounts[cand.mount]
            used.add(cand.mount)
            chosen.append({"name": cam.name, "mount": m.name, "kind": m.kind, "model": cand.model, "cost": cand.cost,
                           "mount_cost": m.cost, "position": list(cam.position), "pan": round(math.degrees(cam.pan), 9),
                           "tilt": round(math.degrees(cam.tilt), 9), "zoom": cam.zoom})
        positions: dict[int, list[float]] = {}
        for cand in self.candidates:
            positions.setdefault(cand.mount, list(cand.camera.position))
        unused = [{"name": m.name, "kind": m.kind, "position": positions[i], "cost": m.cost}
                  for i, m in enumerate(mounts) if i not in used and i in positions]
        kept = {c["name"] for c in chosen}
        k = len(self.cameras)
        return {
            "goal": {"kind": self.goal.kind, "value": getattr(self.goal, self.goal.kind)},
            "mounts_source": source,
            "mounts": len(positions),
            "installed_cameras": sum(m.kind == "camera" for m in mounts),
            "candidates": len(self.candidates),
            "chosen": chosen,
            "unused": unused,
            "cameras": k,
            "cost": self.cost,
            "score": self.score,
            "ceiling": self.ceiling,
            "curve": self.curve,
            "knee": self.knee(),
            "chosen_point": {"cameras": k, "cost": self.cost, "score": self.score},
            "removable": sorted({c.name for c in installed} - kept),
            "stages": self.stages,
        }

    def knee(self) -> int | None:
        """The curve's knee (Kneedle: the point farthest above the chord from its first to its last point), as a number of cameras."""
        return knee_of([p["cameras"] for p in self.curve], [p["score"] for p in self.curve])


def plan(site: Site, candidates: Sequence[Candidate], goal: Goal, options: PlanOptions | None = None,
         progress: Callable[[str, int, int | None], None] | None = None, prepared=None) -> Plan:
    """Choose cameras among ``candidates`` for ``goal`` (module header).

    ``progress(stage, done, total)`` is told how far each stage has come.
    ``prepared`` : the :func:`prepare` of these candidates, when already made.

    Raises
    ------
    UsageError
        A goal no choice can meet: more cameras than mounts, a score above
        the candidates' ceiling or one no plan of them reaches (one camera a
        mount), a budget below the cheapest camera.
    """
    options = PlanOptions() if options is None else options
    report = progress or (lambda stage, done, total: None)
    stages: dict = {}
    started = time.perf_counter()
    mount = np.array([c.mount for c in candidates], dtype=np.int64)
    cost = np.array([c.cost for c in candidates], dtype=float)
    check_goal(goal, mount, cost)
    report("candidate poses", 0, None)
    choose_on = site
    if prepared is None:
        interval = options.interval
        if interval is None:
            interval, stages["triples_estimate"] = planning_interval(site, candidates, options)
        choose_on = planning_site(site, interval, candidates)
        prepared = prepare(choose_on, candidates, options)
    problem, cands = prepared
    choose_on = problem.site
    stages["interval"] = choose_on.scene.interval
    stages["scene_interval"] = site.scene.interval
    stages["candidate_poses_s"] = time.perf_counter() - started
    stages["rows"] = int(cands.set.incidence.shape[0])
    stages["nonzeros"] = int(cands.set.incidence.nnz)
    ceiling = ceiling_score(problem, cands)
    if goal.kind == "score" and goal.score > ceiling + SCORE_TOL:
        raise UsageError(f"--score {goal.score:g} is above what every candidate together reaches ({ceiling:.4f}, "
                         f"all {len(candidates)} candidates at all their poses); ask for at most {math.floor(ceiling * 1e4) / 1e4:g}, "
                         "or add mounts")

    choice = Choice(problem, cands, mount, cost, options.overlap_weight)
    curve: dict[int, tuple[float, float]] = {}

    def record(c: Choice) -> None:
        k, s = c.n, c.score()
        if k not in curve or s > curve[k][1]:
            curve[k] = (c.total_cost, s)
        report("greedy", k, goal.cameras)

    t = time.perf_counter()
    greedy_choice(choice, goal, limit=goal.cameras, on_step=record)
    k = choice.n
    # The curve runs on past the goal, so that it shows what more cameras would add; the rows added
    # past it come off again (the counts are sums: the state is greedy's at the goal once more).
    n_mounts = len(choice.mount_used)
    further = Goal(budget=2.0 * goal.budget) if goal.kind == "budget" else Goal(cameras=min(n_mounts, max(2 * k, k + 5)))
    greedy_choice(choice, further, limit=further.cameras, on_step=record)
    while choice.n > k:
        choice.remove(choice.order[-1])
    stages["greedy_s"] = time.perf_counter() - t
    stages["greedy_cameras"] = k
    t = time.perf_counter()
    if options.relocate:
        report("relocation", 0, None)
        stages["relocations"] = relocate(choice, goal)
        record(choice)
        if goal.kind == "cameras" and choice.n < goal.cameras:   # room freed by moves: fill it
            greedy_choice(choice, goal, limit=goal.cameras, on_step=record)
            stages["relocations"] += relocate(choice, goal)
            record(choice)
        if goal.kind == "score":
            report("fewer cameras", choice.n, None)
            stages["dropped"] = fewer_cameras(choice, goal, on_step=record)
    stages["relocation_s"] = time.perf_counter() - t
    cameras = choice.cameras()
    t = time.perf_counter()
    if options.refine and cameras:
        report("pointing", 0, None)
        cameras = refine_pointing(site, cameras, options, pedestrians=problem.pedestrians)
    score = Problem(site, cameras, problem.pedestrians).requirement_score(cameras).score if cameras else 0.0
    if goal.kind == "score" and options.refine and options.relocate:
        # The grid's poses are a floor: refined pointing may reach S with one camera fewer than they do.
        stages["dropped_by_pointing"] = 0
        while choice.n > 1:
            saved = drop_one(choice, goal)
            trial = refine_pointing(site, choice.cameras(), options, pedestrians=problem.pedestrians)
            trial_score = Problem(site, trial, problem.pedestrians).requirement_score(trial).score
            if trial_score < goal.score - SCORE_TOL:
                restore(choice, saved)
                break
            cameras, score = trial, trial_score
            stages["dropped_by_pointing"] += 1
    stages["pointing_s"] = time.perf_counter() - t
    if goal.kind == "score" and score < goal.score - SCORE_TOL:
        # Greedy stopped with nothing more to add: the ceiling counts every pose at once, and a mount holds one camera.
        n_mounts = len(np.unique(mount))
        n = len(cameras)
        raise UsageError(f"--score {goal.score:g} is not reached: the best plan found, {n} camera{'s' if n != 1 else ''} "
                         f"on {n_mounts} mount{'s' if n_mounts != 1 else ''}, scores {score:.4f} (every pose of every candidate at once would reach "
                         f"{ceiling:.4f}, but a mount holds one camera); ask for at most {math.floor(score * 1e4) / 1e4:g}, "
                         "or add mounts")
    stages["total_s"] = time.perf_counter() - started
    points = [{"cameras": n, "cost": round(c, 9), "score": s} for n, (c, s) in sorted(curve.items())]
    # The best score with k cameras is at least the best with fewer (a camera can look at nothing new).
    best = 0.0
    for p in points:
        best = p["score"] = max(best, p["score"])
    return Plan(list(candidates), list(choice.order), cameras, float(score), points, float(ceiling), goal, stages)


def check_plan_budget(site: Site, candidates: Sequence[Candidate], options: PlanOptions,
                      budget_bytes: int | None = None) -> tuple[PlanOptions, int | None]:
    """Refuse a plan whose candidate poses cannot fit the memory budget; the options with the planning interval set,
    and the triples measured (None when ``options.interval`` was given).

    The (candidate, pose, sample) triples are measured on a few candidates
    (:func:`planning_interval`, bounded work) before the others are built, and
    cost :data:`~ptz3d.defaults.PLAN_BYTES_PER_TRIPLE` each beside the site.

    Raises
    ------
    BudgetError
    """
    budget = memory_budget() if budget_bytes is None else budget_bytes
    interval, triples = planning_interval(site, candidates, options) if options.interval is None else \
        (options.interval, None)
    if triples is not None:
        faces = len(site.mesh.faces) if site.mesh is not None else 0
        need = triples * defaults.PLAN_BYTES_PER_TRIPLE + estimate_bytes(site.scene, faces, site.rho_min)
        if need > budget:
            raise BudgetError(f"plan: {len(candidates):,} candidates x their poses need about {human(need)} (about "
                              f"{triples:,} pose-sample pairs at a {interval:g} m step), over the {human(budget)} budget; "
                              "use fewer mounts (or models), a coarser candidate grid or interval, or raise --max-memory")
    return dataclasses.replace(options, interval=float(interval)), triples


def refine_pointing(site: Site, cameras: Sequence[PTZCamera], options: PlanOptions, pedestrians=None) -> tuple[PTZCamera, ...]:
    """The cameras with their pointing refined by ``local-search`` from where they look (step 5); never a lower score."""
    problem = Problem(site, tuple(cameras), pedestrians)
    ls = LocalSearchOptions(pan_step_deg=options.pan_step_deg, tilt_values_deg=options.tilt_values_deg,
                            zooms=options.zooms, overlap_weight=options.overlap_weight, restarts=0, seed=options.seed)
    result = LocalSearch().solve(problem, ls)
    before = problem.requirement_score(tuple(cameras)).score
    after = result.requirements.score if result.requirements is not None else problem.requirement_score(result.cameras).score
    return tuple(result.cameras) if after >= before else tuple(cameras)


def set_cover_greedy(site: Site, candidates: Sequence[Candidate], goal: Goal, options: PlanOptions | None = None,
                     prepared=None) -> Plan:
    """The plain baseline: greedy over the same (mount, model, pose) rows alone, no relocation, no pointing refinement."""
    base = dataclasses.replace(PlanOptions() if options is None else options, refine=False, relocate=False)
    return plan(site, candidates, goal, base, prepared=prepared)


def prune_by_effectiveness(site: Site, cameras: Sequence[PTZCamera], score: float) -> tuple[PTZCamera, ...]:
    """The ICME paper's effectiveness as a pruning rule, the baseline of ``plan --mounts scene --score S``.

    Cameras are removed lowest g first (:func:`ptz3d.metrics.camera_effectiveness`,
    recomputed after each removal), their poses kept, while the requirement
    score of the rest stays at least ``score``. Returns the cameras kept.
    """
    from ptz3d.metrics import camera_effectiveness

    kept = list(cameras)
    problem = Problem(site, tuple(kept))
    while len(kept) > 1:
        cov = problem.coverage(tuple(kept))
        g = camera_effectiveness(cov, site.grid, kept)
        trial = kept[:int(np.argmin(g))] + kept[int(np.argmin(g)) + 1:]
        if problem.requirement_score(tuple(trial)).score < score - SCORE_TOL:
            break
        kept = trial
    return tuple(kept)
