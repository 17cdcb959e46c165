"""Structure-aware fuzzing of what ptz3d reads from strangers: scene files, result files and poses files.

Hypothesis (a test dependency) draws documents that are shaped like the real
ones, from the scene file's own schema (:data:`ptz3d.files.scene_file.SECTIONS`):
every key of every section with a plausible value of its kind (a 30 m ROI,
cameras inside it, zones over it), and then up to three mutations that a
stranger's file may hold: a value of the wrong kind, a hostile number (NaN,
inf, -1, 1e300), a name that is a path, a key removed, an unknown key, a
section that is not a list. Each is written as TOML or JSON (or cut short, or
as bytes that are not text) and run through the CLI in this process:

* a scene file: ``scene check``, ``evaluate`` and ``solve --json``;
* a result file: ``export assets/sample_plaza.toml --result R --format json``;
* a poses file: ``pano extract`` of a small panorama.

:func:`check_run` states what every run must do: exit 0 or 2, print no
traceback, on 2 exactly one ``ptz3d: error:`` line (``scene check``: one a
problem), end within
:data:`TIME_LIMIT_S`, and raise the process's peak memory by no more than
the budget it was given. The tests run a few hundred examples;
``tools/fuzz.py --examples 10000`` runs a long session and writes
``docs/results/fuzz.md``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import faulthandler
import io
import json
import math
import re
import resource
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import hypothesis.strategies as st

from ptz3d.files.scene_file import SCENE_FIELDS, SECTIONS

ROI = 30.0                 # metres, the side of a fuzzed scene: a few hundred samples, each example quick
TIME_LIMIT_S = 10.0        # no command on a fuzzed file may take longer
WATCHDOG_S = 120.0         # one that is still running after this is a hang: the process ends with its stacks
# --max-memory of every run: a document asking for more is refused, not tried. It also bounds the work of what
# is admitted (a 512 MiB budget admits views of about 15 Mpx, a few seconds of PNG), so that TIME_LIMIT_S
# catches hangs, not large jobs: with 1 GiB a 28.6 Mpx view took 12.7 s here, beside the test suite.
MEMORY_BUDGET = "512M"
MEMORY_BYTES = 512 * 2 ** 20
ASSETS = Path(__file__).resolve().parents[1] / "assets"
RESULT_SCENE = ASSETS / "sample_plaza.toml"

# --------------------------------------------------------------------------
# values
# --------------------------------------------------------------------------

HOSTILE_NUMBERS = (math.nan, math.inf, -math.inf, -1.0, 0.0, 1e-300, 1e300, -1e9, 2 ** 63, 10 ** 30)
PATH_NAMES = ("../outside", "/etc/passwd", "a/b", "", ".", "..", "nul\x00byte", "con", "x" * 300, "名前",
              "C:\\windows", "~/home", " space ", "new\nline")

hostile = st.one_of(
    st.none(), st.booleans(), st.sampled_from(HOSTILE_NUMBERS), st.integers(-2 ** 70, 2 ** 70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12), st.sampled_from(PATH_NAMES),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)
names = st.from_regex(r"[A-Za-z][A-Za-z0-9_-]{0,7}", fullmatch=True)
inside = st.floats(0.5, ROI - 0.5)


def _vec(n: int, elements) -> st.SearchStrategy:
    return st.lists(elements, min_size=n, max_size=n)


# A zone's corners as a stranger may draw them: a bow tie, a repeated corner, a line, a point, corners off the
# ROI or at 1e300, NaN; a point is [x, y] or not.
polygons = st.lists(st.one_of(_vec(2, st.one_of(inside, st.floats(-1e3, 1e3), st.sampled_from(HOSTILE_NUMBERS))),
                              st.lists(st.floats(0, ROI), max_size=3), hostile), max_size=8)

# A plausible value of each kind of the scene file's schema (ptz3d.files.scene_file.Field.kind).
PLAUSIBLE = {
    "str": names,
    "float": st.floats(0.1, 20.0),
    "bool": st.booleans(),
    "vec2": _vec(2, inside),
    "vec3": _vec(3, st.floats(0.5, ROI - 0.5)),
    "size2": _vec(2, st.integers(16, 640)),
    "path": st.lists(_vec(2, inside), min_size=3, max_size=7),
    "names": st.lists(names, max_size=3),
    "level": st.sampled_from(["detect", "observe", "recognise", "identify"]),
    "table": st.fixed_dictionaries({}, optional={"pan_zero": st.floats(-180, 180), "pan_sense": st.sampled_from([1.0, -1.0]),
                                                 "profile": names}),
}
# Plausible values a key must have to make sense (a position on the ROI, a tilt below the horizon...).
KEY_VALUES = {
    ("scene", "size"): st.just([ROI, ROI]),
    ("scene", "interval"): st.sampled_from([0.5, 1.0, 1.5, 2.0]),
    ("scene", "up"): st.sampled_from(["z", "y"]),
    ("buildings", "size"): st.tuples(st.floats(1.0, 8.0), st.floats(1.0, 8.0), st.floats(1.0, 15.0)).map(list),
    ("cameras", "position"): st.tuples(inside, inside, st.floats(3.0, 15.0)).map(list),
    ("cameras", "tilt"): st.floats(5.0, 90.0),
    ("cameras", "zoom"): st.floats(1.0, 5.0),
    ("cameras", "hfov"): st.floats(20.0, 90.0),
    ("cameras", "zoom_range"): st.just([1.0, 20.0]),
    ("cameras", "tilt_range"): st.just([0.0, 90.0]),
    ("targets", "radius"): st.floats(0.5, 5.0),
    ("requirements", "min_share"): st.floats(0.1, 1.0),
    ("mounts", "position"): st.tuples(inside, inside, st.floats(3.0, 15.0)).map(list),
    ("camera_models", "zoom_range"): st.just([1.0, 20.0]),
    ("camera_models", "tilt_range"): st.just([0.0, 90.0]),
    ("requirements", "polygon"): st.tuples(st.floats(0.5, ROI - 8.0), st.floats(0.5, ROI - 8.0), st.floats(1.0, 7.5),
                                           st.floats(1.0, 7.5)).map(
        lambda b: [[b[0], b[1]], [b[0] + b[2], b[1]], [b[0] + b[2], b[1] + b[3]], [b[0], b[1] + b[3]]]),
}
# Keys a plausible document leaves out (they name files, or belong to a heightmap or a mesh).
LEFT_OUT = {("scene", k) for k in ("mesh", "heightmap", "roi_mask", "crs", "geo_origin", "up", "units", "origin",
                                   "height_scale")} | {("cameras", k) for k in ("model", "panorama", "onvif", "resolution",
                                                                              "zoom_range", "tilt_range")} | {
    ("mounts", "ground"), ("mounts", "height"), ("mounts", "models")}
# Keys a plausible document always gives (a mount's place; every name, so that none clashes with a default one).
ALWAYS = {("mounts", "position"), ("pedestrians", "name")}


@st.composite
def _table(draw, section: str, fields: dict) -> dict:
    out = {}
    for key, spec in fields.items():
        if (section, key) in LEFT_OUT or not (spec.required or (section, key) in ALWAYS or draw(st.booleans())):
            continue
        out[key] = draw(KEY_VALUES.get((section, key), PLAUSIBLE[spec.kind]))
    return out


@st.composite
def plausible_scene(draw) -> dict:
    """A scene document shaped like a real one (most are valid; some of their random values clash)."""
    doc: dict[str, Any] = {"version": 1, "scene": draw(_table("scene", SCENE_FIELDS))}
    doc["scene"]["size"] = [ROI, ROI]
    for section, fields in SECTIONS.items():
        rows = draw(st.lists(_table(section, fields), max_size=3))
        if section in ("cameras", "requirements", "mounts", "camera_models", "pedestrians"):
            for k, row in enumerate(rows):          # names distinct, as a real file's are
                row["name"] = f"{section[0]}{k}"
        if rows:
            doc[section] = rows
    return doc


@st.composite
def _mutation(draw, doc: dict) -> Callable[[dict], None]:
    """One change a stranger's file may hold, as a function of the document."""
    tables = [(("scene",), doc["scene"])] + [((s, k), row) for s in SECTIONS if s in doc for k, row in enumerate(doc[s])]
    where, table = draw(st.sampled_from(tables))
    kind = draw(st.sampled_from(["value", "remove", "unknown", "section", "top", "polygon"]))
    if kind == "polygon" and where[0] == "requirements":
        value = draw(polygons)
        return lambda d: _at(d, where).__setitem__("polygon", value)
    if kind == "value" and table:
        key = draw(st.sampled_from(sorted(table)))
        value = draw(hostile)
        return lambda d: _at(d, where).__setitem__(key, value)
    if kind == "remove" and table:
        key = draw(st.sampled_from(sorted(table)))
        return lambda d: _at(d, where).pop(key, None)
    if kind == "section":
        section = draw(st.sampled_from(sorted(SECTIONS)))
        value = draw(hostile)
        return lambda d: d.__setitem__(section, value)
    if kind == "top":
        key = draw(st.sampled_from(["version", "scene"]))
        value = draw(hostile)
        return lambda d: d.__setitem__(key, value)
    key, value = draw(st.text(min_size=1, max_size=8)), draw(hostile)
    return lambda d: _at(d, where).__setitem__(key, value)


