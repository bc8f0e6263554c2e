"""Reports: a self-contained HTML page and a Markdown twin, with their figures, for one
solution or for a whole sweep (with the reproduction table of ``reproduction``)."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from .animation import recovery_animation, step_animation
from .atlas_figures import atlas_figures
from .figures import SOLUTION_FIGURES, Figures, pyplot, radius_color
from .files import atomic_write
from .findings import findings, optimum_rules
from .reproduction import branch_data, reproduction_blocks, write_reproduction
from .reproduction_figures import reproduction_figures
from .results import load, read_sweep_rows
from .solution import Solution
from .statuses import Status
from .sweep_figures import sweep_figures
from .tables import solution_tables, solver_outcome


def solution_figures(saved: Solution, figs: Figures) -> None:
    """Every figure of ``SOLUTION_FIGURES`` and the animation of the step, into ``figs``."""
    for name, (title, figure) in SOLUTION_FIGURES.items():
        figs.add(name, title, figure(saved))
    figs.animation = figs.directory / "step.gif"
    step_animation(saved, figs.animation, radius_color(saved.data["vp"]["radius"]))


def _summary_table(data: dict) -> list[tuple]:
    v = data.get("verification") or {}
    g, s = data["gait"], data["solver"]
    rows = [
        ("status", data["status"]),
        ("message", data["message"]),
        ("certificate", "passed" if v.get("passed") else "failed"),
        ("periodicity residual", v.get("periodicity_residual")),
        ("take-off condition", data.get("takeoff_condition") if data["status"] == Status.SUCCESS
         else "none (no gait)"),
        ("speed (m/s)", g["speed"]),
        ("duty factor", g["duty_factor"]),
        ("step length (m)", g["step_length"]),
        ("step time (s)", g["step_time"]),
        ("touch-down leg angle (deg)", data["touchdown"]["leg_angle_deg"]),
        (f"damping ({'N s/m^2' if data['model']['damper'] == 'bilinear' else 'N s/m'}, "
         f"{data['model']['damper']} damper)", data["model"]["damping"]),
        (
            "VP",
            f"r = {data['vp']['radius']:.3f} m, {data['vp']['frame']} frame, {data['vp']['mode']}",
        ),
        ("solver", f"{solver_outcome(s)}, {s['iterations']} iterations, {s['solve_time_s']:.3f} s"),
        ("objective", _objective_text(data)),
    ]
    st = data.get("stability") or {}
    if "spectral_radius" in st:
        rows.append(
            (
                "orbital stability",
                f"{'stable' if st['stable'] else 'unstable'}, spectral radius "
                f"{st['spectral_radius']:.4g} ({st['method']})",
            )
        )
    if st.get("closed_loop"):
        closed = st["closed_loop"]
        gains = ", ".join(f"{k} {v:.4g}" for k, v in closed["gains"].items())
        rows.append(("closed loop", f"{closed['verdict']}, spectral radius "
                                    f"{closed['spectral_radius']:.4g} ({gains})"))
    return rows


def recovery_figure(perturbed: dict):
    """Deviation from the gait per step after a perturbation (``perturb.json``), open and
    closed loop, on a log scale, with the recovery threshold."""
    fig, ax = pyplot().subplots(figsize=(6.4, 3.6))
    for loop, style in (("open_loop", "o--"), ("closed_loop", "s-")):
        run = perturbed.get(loop)
        if run and run["deviation"]:
            end = (f"fell ({run['fell']})" if run["fell"] else "recovered" if run["recovered"]
                   else "not recovered")
            ax.semilogy(range(1, len(run["deviation"]) + 1), run["deviation"], style,
                        label=f"{loop.replace('_', ' ')}: {end}")
    ax.axhline(perturbed["limits"]["recovered"], color="grey", lw=0.8, label="recovered")
    p = perturbed["perturbation"]
    ax.set_title(f"{p['kind'].replace('_', ' ')} {p['size']:g} {p['unit'].split(' ')[0]}")
    ax.set_xlabel("step")
    ax.set_ylabel("deviation at touch-down\n(l0, sqrt(g l0), rad, sqrt(g/l0))")
    ax.legend(fontsize=7)
    return fig


# --- pages ---------------------------------------------------------------------------------

def _html_table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _objective_text(data: dict) -> str:
    """The objective's physical value with its unit (the NLP's value for older files)."""
    record = data.get("objective") or {}
    if record.get("value") is None:
        return f"{data['solver']['objective']:.6g} (the NLP's value)"
    units = "; ".join(f"{t['name']}: {t['unit']}" for t in record["terms"])
    return f"{record['value']:.6g} ({units}; the NLP's value {record['nlp_value']:.6g})"


def _md_table(header, rows) -> str:
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return "" if value is None else str(value)


STYLE = (
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
    "table{border-collapse:collapse;margin:1em 0;font-size:12px}"
    "td,th{border:1px solid #ccc;padding:3px 6px}"
    "th{background:#eee}img{max-width:100%}"
    "pre{background:#f6f6f6;padding:1em;font-size:11px;overflow:auto}"
    ".agree{color:#1a7f37}.disagree{color:#b2182b}"
)


def _write_pages(out_html: Path, title: str, blocks: list, figs: Figures) -> dict:
    """blocks: ("table", heading, header, rows) | ("pre", heading, text) | ("figures",)."""
    h, md = (
        [
            f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1>"
        ],
        [f"# {title}", ""],
    )
    for block in blocks:
        if block[0] == "table":
            _, heading, header, rows = block
            h.append(f"<h2>{html.escape(heading)}</h2>{_html_table(header, rows)}")
            md += [f"## {heading}", "", _md_table(header, rows), ""]
        elif block[0] == "pre":
            _, heading, text = block
            h.append(f"<h2>{html.escape(heading)}</h2><pre>{html.escape(text)}</pre>")
            md += [f"## {heading}", "", "```", text, "```", ""]
        elif block[0] == "figures":
            for item in figs.items:
                data = base64.b64encode((out_html.parent / item["file"]).read_bytes()).decode()
                mime = "gif" if item["file"].endswith(".gif") else "png"
                h.append(f"<h2>{html.escape(item['title'])}</h2><img alt='{item['name']}' "
                         f"src='data:image/{mime};base64,{data}'>")
                md += [f"## {item['title']}", "", f"![{item['name']}]({item['file']})", ""]
            if figs.animation is not None:
                data = base64.b64encode(figs.animation.read_bytes()).decode()
                h.append(f"<h2>Animation of the step</h2><img alt='step' "
                         f"src='data:image/gif;base64,{data}'>")
                md += ["## Animation of the step", "",
                       f"![step]({figs.directory.name}/{figs.animation.name})", ""]
    h.append("</body></html>")
    atomic_write(out_html, "\n".join(h).encode())
    atomic_write(out_html.with_suffix(".md"), "\n".join(md).encode())
    manifest = {
        "html": str(out_html),
        "markdown": str(out_html.with_suffix(".md")),
        "figures": figs.items,
    }
    atomic_write(figs.directory / "figures.json", json.dumps(manifest, indent=2).encode())
    return manifest


def report_branch(directory: str | Path, out_html: str | Path | None = None) -> dict:
    """Report of a continued branch (``branch.json``) or a curve of folds (``folds.json``):
    its bifurcation diagrams and tables."""
    from .branch_report import report_page
    out_html = Path(out_html) if out_html else Path(directory) / "report" / "report.html"
    figs = Figures(out_html)
    title, blocks = report_page(directory, figs)
    return _write_pages(out_html, title, blocks, figs)


def report_solution(directory: str | Path, out_html: str | Path | None = None) -> dict:
    """Report of one solution directory: figures, HTML page, Markdown twin; returns the
    manifest (a continued branch's or a curve of folds' directory: ``report_branch``)."""
    from .branch_report import is_branch
    if is_branch(directory):
        return report_branch(directory, out_html)
    saved = load(directory)
    out_html = Path(out_html) if out_html else Path(saved.directory) / "report" / "report.html"
    figs = Figures(out_html)
    if saved.trajectory:
        solution_figures(saved, figs)
    perturbed = Path(saved.directory) / "perturb.json"
    if perturbed.is_file():
        figs.add("recovery", "Recovery from a perturbation (perturb.json)",
                 recovery_figure(json.loads(perturbed.read_text())))
    if perturbed.with_suffix(".npz").is_file():
        gif = figs.directory / "recovery.gif"
        recovery_animation(perturbed.with_suffix(".npz"), gif)
        figs.items.append({"name": "recovery_animation", "title": "Animation of the recovery",
                           "file": f"{figs.directory.name}/{gif.name}", "series": {}})
    data = saved.data
    v = data.get("verification") or {}
    blocks = [
        ("table", "Summary", ["quantity", "value"], _summary_table(data)),
        ("figures",),
        ("pre", "Work, energy and gait metrics", solution_tables(data) or "(not re-simulated)"),
        (
            "table",
            "Certificate",
            ["check", "value"],
            [
                (k, json.dumps(val) if isinstance(val, (dict, list)) else val)
                for k, val in v.items()
            ],
        ),
        (
            "table",
            "Solver",
            ["item", "value"],
            [
                (k, json.dumps(val) if isinstance(val, (dict, list)) else val)
                for k, val in data["solver"].items()
            ],
        ),
    ]
    title = (f"tslip-opt gait: {data['gait']['speed']:g} m/s, "
             f"r_VP = {data['vp']['radius']:+.3f} m ({data['status']})")
    return _write_pages(out_html, title, blocks, figs)


def report_sweep(directory: str | Path, out_html: str | Path | None = None,
                 objective: str = "positive_hip_work", progress: bool = False,
                 fold_curves=()) -> dict:
    """Report of a sweep directory: the paper's figure set, ranking, findings table, failures;
    ``fold_curves``: directories of curves of folds to draw over its grid (besides those in
    the sweep directory itself)."""
    from tqdm import tqdm

    from .ranking import compare
    directory = Path(directory)
    rows = read_sweep_rows(directory)
    out_html = Path(out_html) if out_html else directory / "report" / "report.html"
    figs = Figures(out_html)
    with tqdm(total=3, disable=not progress, desc="sweep report") as bar:
        sweep_figures(directory, rows, figs, fold_curves)
        atlas_figures(rows, figs)
        reproduction_figures(branch_data(rows), figs)  # best gaits only: no trajectory read
        bar.update(1)
        ranking = compare([directory], objective, by="gait.speed")
        rank_rows = [(g, i, r["case_id"], r.get("vp.radius"), r.get("vp.frame"), r["objective"])
                     for g, rs in ranking["groups"].items() for i, r in enumerate(rs, 1)]
        bar.update(1)
        found = findings(rows)
        bar.update(1)
    status_rows = [(r["case_id"], r.get("status"),  # a failed case has no take-off guard
                    r.get("takeoff_condition") if r.get("status") == Status.SUCCESS else "",
                    r.get("message")) for r in rows]
    optima = optimum_rules(rows)
    reproduced = write_reproduction(rows, out_html.parent / "reproduction.json", directory)
    blocks = [
        *reproduction_blocks(rows, reproduced),
        *[(
            "table",
            "Optimal VP designs against the paper's rules R1-R3",
            [
                "rule",
                "speed (m/s)",
                "objective",
                "optimal r_VP (m)",
                "region",
                "rule expects",
                "verdict",
                "searched",
            ],
            [tuple(o.values()) for o in optima],
        )][: bool(optima)],
        ("table", "Cases", ["case", "status", "take-off", "message"], status_rows),
        ("figures",),
        (
            "table",
            f"Ranking by {objective} per speed",
            ["speed", "rank", "case", "vp.radius", "frame", objective],
            rank_rows,
        ),
    ]
    ok = sum(r.get("status") == Status.SUCCESS for r in rows)
    manifest = _write_pages(
        out_html, f"tslip-opt sweep: {ok} of {len(rows)} cases certified", blocks, figs
    )
    manifest["findings"] = found
    manifest["reproduction"] = str(out_html.parent / "reproduction.json")
    return manifest
