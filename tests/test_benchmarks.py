"""Smoke test of the benchmark script (quick mode): it runs, certifies, and writes its results.
No timing is asserted: CI machines differ."""
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_quick_benchmark_runs(tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import run
    finally:
        sys.path.pop(0)
    out = tmp_path / "latest.json"
    assert run.main(["--quick", "--no-cli", "--no-scaling", "--no-compile", "--repeats", "1",
                     "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    graph = report["tslip_opt"]["graph"]
    assert graph["certified"] == graph["cases"] == 4
    assert report["tslip_opt"]["with_stability"]["certified"] == 4
    assert report["tslip_opt"]["stability_pairs"]["certified"] == [4]
    assert report["tslip_opt"]["stability_pairs"]["stability_stage_s"][0] > 0
    assert report["baseline"]["cases"] == 4 and "ratio" in report and "ratio_whole_sweep" in report
    stages = graph["stages_s"]
    assert all(stages[name] > 0 for name in ("ipopt", "certify", "analysis", "trajectory", "files"))
    # the quick grid's cases are not grid neighbours of each other: all start from the guess
    assert stages["newton"] == 0 and graph["certified_by_newton"] == 0
    assert stages["stability"] == 0 and sum(stages.values()) < graph["total_s"]
    assert 0 < graph["core_s"] < graph["total_s"]
    from tslip_opt import api, verify
    assert api.certify is verify.certify  # the stage timers are removed after each sweep
    assert "| certified gaits |" in out.with_suffix(".md").read_text()


def test_postproc_benchmark_runs(tmp_path):
    """benchmarks/postproc.py on three gaits, this checkout against itself: both analyses and
    both writers agree, and every stage is timed."""
    sys.path.insert(0, str(ROOT))
    try:
        from benchmarks import postproc
    finally:
        sys.path.pop(0)
    out = tmp_path / "postproc.json"
    assert postproc.main(["--gaits", "3", "--repeats", "1", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["gaits"] == 3 and report["analyses_equal"] and report["files_equal"]
    assert all(t > 0 for key in ("analyze_ms", "write_unsynced_ms", "write_fsync_ms")
               for t in report[key])