def _at(doc: dict, where: tuple) -> dict:
    return doc["scene"] if where == ("scene",) else doc[where[0]][where[1]]


@st.composite
def scene_documents(draw) -> dict:
    """A plausible scene, as it is (half of them) or with one to three mutations applied."""
    doc = draw(plausible_scene())
    for change in draw(st.one_of(st.just([]), st.lists(_mutation(doc), min_size=1, max_size=3))):
        with contextlib.suppress(KeyError, IndexError, TypeError, AttributeError):  # an earlier change removed its place
            change(doc)
    return doc


# --------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------

def toml_text(doc: Any) -> str:
    """A document as TOML: top-level keys, [tables] and [[arrays of tables]], any value inline.

    A value TOML cannot hold (None, a key that is not text) is written as a
    string of its repr, so the text is always TOML the reader then judges.
    """
    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(str(k))} = {value(x)}" for k, x in v.items()) + "}"
        return json.dumps(repr(v))

    if not isinstance(doc, dict):
        return f"value = {value(doc)}\n"
    lines = [f"{json.dumps(str(k))} = {value(v)}" for k, v in doc.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))]
    for key, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{json.dumps(str(key))}]"] + [f"{json.dumps(str(k))} = {value(x)}" for k, x in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for row in v:
                lines += ["", f"[[{json.dumps(str(key))}]]"] + [f"{json.dumps(str(k))} = {value(x)}" for k, x in row.items()]
    return "\n".join(lines) + "\n"


