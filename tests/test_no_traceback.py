"""Every subcommand, given a hostile value, answers with one line and exit code 2, never a traceback.

The subcommands come from :func:`ptz3d.cli.build_parser`, so a new command is
covered without editing this file. Each one gets a valid command line (the
fillers below), then one hostile change at a time: a missing file, a folder
given as a file, NaN / infinite / negative numbers for each numeric option,
an unknown ``--set`` key, an ``-o`` below a regular file. Each must be
caught before any work, so the whole file runs in seconds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from ptz3d.cli import build_parser, common, main

ASSETS = Path(__file__).resolve().parents[1] / "assets"
SCENE = ASSETS / "sample_plaza.toml"

# The argparse types of numbers, and whether they are whole numbers (then -1 is hostile too;
# for angles such as --pan a negative value is valid, NaN and infinity never are).
WHOLE = {int, common.non_negative_int, common.positive_int}
REAL = {float, common.finite_float, common.positive_float, common.non_negative_float}


def leaves(parser: argparse.ArgumentParser, path=()) -> list[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every runnable subcommand under ``parser``, by its words (``("pano", "extract")``)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [(path, parser)]
    return [leaf for a in subs for name, p in a.choices.items() for leaf in leaves(p, (*path, name))]


LEAVES = leaves(build_parser())


def is_output(action) -> bool:
    return "-o" in action.option_strings


def output_value(action, base: Path) -> str:
    """A valid ``-o``: a file with a suffix the option accepts, or a new folder."""
    suffixes = getattr(action.type, "suffixes", None)
    if suffixes is None and "FILE" not in (action.help or "").upper() and "image" not in (action.help or "") \
            and "file to write" not in (action.help or ""):
        return str(base / "out")
    return str(base / f"out{suffixes[0] if suffixes else '.png'}")


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, str]:
    """The valid inputs the fillers name: a scene, a mesh, a panorama, a view image and its poses file."""
    from PIL import Image

    d = tmp_path_factory.mktemp("inputs")
    rng = np.random.default_rng(0)
    Image.fromarray(rng.integers(0, 255, (32, 64, 3), dtype=np.uint8)).save(d / "pano.png")
    Image.fromarray(rng.integers(0, 255, (12, 16, 3), dtype=np.uint8)).save(d / "V1.png")
    (d / "poses.json").write_text(json.dumps([{"name": "V1", "pan": 0, "tilt": 0, "size": [16, 12]}]))
    return {"file": str(SCENE), "mesh": str(ASSETS / "intersection.glb"), "pano": str(d / "pano.png"),
            "images": str(d / "V1.png"), "poses": str(d / "poses.json"), "method": "initial", "methods": "initial",
            "camera": "C1", "duration": "1", "seed": "0", "pan": "0", "tilt": "0", "cameras": "1", "cycle": "30"}


# Optional values a command still needs to get as far as the hostile one (pano extract's one view).
NEEDED = ("pan", "tilt")


def base_argv(words, parser, inputs, out_dir: Path) -> list[str]:
    """A command line that would run: positionals and required options filled in."""
    argv = list(words)
    for a in parser._actions:
        # -o always: a command's default output may lie beside its input (scene init), not in tmp.
        if a.option_strings and not a.required and not is_output(a) and a.dest not in NEEDED:
            continue
        if isinstance(a, (argparse._HelpAction, argparse._VersionAction)):
            continue
        if is_output(a):
            value = output_value(a, out_dir)
        elif a.choices:
            value = next(iter(a.choices))
        else:
            value = inputs[a.dest]
        argv += [a.option_strings[0], value] if a.option_strings else [value]
    for group in parser._mutually_exclusive_groups:   # one of a required group (plan's goal)
        if group.required and not any(a.option_strings[0] in argv for a in group._group_actions):
            first = group._group_actions[0]
            argv += [first.option_strings[0], inputs[first.dest]]
    return argv


def hostile_cases():
    """(test id, words, what to change, hostile value) for every subcommand."""
    cases = []
    for words, parser in LEAVES:
        name = " ".join(words)
        for a in parser._actions:
            if not a.option_strings and a.dest in ("file", "mesh", "pano", "images"):
                cases.append((f"{name} {a.dest}=missing", words, a, "MISSING"))
                cases.append((f"{name} {a.dest}=folder", words, a, "FOLDER"))
            elif a.type in WHOLE:
                for v in ("nan", "-1"):
                    cases.append((f"{name} {a.option_strings[0]}={v}", words, a, v))
            elif a.type in REAL:
                for v in ("nan", "inf"):
                    cases.append((f"{name} {a.option_strings[0]}={v}", words, a, v))
            elif a.dest == "set":
                cases.append((f"{name} --set nope=1", words, a, "nope=1"))
            elif is_output(a):
                cases.append((f"{name} -o below a file", words, a, "UNDER_FILE"))
    return cases


CASES = hostile_cases()


def test_every_subcommand_has_cases():
    covered = {words for _, words, _, _ in CASES}
    assert covered == {words for words, _ in LEAVES}
    assert len(LEAVES) >= 16  # scene x3, evaluate, plot, solve, compare, render, pano x3, views, experiment x3, ...


@pytest.mark.parametrize("words, action, value", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_value_is_one_line_exit_2(words, action, value, inputs, tmp_path, capsys):
    parser = dict(LEAVES)[words]
    argv = base_argv(words, parser, inputs, tmp_path)
    name = Path(inputs.get(action.dest, "x")).name  # the same name, so only the file's absence or kind differs
    if value == "MISSING":
        value = str(tmp_path / "nowhere" / name)
    elif value == "FOLDER":
        (tmp_path / "dirs" / name).mkdir(parents=True)
        value = str(tmp_path / "dirs" / name)
    elif value == "UNDER_FILE":
        (tmp_path / "afile").write_text("not a folder")
        value = output_value(action, tmp_path / "afile")
    if action.option_strings:
        flags = [f for f in action.option_strings if f in argv]
        if flags:
            i = argv.index(flags[0])
            argv[i + 1] = value
        else:
            argv += [action.option_strings[0], value]
    else:
        argv[argv.index(inputs[action.dest])] = value
    capsys.readouterr()
    rc = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err + out
    lines = err.strip().splitlines()
    assert rc == 2, f"{argv}: exit {rc}; stderr {err!r}"
    assert len(lines) == 1 and lines[0].startswith("ptz3d: error: "), lines


@pytest.mark.parametrize("words", [w for w, _ in LEAVES], ids=[" ".join(w) for w, _ in LEAVES])
def test_the_base_command_lines_parse(words, inputs, tmp_path):
    """The valid lines the hostile cases start from parse, so each case fails for its own value only."""
    args = build_parser().parse_args(base_argv(words, dict(LEAVES)[words], inputs, tmp_path))
    assert callable(args.func)


@pytest.mark.parametrize("debug", [False, True])
def test_an_unexpected_error_is_one_line_and_debug_shows_the_traceback(monkeypatch, capsys, debug):
    """A bug (here an evaluate that raises) is exit code 1 and one line; ``--debug`` adds the traceback."""
    import ptz3d.cli.evaluate

    def broken(args):
        raise RuntimeError("a bug")

    monkeypatch.setattr(ptz3d.cli.evaluate, "cmd_evaluate", broken)
    assert main([*(["--debug"] if debug else []), "evaluate", "any.toml"]) == 1
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last == "ptz3d: error: RuntimeError: a bug; run with --debug for the traceback"
    assert ("Traceback (most recent call last)" in err) == debug
    if not debug:
        assert err.strip().splitlines() == [last]
