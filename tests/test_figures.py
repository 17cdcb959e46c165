"""map.png and compare.png: the numbers they show are the evaluation's, as the CLI prints them."""

from __future__ import annotations

import numpy as np
import pytest

from ptz3d import viz
from ptz3d.camera import PTZCamera
from ptz3d.control import Problem
from ptz3d.scene import Scene


@pytest.fixture(scope="module")
def problem() -> Problem:
    # Two nadir cameras 10 m up whose footprints overlap in the middle of a 40 m x 20 m plaza.
    cams = (PTZCamera("west", (15.0, 10.0, 10.0)), PTZCamera("east", (22.0, 10.0, 10.0)))
    return Problem.from_scene(Scene("plaza", (40.0, 20.0), 1.0, cameras=cams))


def legend_texts(ax) -> tuple[str, list[str]]:
    legend = ax.get_legend()
    return legend.get_title().get_text(), [t.get_text() for t in legend.get_texts()]


def test_map_legend_shows_the_evaluation_numbers_the_cli_prints(problem):
    cov = problem.coverage(problem.cameras)
    ev = problem.evaluate(problem.cameras, cov)
    assert 0 < ev.overlap < ev.coverage < 1  # the case that tells coverage from "covered once"
    fig = viz.coverage_figure(problem.scene, problem.grid, cov, "plaza", evaluation=ev)
    title, labels = legend_texts(fig.axes[0])
    # The lines of ptz3d solve / evaluate: "coverage  xx.xx %   overlap  yy.yy %   rho r.rrrr".
    assert title.splitlines() == [f"coverage {100 * ev.coverage:.2f} %", f"overlap {100 * ev.overlap:.2f} %",
                                  f"rho {ev.rho:.4f}"]
    once = np.count_nonzero(cov.counts == 1) / len(cov.counts)
    assert f"{100 * once:.1f}" not in title  # the old legend's "covered once" share is gone
    assert not any("%" in t for t in labels)  # the classes carry no second set of numbers


def test_map_uses_the_evaluation_given_not_a_recount(problem):
    cov = problem.coverage(problem.cameras)
    ev = problem.evaluate(problem.cameras, cov)
    import dataclasses

    told = dataclasses.replace(ev, coverage=0.1234, overlap=0.0567, rho=0.4321)  # not what cov holds
    fig = viz.coverage_figure(problem.scene, problem.grid, cov, evaluation=told)
    assert legend_texts(fig.axes[0])[0].splitlines() == ["coverage 12.34 %", "overlap 5.67 %", "rho 0.4321"]


def test_map_labels_its_cameras(problem):
    cov = problem.coverage(problem.cameras)
    fig = viz.coverage_figure(problem.scene, problem.grid, cov)
    texts = {t.get_text(): t for t in fig.axes[0].texts}
    assert {"west", "east"} <= set(texts)
    assert texts["west"].xy == pytest.approx((15.0, 10.0))  # next to its marker


def test_compare_gives_each_panel_its_own_numbers(problem):
    cov_a = problem.coverage(problem.cameras)
    ev_a = problem.evaluate(problem.cameras, cov_a)
    one = problem.cameras[:1]
    cov_b = problem.coverage(one)
    ev_b = problem.evaluate(one, cov_b)
    fig = viz.comparison_figure(problem.scene, problem.grid, [("two", cov_a, problem.cameras, ev_a),
                                                             ("one", cov_b, one, ev_b)])
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible() and ax.get_title()]
    for title, name, ev in zip(titles, ("two", "one"), (ev_a, ev_b)):
        assert title == (f"{name}\ncoverage {100 * ev.coverage:.2f} %, overlap {100 * ev.overlap:.2f} %, "
                         f"rho {ev.rho:.4f}")
    assert ev_b.overlap == 0.0 and ev_a.overlap > 0.0
    # The one legend left carries no numbers (they would belong to one panel only).
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 1 and not legends[0].get_title().get_text()


def test_solve_progress_reports_every_iteration(problem):
    from ptz3d.control import solve

    seen, poses = [], []
    result = solve(problem, "pq-vpf", progress=lambda k, cams: (seen.append(k), poses.append(cams)), iterations=5, seed=0)
    assert seen and max(seen) <= 5 and seen == sorted(seen)
    assert all(len(p) == len(problem.cameras) for p in poses) and poses[-1] == tuple(result.cameras)
    assert {1, 2, 3, 4} <= set(seen) or result.iterations < 5
