"""Reports: every figure exists, decodes and is not empty; the findings follow the data."""
import base64
import copy
import html
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tslip_opt.cli import main
from tslip_opt.findings import CLAIMS, findings
from tslip_opt.report import report_solution
from tslip_opt.solution import write_solution

ROOT = Path(__file__).resolve().parents[1]


def check_page(manifest):
    html_path = Path(manifest["html"])
    page = html_path.read_text()
    images = re.findall(r"src='data:image/(png|gif);base64,([^']+)'", page)
    assert len(images) >= len(manifest["figures"])
    for _kind, data in images:
        img = Image.open(io.BytesIO(base64.b64decode(data)))
        img.load()
        assert img.size[0] > 100 and img.size[1] > 100
    md = Path(manifest["markdown"]).read_text()
    for item in manifest["figures"]:
        assert (html_path.parent / item["file"]).exists()
        assert f"({item['file']})" in md
        assert item["series"], f"figure {item['name']} plots nothing"
        assert all(n > 0 for n in item["series"].values()), item
    return page


def test_solution_report(solved, tmp_path):
    write_solution(tmp_path / "sol", solved["vpa_4"])
    manifest = report_solution(tmp_path / "sol")
    page = check_page(manifest)
    names = {f["name"] for f in manifest["figures"]}
    assert names == {"stick_figures", "grf", "trunk", "leg", "hip", "energies", "work"}
    n_stance = int(np.count_nonzero(solved["vpa_4"].trajectory["phase"] < 2))
    n_all = len(solved["vpa_4"].trajectory["t"])
    grf = next(f for f in manifest["figures"] if f["name"] == "grf")
    assert set(grf["series"].values()) == {n_stance}
    trunk = next(f for f in manifest["figures"] if f["name"] == "trunk")
    assert set(trunk["series"].values()) == {n_all}
    work = next(f for f in manifest["figures"] if f["name"] == "work")
    assert set(work["series"].values()) == {4}
    assert (tmp_path / "sol" / "report" / "report_files" / "step.gif").exists()
    assert "certificate" in page.lower() and "success" in page


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    path = tmp / "sweep.yaml"
    path.write_text(f"""
base: {ROOT / "problems" / "ostrich_vpa.yaml"}
grid:
  product:
    gait.speed: [4.0, 8.0]
    vp.radius: [-0.4, 0.2, 0.4]
overrides:
  - when: {{vp.radius: {{max: 0.0}}}}
    set: {{vp.frame: world}}
""")
    assert main(["sweep", str(path), "-o", str(tmp / "out"), "--jobs", "1", "--quiet"]) == 0
    return tmp / "out"


def test_sweep_report(small_sweep, capsys):
    assert main(["report", str(small_sweep), "--quiet"]) == 0
    manifest = json.loads((small_sweep / "report" / "report_files" / "figures.json").read_text())
    page = check_page(manifest)
    assert {f["name"] for f in manifest["figures"]} >= {
        "duty_and_peak_grf", "grf_profiles", "peak_grf_phase", "trunk_pitch", "work_vs_radius",
        "energy_fluctuations", "cost_of_transport"}
    for claim in CLAIMS:
        assert html.escape(claim.text) in page
    assert "Ranking by positive_hip_work" in page


def test_findings_follow_the_data(small_sweep):
    rows = json.loads((small_sweep / "summary.json").read_text())["cases"]
    table = findings(rows)
    assert [f["claim"] for f in table] == [c.key for c in CLAIMS]
    assert {f["verdict"] for f in table} <= {"agree", "disagree", "not covered"}
    by_key = {f["claim"]: f for f in table}
    assert by_key["pitch_direction"]["verdict"] == "agree"
    changed = copy.deepcopy(rows)
    vpa = next(r for r in changed if r["vp.radius"] > 0)
    vpa["metrics.pitch_direction_stance"] = "down"
    assert {f["claim"]: f for f in findings(changed)}["pitch_direction"]["verdict"] == "disagree"
    # R4 compares fluctuations between designs: swapping them flips the verdict
    flipped = copy.deepcopy(rows)
    for r in flipped:
        r["energy.kinetic_linear.fluctuation"] = -r["energy.kinetic_linear.fluctuation"]
        r["energy.total_com.fluctuation"] = -r["energy.total_com.fluctuation"]
    before = by_key["R4"]["verdict"]
    after = {f["claim"]: f for f in findings(flipped)}["R4"]["verdict"]
    assert before != after and {before, after} == {"agree", "disagree"}
    # no VPB at all: design-comparison claims are not covered
    only_vpa = [r for r in rows if r["vp.radius"] > 0]
    assert {f["claim"]: f for f in findings(only_vpa)}["R1"]["verdict"] == "not covered"


def test_reports_sharing_a_folder_keep_their_files(solved, tmp_path):
    """A second report into the same folder leaves every file of the first one as it was."""
    write_solution(tmp_path / "a", solved["vpa_4"])
    write_solution(tmp_path / "b", solved["vpb_6"])
    first = report_solution(tmp_path / "a", tmp_path / "out" / "a.html")
    files = {p: p.read_bytes() for p in (tmp_path / "out").rglob("*") if p.is_file()}
    assert len(files) > len(first["figures"]) + 2
    second = report_solution(tmp_path / "b", tmp_path / "out" / "b.html")
    assert all(path.read_bytes() == data for path, data in files.items())
    assert not {f["file"] for f in first["figures"]} & {f["file"] for f in second["figures"]}
    for manifest in (first, second):
        check_page(manifest)
    assert "![grf](a_files/grf.png)" in (tmp_path / "out" / "a.md").read_text()


def test_solution_figures_are_returned_not_written(solved, tmp_path):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from tslip_opt.figures import SOLUTION_FIGURES, plotted
    from tslip_opt.results import load
    write_solution(tmp_path / "sol", solved["vpa_4"])
    saved = load(tmp_path / "sol")
    before = sorted(tmp_path.rglob("*"))
    for name, (_, figure) in SOLUTION_FIGURES.items():
        fig = figure(saved)
        assert isinstance(fig, Figure) and plotted(fig), name
        plt.close(fig)
    assert sorted(tmp_path.rglob("*")) == before


def test_sweep_figures_are_returned_not_written(small_sweep):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from tslip_opt.figures import plotted
    from tslip_opt.results import SweepResult, read_sweep_rows
    from tslip_opt.sweep_figures import SWEEP_FIGURES
    view = SweepResult(small_sweep, tuple(read_sweep_rows(small_sweep)))
    before = sorted(small_sweep.rglob("*"))
    for name, (_, figure) in SWEEP_FIGURES.items():
        fig = figure(view)
        assert isinstance(fig, Figure) and plotted(fig), name
        plt.close(fig)
    assert sorted(small_sweep.rglob("*")) == before
