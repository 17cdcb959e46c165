"""``ptz3d report``: report.html names every camera, every image it links exists, its numbers are evaluate's."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest

from conftest import run_main
from ptz3d.cli import main
from ptz3d.files.scene_file import read_scene

ASSETS = Path(__file__).resolve().parents[1] / "assets"
INTERSECTION = ASSETS / "intersection.toml"
REQUIREMENTS = ASSETS / "intersection_requirements.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.slow  # every report renders the overview and each camera's view


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    """A ``ptz3d solve -o`` folder of the intersection (greedy: a pointing other than the file's)."""
    out = tmp_path_factory.mktemp("solved")
    assert main(["solve", str(INTERSECTION), "--method", "greedy", "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def reports(tmp_path_factory, solved) -> dict[str, Path]:
    """The report of the scene file's pointing (``plain``) and of the solve's (``result``)."""
    plain, result = tmp_path_factory.mktemp("plain"), tmp_path_factory.mktemp("result")
    assert main(["report", str(INTERSECTION), "-o", str(plain)]) == 0
    assert main(["report", str(INTERSECTION), "--result", str(solved / "result.json"), "-o", str(result)]) == 0
    return {"plain": plain, "result": result}


def image_links(page: str) -> list[str]:
    return re.findall(r'<img src="([^"]+)"', page)


def cell(page: str, label: str) -> str:
    """The value cell of the metrics row ``label``."""
    found = re.search(rf'<tr><td class="name">{re.escape(label)}</td><td>([^<]*)</td></tr>', page)
    assert found, f"no row {label!r}"
    return html.unescape(found.group(1))


def evaluate_json(capsys, scene_file: Path) -> dict:
    rc, out, _ = run_main(capsys, "evaluate", scene_file, "--json")
    assert rc == 0
    return json.loads(out)


@pytest.mark.parametrize("kind", ["plain", "result"])
def test_report_names_every_camera_and_every_image_exists(reports, kind):
    folder = reports[kind]
    page = (folder / "report.html").read_text(encoding="utf-8")
    for cam in read_scene(INTERSECTION).cameras:
        assert f"<h2>Camera {cam.name}</h2>" in page
        assert f'<td class="name">{cam.name}</td>' in page  # its row of the camera table
    links = image_links(page)
    # overview, coverage, DORI, requirements, and per camera its render and its panorama cut (every camera has one)
    assert len(links) == 4 + 2 * 4
    for src in links:
        assert not src.startswith(("/", "http:", "https:", "file:")) and ".." not in src, src
        path = folder / src
        assert path.is_file() and path.read_bytes()[:8] == PNG_MAGIC, src
    assert "http://" not in page and "https://" not in page  # nothing fetched from the network


def test_report_metrics_are_evaluates(capsys, reports, solved):
    for kind, scene_file in (("plain", INTERSECTION), ("result", solved / "scene.toml")):
        page = (reports[kind] / "report.html").read_text(encoding="utf-8")
        ev = evaluate_json(capsys, scene_file)
        assert cell(page, "coverage") == f"{100 * ev['coverage']:.2f} %"
        assert cell(page, "overlap") == f"{100 * ev['overlap']:.2f} %"
        assert cell(page, "reachable") == f"{100 * ev['reachable']:.2f} %"
        assert cell(page, "coverage of reachable") == f"{100 * ev['coverage_of_reachable']:.2f} %"
        assert cell(page, "pedestrians covered") == f"{100 * ev['pedestrian_coverage']:.2f} % of {ev['pedestrians']}"
        for p in ev["pedestrian_details"]:
            row = (f'<tr><td class="name">{p["name"]}</td><td class="name">{"yes" if p["covered"] else "no"}</td>'
                   f'<td class="name">{p["camera"] or "-"}</td><td>{p["q_pr"]:.4f}</td><td>{p["q_pv"]:.4f}</td>'
                   f'<td>{p["q_p"]:.4f}</td></tr>')
            assert row in page, row
        for c in ev["cameras"]:  # samples covered, in the camera table's last column
            assert re.search(rf'<td class="name">{c["name"]}</td>.*<td>{c["covered"]}</td></tr>', page), c["name"]
    assert "chosen by <b>greedy</b>" in (reports["result"] / "report.html").read_text(encoding="utf-8")


def test_report_numbers_equal_evaluate_exactly(capsys, solved):
    from ptz3d.report import gather_report
    from ptz3d.site import Site

    ev = evaluate_json(capsys, solved / "scene.toml")
    scene = read_scene(solved / "scene.toml")
    data = gather_report(Site.from_scene(scene), scene.cameras).numbers
    for key in ("coverage", "overlap", "reachable", "coverage_of_reachable", "target_coverage", "pedestrian_coverage",
                "rho", "samples"):
        assert data["metrics"][key] == pytest.approx(ev[key], abs=1e-12), key
    assert data["pedestrian_details"] == ev["pedestrian_details"]
    assert data["requirements"] == ev["requirements"] and data["requirement_score"] == ev["requirement_score"]
    assert [c["covered"] for c in data["cameras"]] == [c["covered"] for c in ev["cameras"]]
    json.dumps(data)  # plain: JSON-ready as it is


def requirement_row(r: dict) -> str:
    """The report's table row of one of ``evaluate --json``'s ``requirements``."""
    area = f"{r['samples']} pedestrians" if r["area"] == "pedestrians" else f"{r['area']}, {r['samples']} samples"
    cells = [r["level"] or "-", f"{r['px_per_m']:g}", f"{r['weight']:g}", f"{100 * r['min_share']:.2f} %", area,
             f"{100 * r['share']:.2f} %", f"{100 * r['reachable']:.2f} %", "&#x2713; met" if r["met"] else "&#x2717; not met"]
    return (f'<tr><td class="name">{r["name"]}</td><td class="name">{cells[0]}</td>'
            + "".join(f"<td>{c}</td>" for c in cells[1:]) + "</tr>")


def section(page: str, title: str) -> str:
    """The HTML from heading ``title`` to the next h2."""
    start = page.index(f"<h2>{title}</h2>")
    return page[start:page.index("<h2>", start + 1)]


def test_report_requirements_table_is_evaluates(capsys, tmp_path):
    """Each row of the requirements table is evaluate --json's, and the table stands above the camera table."""
    ev = evaluate_json(capsys, REQUIREMENTS)
    out = tmp_path / "out"
    rc, stdout, err = run_main(capsys, "report", REQUIREMENTS, "-o", out, "--json")
    assert rc == 0, err
    doc = json.loads(stdout)
    assert doc["requirements"] == ev["requirements"] and len(doc["requirements"]) == 5
    assert doc["requirement_score"] == ev["requirement_score"] and doc["requirements_implicit"] is False
    page = (out / "report.html").read_text(encoding="utf-8")
    table = section(page, "Operational requirements")
    for r in ev["requirements"]:
        assert requirement_row(r) in table, requirement_row(r)
    n_met = sum(r["met"] for r in ev["requirements"])
    assert f"Requirement score <b>{ev['requirement_score']:.4f}</b>. {n_met} of 5 requirements met." in table
    assert cell(page, "requirement score") == f"{ev['requirement_score']:.4f}"
    assert page.index("<h2>Operational requirements</h2>") < page.index("<h2>Cameras</h2>")
    assert 'src="images/requirements.png"' in table and (out / "images" / "requirements.png").is_file()


def test_report_without_requirements_shows_the_implicit_one(capsys, reports):
    ev = evaluate_json(capsys, INTERSECTION)
    assert ev["requirements_implicit"] and [r["name"] for r in ev["requirements"]] == ["roi"]
    table = section((reports["plain"] / "report.html").read_text(encoding="utf-8"), "Operational requirements")
    (row,) = ev["requirements"]
    assert requirement_row(row) in table, requirement_row(row)
    assert "the implicit one" in table and f"<b>{ev['requirement_score']:.4f}</b>" in table


HOSTILE_SCENE = """version = 1
[scene]
name = "<script>alert('scene')</script>"
size = [30.0, 30.0]
interval = 1.0
[[buildings]]
corner = [12.0, 12.0]
size = [6.0, 6.0, 8.0]
[[pedestrians]]
name = "P&1 'x'"
position = [5.0, 5.0]
[[cameras]]
name = "C&1 'x'"
position = [2.0, 2.0, 6.0]
pan = 45.0
tilt = 30.0
"""


def test_report_escapes_names_and_pdf_without_browser(capsys, tmp_path, monkeypatch):
    """Names reach the page escaped; --pdf with no browser: one line, exit 0, report.html complete."""
    import ptz3d.report

    scene_file = tmp_path / "hostile.toml"
    scene_file.write_text(HOSTILE_SCENE, encoding="utf-8")
    monkeypatch.setattr(ptz3d.report, "find_browser", lambda: None)
    out = tmp_path / "out"
    rc, stdout, err = run_main(capsys, "report", scene_file, "-o", out, "--pdf")
    assert rc == 0, err
    lines = stdout.strip().splitlines()
    assert len(lines) == 2 and lines[1].startswith("no report.pdf: no headless Chromium found"), stdout
    assert not (out / "report.pdf").exists()
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "<script>" not in page
    assert "&lt;script&gt;alert(&#x27;scene&#x27;)&lt;/script&gt;" in page
    assert "C&amp;1 &#x27;x&#x27;" in page and "C&1" not in page
    assert "P&amp;1 &#x27;x&#x27;" in page
    assert page.rstrip().endswith("</html>")
    for src in image_links(page):
        assert (out / src).is_file(), src


def test_report_pdf_with_chromium(capsys, tmp_path):
    from ptz3d.report import find_browser

    if find_browser() is None:
        pytest.skip("no headless Chromium on PATH")
    out = tmp_path / "out"
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(HOSTILE_SCENE, encoding="utf-8")
    rc, stdout, err = run_main(capsys, "report", scene_file, "-o", out, "--pdf", "--json")
    assert rc == 0, err
    doc = json.loads(stdout)
    assert doc["pdf"] == str(out / "report.pdf") and doc["pdf_note"] is None
    assert doc["html"] == str(out / "report.html") and all(Path(p).is_file() for p in doc["images"])
    assert [c["name"] for c in doc["cameras"]] == ["C&1 'x'"]
    pdf = (out / "report.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and len(pdf) > 10_000


def test_report_bad_result_is_one_line_and_writes_nothing(capsys, tmp_path):
    bad = tmp_path / "result.json"
    bad.write_text("{not json", encoding="utf-8")
    out = tmp_path / "out"
    rc, _, err = run_main(capsys, "report", INTERSECTION, "--result", bad, "-o", out)
    assert rc == 2 and err.startswith("ptz3d: error: --result:") and err.count("\n") == 1, err
    assert not (out / "report.html").exists()