def document_bytes(doc: Any, form: str, cut: float | None = None) -> bytes:
    """The document as a file's bytes: ``form`` "toml" or "json" (NaN as the non-standard token), or "latin-1"
    (TOML text that is not UTF-8); ``cut`` in (0, 1): the file cut short there."""
    text = json.dumps(doc, indent=1, allow_nan=True, default=repr) if form == "json" else toml_text(doc)
    data = text.encode("latin-1", errors="replace") + b"\xff\xfe" if form == "latin-1" else text.encode("utf-8")
    return data[: int(len(data) * cut)] if cut is not None else data


scene_files = st.tuples(scene_documents(), st.sampled_from(["toml", "json"] * 3 + ["latin-1"]),
                        st.one_of(st.none(), st.none(), st.none(), st.floats(0.05, 0.95)))

RESULT_CAMERAS = tuple(f"C{k}" for k in range(1, 7))   # sample_plaza.toml's


@st.composite
def result_documents(draw) -> Any:
    """A result file's document: its cameras' rows as ``solve -o`` writes them, then mutated like a scene's."""
    if draw(st.integers(0, 9)) == 9:           # a tenth are not shaped like one at all
        return draw(hostile)
    rows = [{"name": name, "pan": draw(st.floats(0, 360)), "tilt": draw(st.floats(0, 90)), "zoom": draw(st.floats(1, 20))}
            for name in RESULT_CAMERAS]
    doc: dict[str, Any] = {"method": "local-search", "cameras": rows}
    for _ in range(draw(st.sampled_from([0, 0, 1, 2, 3]))):
        kind = draw(st.sampled_from(["value", "remove", "unknown", "drop row", "extra row", "cameras"]))
        row = draw(st.sampled_from(rows)) if rows else {}
        if kind == "value" and row:
            row[draw(st.sampled_from(sorted(row)))] = draw(hostile)
        elif kind == "remove" and row:
            row.pop(draw(st.sampled_from(sorted(row))), None)
        elif kind == "unknown":
            row[draw(st.text(min_size=1, max_size=6))] = draw(hostile)
        elif kind == "drop row" and rows:
            rows.pop(draw(st.integers(0, len(rows) - 1)))
        elif kind == "extra row":
            rows.append({"name": draw(st.one_of(names, hostile)), "pan": draw(hostile)})
        elif kind == "cameras":
            doc["cameras"] = draw(hostile)
    return doc


