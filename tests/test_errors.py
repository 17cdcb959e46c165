"""ptz3d.errors: one module for every exception a user sees."""

import pytest

from ptz3d.errors import BudgetError, MeshError, RasterError, RenderError, SceneError, UsageError


@pytest.mark.parametrize("cls, base", [
    (SceneError, ValueError), (BudgetError, ValueError), (MeshError, ValueError),
    (RasterError, ValueError), (RenderError, RuntimeError), (UsageError, Exception),
])
def test_bases(cls, base):
    assert issubclass(cls, base)
    assert cls.__module__ == "ptz3d.errors"


def test_scene_error_is_file_field_problem_on_one_line():
    err = SceneError("a.toml", "cameras[0].name", "bad\nname; fix it")
    assert str(err) == "a.toml: cameras[0].name: bad\\nname; fix it"
    assert (err.path, err.field) == ("a.toml", "cameras[0].name")
    assert str(SceneError(None, "", "empty; write one")) == "<scene>: empty; write one"


def test_budget_error_is_one_line():
    assert str(BudgetError("rays: 36 GiB\nover 4 GiB; raise interval")) == "rays: 36 GiB\\nover 4 GiB; raise interval"


def test_cli_turns_a_budget_error_into_one_line_and_exit_2(monkeypatch, capsys):
    from ptz3d import cli
    from ptz3d.cli import evaluate

    def over_budget(args):
        raise BudgetError("line of sight: 1.6e9 rays need 36.2 GiB, over the 4 GiB budget; raise --interval or shrink the ROI")

    monkeypatch.setattr(evaluate, "cmd_evaluate", over_budget)
    assert cli.main(["evaluate", "any.toml"]) == 2
    err = capsys.readouterr().err
    assert err == "ptz3d: error: line of sight: 1.6e9 rays need 36.2 GiB, over the 4 GiB budget; raise --interval or shrink the ROI\n"
