"""Fuzzing what strangers give ptz3d (:mod:`ptz3d.fuzzing`): every run exits 0 or 2, one line, no traceback, in time.

A few hundred seeded examples here (derandomized: the same ones each run);
``tools/fuzz.py --examples 10000`` runs a long session by hand.
"""

from __future__ import annotations

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402

from ptz3d import fuzzing  # noqa: E402

SETTINGS = dict(derandomize=True, deadline=None, database=None, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])


@pytest.fixture(scope="module")
def panorama(tmp_path_factory):
    return fuzzing.small_panorama(tmp_path_factory.mktemp("pano"))


@pytest.mark.slow
@settings(max_examples=150, **SETTINGS)
@given(fuzzing.scene_files)
def test_fuzzed_scene_files_are_checked_evaluated_and_solved_or_refused_in_one_line(case):
    fuzzing.fuzz_scene(*case)


@settings(max_examples=100, **SETTINGS)
@given(fuzzing.result_documents())
def test_fuzzed_result_files_are_exported_or_refused_in_one_line(doc):
    fuzzing.fuzz_result(doc)


@settings(max_examples=100, **SETTINGS)
@given(fuzzing.poses_documents())
def test_fuzzed_poses_files_are_extracted_or_refused_in_one_line(panorama, doc):
    fuzzing.fuzz_poses(doc, panorama)


def test_the_strategies_reach_solve_and_each_kind_of_refusal():
    # A fuzzer that only ever hits the first check proves little: of 60 seeded scene files, some must pass
    # scene check (and so be evaluated and solved) and some be refused, for more than one reason.
    tally = fuzzing.Tally()
    fuzzing.TALLY, saved = tally, fuzzing.TALLY
    try:
        @settings(max_examples=60, **SETTINGS)
        @given(fuzzing.scene_files)
        def run(case):
            fuzzing.fuzz_scene(*case)

        run()
    finally:
        fuzzing.TALLY = saved
    assert tally.by_code.get("solve: exit 0", 0) >= 5
    assert tally.by_code.get("scene check: exit 2", 0) >= 5
    assert len(tally.errors) >= 5