@st.composite
def poses_documents(draw) -> Any:
    """A poses file's document: views with a name, pan and tilt (zoom, hfov, size at times), then mutated."""
    if draw(st.integers(0, 9)) == 9:           # a tenth are not shaped like one at all
        return draw(hostile)
    poses = []
    for k in range(draw(st.integers(1, 3))):
        pose = {"name": f"V{k}", "pan": draw(st.floats(-720, 720)), "tilt": draw(st.floats(-89, 89))}
        for key, values in (("zoom", st.floats(1, 30)), ("hfov", st.floats(5, 120)), ("size", _vec(2, st.integers(8, 320)))):
            if draw(st.booleans()):
                pose[key] = draw(values)
        poses.append(pose)
    for _ in range(draw(st.sampled_from([0, 0, 1, 2]))):
        pose = draw(st.sampled_from(poses))
        kind = draw(st.sampled_from(["value", "name", "remove", "unknown", "size"]))
        if kind == "value":
            pose[draw(st.sampled_from(sorted(pose)))] = draw(hostile)
        elif kind == "name":
            pose["name"] = draw(st.sampled_from(PATH_NAMES + ("v0", "V1")))
        elif kind == "remove":
            pose.pop(draw(st.sampled_from(sorted(pose))), None)
        elif kind == "unknown":
            pose[draw(st.text(min_size=1, max_size=6))] = draw(hostile)
        else:
            pose["size"] = draw(_vec(2, st.integers(-5, 10 ** 6)))
    return poses


# --------------------------------------------------------------------------
# runs
# --------------------------------------------------------------------------

@dataclasses.dataclass
class Run:
    """One CLI run on a fuzzed file: its arguments, exit code, stderr, seconds, and how far the process's
    peak memory rose during it (bytes; 0 when it stayed under the peak of an earlier run)."""

    argv: list[str]
    code: int
    err: str
    seconds: float
    peak_rise: int = 0


@dataclasses.dataclass
class Tally:
    """What a fuzzing session saw, for ``docs/results/fuzz.md``."""

    runs: int = 0
    by_code: dict = dataclasses.field(default_factory=dict)        # "command: code" -> count
    errors: dict = dataclasses.field(default_factory=dict)         # the field or message an error line names -> count
    examples: dict = dataclasses.field(default_factory=dict)       # the same -> its first error line
    slowest: Run | None = None
    largest_rise: int = 0                                            # bytes, the most one run raised the peak memory

    def add(self, run: Run) -> None:
        self.runs += 1
        key = f"{run.argv[0]}{' ' + run.argv[1] if run.argv[0] in ('scene', 'pano') else ''}: exit {run.code}"
        self.by_code[key] = self.by_code.get(key, 0) + 1
        if run.code == 2:
            what = _error_kind(run.err)
            self.errors[what] = self.errors.get(what, 0) + 1
            self.examples.setdefault(what, run.err.splitlines()[0])
        self.largest_rise = max(self.largest_rise, run.peak_rise)
        if self.slowest is None or run.seconds > self.slowest.seconds:
            self.slowest = run


TALLY = Tally()


def _error_kind(err: str) -> str:
    """The part of an error line that says which rule refused it: its field (``FILE: FIELD: what; fix``), numbers as #."""
    line = re.sub(r"\S*ptz3d-fuzz-[^/\s]+/", "", err.strip().removeprefix("ptz3d: error: "))   # the example's own folder
    parts = line.split(";")[0].split(": ")
    what = parts[1] if len(parts) > 2 else parts[-1]
    return "".join("#" if ch.isdigit() else ch for ch in what)[:60]


def run_cli(*argv: str) -> Run:
    """``ptz3d --max-memory MEMORY_BUDGET ARGV`` in this process: exit code, stderr and seconds."""
    from ptz3d.cli import main

    args = [str(a) for a in argv]
    err, out = io.StringIO(), io.StringIO()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024          # Linux: kilobytes
    started = time.perf_counter()
    # A run that hangs must not hang the session: past WATCHDOG_S the process ends, every thread's stack dumped.
    faulthandler.dump_traceback_later(WATCHDOG_S, exit=True)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["--max-memory", MEMORY_BUDGET, *args])
    finally:
        faulthandler.cancel_dump_traceback_later()
    rise = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - peak
    run = Run(args, code, err.getvalue(), time.perf_counter() - started, rise)
    TALLY.add(run)
    return run


def check_run(run: Run) -> None:
    """What every run on a fuzzed file must do (module header); an AssertionError says which it did not."""
    assert "Traceback" not in run.err, f"{run.argv}: a traceback:\n{run.err}"
    assert run.code in (0, 2), f"{run.argv}: exit {run.code}:\n{run.err}"
    if run.code == 2:
        lines = run.err.splitlines()
        # scene check names every problem of the file at once, one line each; a command stops at the first.
        one = len(lines) >= 1 if run.argv[:2] == ["scene", "check"] else len(lines) == 1
        assert one and all(line.startswith("ptz3d: error:") for line in lines), f"{run.argv}: not one line:\n{run.err}"
        assert all(line.isprintable() for line in lines), f"{run.argv}: a control character in:\n{run.err!r}"
    assert run.seconds <= TIME_LIMIT_S, f"{run.argv}: {run.seconds:.1f} s, over {TIME_LIMIT_S:g} s"
    assert run.peak_rise <= MEMORY_BYTES, f"{run.argv}: the peak memory rose {run.peak_rise / 2 ** 20:.0f} MiB, over the budget"


def fuzz_scene(doc: Any, form: str, cut: float | None) -> None:
    """One scene file through ``scene check``, ``evaluate`` and a short ``solve``: each as :func:`check_run` says,
    and the two runs where scene check passed."""
    with tempfile.TemporaryDirectory(prefix="ptz3d-fuzz-") as folder:
        path = Path(folder) / f"scene.{'json' if form == 'json' else 'toml'}"
        path.write_bytes(document_bytes(doc, form, cut))
        first = run_cli("scene", "check", path)
        check_run(first)
        for argv in (("evaluate", path), ("solve", path, "--iterations", "3", "--json")):
            run = run_cli(*argv)
            check_run(run)
            # A scene that checks clean must run; check may refuse more (the mounts, which only plan uses).
            assert first.code != 0 or run.code == 0, f"{argv}: exit {run.code} where scene check passed:\n{run.err}"


def fuzz_result(doc: Any) -> None:
    """One result file through ``export --result``."""
    with tempfile.TemporaryDirectory(prefix="ptz3d-fuzz-") as folder:
        path = Path(folder) / "result.json"
        path.write_text(json.dumps(doc, allow_nan=True, default=repr), encoding="utf-8")
        check_run(run_cli("export", RESULT_SCENE, "--result", path, "--format", "json", "-o", Path(folder) / "out"))


def fuzz_poses(doc: Any, panorama: Path) -> None:
    """One poses file through ``pano extract`` of ``panorama``."""
    with tempfile.TemporaryDirectory(prefix="ptz3d-fuzz-") as folder:
        path = Path(folder) / "poses.json"
        path.write_text(json.dumps(doc, allow_nan=True, default=repr), encoding="utf-8")
        check_run(run_cli("pano", "extract", panorama, "--poses", path, "-o", Path(folder) / "views"))


def small_panorama(folder: Path) -> Path:
    """A 256 x 128 equirectangular PNG (a sky-to-ground ramp with stripes), for :func:`fuzz_poses`."""
    import numpy as np
    from PIL import Image

    rows = np.linspace(0, 255, 128, dtype=np.uint8)[:, None].repeat(256, axis=1)
    image = np.stack([rows, np.roll(rows, 40, axis=0), (np.arange(256)[None, :] % 32 * 8).repeat(128, 0).astype(np.uint8)], -1)
    path = Path(folder) / "pano.png"
    Image.fromarray(image).save(path)
    return path
