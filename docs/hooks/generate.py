"""MkDocs hooks: the pages and figures that are generated at build time, so that they cannot rot.

- ``reference/problem-files.md``: every key of the problem files' JSON Schema (``tslip-opt
  schema``), with its type, allowed values, default and unit;
- ``reference/cli.md``: every command of the argument parser (``tslip_opt.cli.build_parser``);
- ``reference/api.md``: the public API (``tslip_opt._EXPORTS``) from its docstrings
  (mkdocstrings);
- ``reference/results.md``: the fields of ``solution.json`` and ``branch.json`` from a gait and
  a branch computed here, checked against the descriptions in ``result_fields.py``;
- the figures of the first gait (``problems/ostrich_vpa.yaml``, solved here) and the model sketch;
- from committed results: the verdict counts of the reproduction (``results/paper_protocol``)
  and the curve of folds (``benchmarks/results/vpb_folds.json``); the benchmark tables are
  included from ``benchmarks/results/*.md`` (``<!-- include: PATH -->``).

A page names generated text with a marker ``<!-- gen:NAME -->`` (see ``MARKERS``); an unknown
marker, an undescribed result field or a description of a field no longer written fails the
build.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
from functools import cache
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

sys.path.insert(0, str(Path(__file__).parent))
import model_sketch  # noqa: E402
import result_fields  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
FIRST_GAIT = ROOT / "problems" / "ostrich_vpa.yaml"
FIGURE_DIR = "assets/gen"
#: problem keys whose schema gives no description: their meaning and unit, here (a numeric key
#: with neither fails the build)
NOTES = {
    "model.preset": "morphology filling every `model` field not given (`human`: upright runner)",
    "model.damper": "damper law: `bilinear` F = -c (l0 - l) ldot, `linear` F = -c ldot",
    "vp.frame": "`body`: VP fixed in the trunk; `world`: VP kept above/below the CoM",
    "vp.mode": "how the GRF is focused on the VP (see the concepts: VP modes)",
    "objective": "weighted sum of registered objective terms",
    "objective[].name": "a registered objective (see the concepts: objectives)",
    "transcription.integrator": "`rk8`: Dormand-Prince 8th order, one step per interval",
    "solver.takeoff": "`auto`: each fixed take-off guard in turn, then the MPCC homotopy; or one",
    "solver.hessian": "`auto`: limited-memory when the NLP is square, else exact",
    "solver.square": "`newton`: a square NLP from a solved neighbour by Newton's method first",
    "solver.ipopt": "extra IPOPT options, passed through (name: value)",
    "model.gravity": "gravitational acceleration, m/s^2",
    "gait.duty_factor.target": "stance time / step time, -",
    "gait.duty_factor.min": "lower bound of the duty factor, -",
    "gait.duty_factor.max": "upper bound of the duty factor, -",
    "vp.radius": "VP distance from the CoM, m (> 0 above: VPA; < 0 below: VPB)",
    "vp.angle_deg": "VP direction from the CoM, deg from the upward vertical towards +x",
    "objective[].weight": "weight of the term in the sum, -",
    "objective[].targets.duty_factor": "target duty factor, -",
    "objective[].targets.touchdown_angle_deg": "target touch-down leg angle, deg",
    "objective[].targets.mean_trunk_angle_deg": "target mean trunk angle, deg",
    "objective[].targets.peak_vertical_grf_bw": "target peak vertical GRF, body weights",
    "transcription.nodes.compression": "shooting intervals, touch-down to midstance",
    "transcription.nodes.decompression": "shooting intervals, midstance to take-off",
    "transcription.nodes.flight": "samples of the foot clearance in flight",
    "transcription.substeps": "integrator steps per shooting interval",
    "solver.tolerance": "IPOPT tolerance (scaled NLP units); Newton's residual target",
    "solver.max_iterations": "IPOPT iteration limit per attempt",
    "solver.max_wall_time_s": "wall-time limit per problem (sweep: per case), s",
    "solver.print_level": "IPOPT's print level (0 silent)",
}
BOUND_UNIT = "in the unit of the freed parameter"


# --- the JSON Schema of problem files ----------------------------------------------------------


@cache
def problem_schema() -> dict:
    """The JSON Schema exactly as ``tslip-opt schema`` prints it."""
    out = subprocess.run(
        [sys.executable, "-m", "tslip_opt", "schema"], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def _resolve(node: dict, defs: dict) -> tuple[dict, bool]:
    """The node behind ``$ref`` / ``anyOf [X, null]``, and whether null is allowed."""
    nullable = False
    if "anyOf" in node:
        options = [o for o in node["anyOf"] if o.get("type") != "null"]
        nullable = len(options) < len(node["anyOf"])
        node = {**options[0], **{k: v for k, v in node.items() if k != "anyOf"}}
    if "$ref" in node:
        target = defs[node["$ref"].split("/")[-1]]
        node = {
            **target,
            **{k: v for k, v in node.items() if k != "$ref"},
            "description": node.get("description", target.get("description", "")),
        }
    return node, nullable


def schema_rows(schema: dict) -> list[dict]:
    """One row per key of the schema (sections too), in the schema's order: dotted key (``[]``
    for the items of a list), the resolved node and whether null is allowed."""
    defs, rows = schema.get("$defs", {}), []

    def visit(properties: dict, prefix: str):
        for name, raw in properties.items():
            node, nullable = _resolve(raw, defs)
            key = f"{prefix}{name}"
            rows.append({"key": key, "node": node, "nullable": nullable})
            if "properties" in node:
                visit(node["properties"], key + ".")
            elif node.get("type") == "array" and "items" in node:
                item, _ = _resolve(node["items"], defs)
                if "properties" in item:
                    visit(item["properties"], key + "[].")

    visit(schema["properties"], "")
    return rows


def _kind(node: dict, nullable: bool) -> str:
    """Type and allowed values of a schema node, in a few words."""
    if "enum" in node:
        text = " \\| ".join(f"`{v}`" for v in node["enum"])
    elif "const" in node:
        text = f"`{node['const']}`"
    else:
        kind = node.get("type", "any")
        text = {"object": "mapping", "array": "list", "number": "number"}.get(kind, kind)
        limits = [
            f"{op} {node[k]}"
            for k, op in (
                ("exclusiveMinimum", ">"),
                ("minimum", "≥"),
                ("exclusiveMaximum", "<"),
                ("maximum", "≤"),
            )
            if k in node
        ]
        if limits:
            text += " " + ", ".join(limits)
    return text + (" or null" if nullable else "")


def _cell(value) -> str:
    """A value as a table cell (JSON, in backticks)."""
    return "`" + json.dumps(value).replace("|", "\\|") + "`"


def _lookup(data, key: str):
    """The value at a dotted key (``[]`` takes a list's first item); KeyError if absent."""
    for part in key.split("."):
        if part.endswith("[]"):
            data = data[part[:-2]][0]
        else:
            data = data[part]
    return data


def escape(text: str) -> str:
    """Plain text (a docstring or help string) for a Markdown table cell: reST literals as
    Markdown code, ``<`` and ``_`` outside code not taken for HTML or emphasis, ``|`` not for
    a cell border, one line."""
    parts = text.replace("``", "`").replace("|", "\\|").split("`")
    for i in range(0, len(parts), 2):  # outside code spans: no HTML, no emphasis
        parts[i] = parts[i].replace("<", "&lt;").replace("_", "\\_")
    return "`".join(parts).replace("\n", " ")


def _meaning(row: dict) -> str:
    """Description and unit of a key; a numeric key without either fails the build."""
    key, node = row["key"], row["node"]
    text = NOTES.get(key) or node.get("description", "")
    if not text and key.startswith("free.") and key.endswith((".min", ".max")):
        text = f"{'lower' if key.endswith('min') else 'upper'} bound, {BOUND_UNIT}"
    if not text and node.get("type") in ("number", "integer"):
        raise PluginError(
            f"problem key `{key}` has no unit: add a description to the schema "
            f"or an entry to NOTES in {Path(__file__).name}"
        )
    return escape(text)


def _default(key: str, node: dict, sections: dict, required: list) -> str:
    """A key's default: its own, or the value in the default of the section holding it (a
    section's own default is shown key by key)."""
    if "properties" in node:
        return "required" if key in required else ""
    if "default" in node:
        return _cell(node["default"])
    parts = key.split(".")
    for i in range(len(parts) - 1, 0, -1):
        section = ".".join(parts[:i])
        try:
            return _cell(_lookup(sections.get(section), ".".join(parts[i:])))
        except (KeyError, IndexError, TypeError):
            continue
    return "required" if key in required else ""


def problem_keys_page(schema: dict, resolved: dict) -> str:
    """The reference page of problem-file keys: one table per top-level section."""
    rows = schema_rows(schema)
    keys = {r["key"] for r in rows}
    stray = sorted(set(NOTES) - keys)
    if stray:
        raise PluginError(f"NOTES names keys that the schema no longer has: {stray}")
    sections: dict = {}
    lines = [
        "# Problem-file keys",
        "",
        "Generated from the JSON Schema of problem files (`tslip-opt schema`) when these "
        "pages were built. *Default* is the schema's; *ostrich, 4 m/s* is the value "
        "`tslip-opt check` fills in for a file that gives only `gait: {speed: 4.0}` (the "
        "speed trends fill the touch-down angle and the damping). `objective[]` is an item "
        "of the `objective` list. Unknown keys are rejected.",
        "",
    ]
    header = [
        "| key | type and allowed values | default | ostrich, 4 m/s | meaning and unit |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        key, node = row["key"], row["node"]
        if "." not in key and "[" not in key:
            lines += ["", f"## `{key}`", "", _meaning(row), "", *header]
        default = _default(key, node, sections, schema.get("required", []))
        if "properties" in node:
            sections[key] = node.get("default")
        try:
            filled = _cell(_lookup(resolved, key)) if "properties" not in node else ""
        except (KeyError, IndexError, TypeError):
            filled = ""
        meaning = "the section (above)" if "." not in key and "[" not in key else _meaning(row)
        lines.append(
            f"| `{key}` | {_kind(node, row['nullable'])} | {default} | {filled} | {meaning} |"
        )
    return "\n".join(lines) + "\n"


# --- the command line --------------------------------------------------------------------------


#: arguments the parser gives no help for: "command argument" -> what they are (a note of an
#: argument the parser no longer has fails the build)
ARGUMENT_NOTES = {
    "tslip-opt check file": "a problem file (YAML)",
    "tslip-opt solve file": "a problem file (YAML)",
    "tslip-opt continue file": "a problem file whose gait starts the branch",
    "tslip-opt sweep file": "a sweep file (YAML: base, grid, overrides, output)",
    "tslip-opt simulate file": "a problem file (YAML)",
    "tslip-opt cache build file": "a problem file or a sweep file",
}


def _actions_table(parser, command: str, used: set) -> list[str]:
    """Arguments of one (sub)parser as a Markdown table (``used``: the argument notes taken)."""
    import argparse

    rows = ["| argument | meaning | default |", "|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        name = ", ".join(action.option_strings) or action.dest
        note = f"{command} {action.dest}"
        meaning = escape(action.help or ARGUMENT_NOTES.get(note, ""))
        used.add(note)
        if action.choices:
            meaning += " (one of " + ", ".join(f"`{c}`" for c in action.choices) + ")"
        hidden = action.default in (None, False, argparse.SUPPRESS)
        default = "" if hidden else f"`{action.default}`"
        rows.append(f"| `{name}` | {meaning} | {default} |")
    return rows if len(rows) > 2 else []


def cli_sections(parser, prog: str = "tslip-opt") -> list[tuple[str, str, object]]:
    """(command, help, parser) of the parser and every subcommand, depth first."""
    import argparse

    found = [(prog, parser.description or "", parser)]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                for command, text, p in cli_sections(sub, f"{prog} {name}"):
                    found.append((command, text or helps.get(name, ""), p))
    return found


def cli_page() -> str:
    """The reference page of every command, from ``tslip_opt.cli.build_parser``."""
    from tslip_opt.cli import build_parser

    lines = [
        "# Command line",
        "",
        "Generated from the argument parser of `tslip-opt` when these "
        "pages were built; `tslip-opt COMMAND --help` prints the same. `python -m tslip_opt` "
        "works too.",
    ]
    used: set = set()
    for command, text, parser in cli_sections(build_parser()):
        usage = parser.format_usage().removeprefix("usage: ").strip()
        lines += [
            "",
            f"## `{command}`",
            "",
            escape(text),
            "",
            "```text",
            usage,
            "```",
            "",
            *_actions_table(parser, command, used),
        ]
    if set(ARGUMENT_NOTES) - used:
        raise PluginError(
            f"ARGUMENT_NOTES of arguments the parser no longer has: "
            f"{sorted(set(ARGUMENT_NOTES) - used)}"
        )
    return "\n".join(lines) + "\n"


# --- the Python API ----------------------------------------------------------------------------


def api_page() -> str:
    """The reference page of the public API: each name of ``tslip_opt._EXPORTS`` rendered by
    mkdocstrings from the docstrings of the module that defines it."""
    import tslip_opt

    lines = [
        "# Python API",
        "",
        "Generated from the docstrings of the public API "
        "(`tslip_opt.__all__`) when these pages were built. `import tslip_opt` imports "
        "neither CasADi nor matplotlib; each name loads its module on first use. See "
        "[Use it from Python](../guide/python.md) for a worked session; the fields of a "
        "`Problem` are the [problem-file keys](problem-files.md).",
    ]
    for name, (module, attribute) in sorted(tslip_opt._EXPORTS.items()):
        lines += [
            "",
            f"::: tslip_opt.{module}.{attribute}",
            "    options:",
            "      show_root_heading: true",
            f'      heading: "tslip_opt.{name}"',
            f'      toc_label: "tslip_opt.{name}"',
            "      heading_level: 2",
        ]
    return "\n".join(lines) + "\n"


# --- result files ------------------------------------------------------------------------------


def leaf_keys(data, prefix: str = "", stop: tuple = ("problem", "nlp")) -> list[str]:
    """Dotted keys of the leaves of a JSON document (a list is a leaf, except ``points``, whose
    items' keys are ``points[].KEY``); the sections in ``stop`` are leaves."""
    keys = []
    for name, value in data.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict) and value and key not in stop:
            keys += leaf_keys(value, key + ".", stop)
        elif key == "points" and value:
            keys += [key] + sorted({f"points[].{k}" for point in value for k in point})
        elif not (isinstance(value, dict) and not value):
            keys.append(key)
    return keys


def _matches(pattern: str, key: str) -> bool:
    """A key pattern (``*``: one segment) matches a dotted key."""
    want, have = pattern.split("."), key.split(".")
    return len(want) == len(have) and all(w in ("*", h) for w, h in zip(want, have))


def fields_table(described: list, sample: dict, what: str) -> list[str]:
    """The Markdown table of ``described`` fields, checked against the ``sample`` document."""
    keys = leaf_keys(sample)
    undescribed = [k for k in keys if not any(_matches(f[0], k) for f in described)]
    gone = [f[0] for f in described if not f[3] and not any(_matches(f[0], k) for k in keys)]
    if undescribed or gone:
        raise PluginError(
            f"{what}: fields written but not described in result_fields.py: "
            f"{undescribed}; described but not written: {gone}"
        )
    rows = ["| field | unit | meaning |", "|---|---|---|"]
    for pattern, unit, meaning, optional in described:
        note = " *(only in some results)*" if optional else ""
        rows.append(f"| `{pattern}` | {unit} | {meaning}{note} |")
    return rows


def results_page(solution: dict, branch: dict) -> str:
    """The reference page of ``solution.json`` and ``branch.json``."""
    return "\n".join(
        [
            "# Result files",
            "",
            "Generated when these pages were built: the tables list every field of a "
            "`solution.json` and a `branch.json` computed during the build (the first gait, and a "
            "short branch of `problems/slip.yaml`); the build fails if a field is written without "
            "a description here. SI units and the paper's degrees; `*` stands for any name at that "
            "level. The arrays of `trajectory.npz` label themselves (`columns`: every array's "
            "column names and units); see [Exporting](../guide/export.md).",
            "",
            "## `solution.json`",
            "",
            *fields_table(result_fields.SOLUTION_FIELDS, solution, "solution.json"),
            "",
            "## `branch.json`",
            "",
            "Written by `tslip-opt continue` (see [Continuation]"
            "(../guide/branches.md)) beside `branch.csv` (the same points, one row each) and "
            "`points/NNNN/solution.json` of every point.",
            "",
            *fields_table(result_fields.BRANCH_FIELDS, branch, "branch.json"),
            "",
        ]
    )


# --- computed samples --------------------------------------------------------------------------


@cache
def workdir() -> Path:
    """A scratch directory for this build's computed samples."""
    return Path(tempfile.mkdtemp(prefix="tslip-docs-"))


@cache
def first_gait() -> Path:
    """The gait of ``problems/ostrich_vpa.yaml``, solved, certified and written; its directory."""
    import tslip_opt
    from tslip_opt.solution import write_solution

    gait = tslip_opt.solve(tslip_opt.load_problem(FIRST_GAIT))
    if not gait.success:
        raise PluginError(f"the first gait of the docs is not certified: {gait.message}")
    return write_solution(workdir() / "ostrich_vpa", gait)


@cache
def sample_branch() -> dict:
    """A short certified branch of the pure SLIP in the touch-down angle, as ``branch.json``."""
    import tslip_opt
    from tslip_opt.branch_files import write_branch

    problem = tslip_opt.load_problem(ROOT / "problems" / "slip.yaml")
    branch = tslip_opt.continue_branch(problem, "gait.touchdown_angle_deg", step=0.5, max_points=2)
    directory = write_branch(workdir() / "slip_branch", branch, problem)
    return json.loads((directory / "branch.json").read_text())


def command_output(argv: list[str]) -> str:
    """What ``tslip-opt ARGV`` prints (run in this process)."""
    from tslip_opt.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(argv)
    if code != 0:
        raise PluginError(f"tslip-opt {' '.join(argv)} exited with {code}")
    return buffer.getvalue()


def gait_figures() -> dict[str, bytes]:
    """PNG of every figure of the first gait's report (``figures.SOLUTION_FIGURES``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import tslip_opt
    from tslip_opt.figures import SOLUTION_FIGURES

    saved = tslip_opt.load(first_gait())
    images = {}
    for name, (_, figure) in SOLUTION_FIGURES.items():
        fig = figure(saved)
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=80, bbox_inches="tight")
        plt.close(fig)
        images[f"{FIGURE_DIR}/first-gait/{name}.png"] = buffer.getvalue()
    return images


def fenced(text: str) -> str:
    return f"```text\n{text.rstrip()}\n```"


#: ``<!-- gen:NAME -->`` in a page -> the function that makes its text
def status_rows() -> str:
    """The table rows of every status, checked against ``statuses.Status``."""
    from tslip_opt.statuses import Status

    values = [s.value for s in Status]
    if set(values) != set(result_fields.STATUSES):
        raise PluginError(
            f"statuses {values}, but result_fields.STATUSES describes "
            f"{sorted(result_fields.STATUSES)}"
        )
    return "\n".join(f"| `{v}` | {result_fields.STATUSES[v]} |" for v in values)


def trajectory_rows() -> str:
    """The table rows of every ``trajectory.npz`` array and its columns with units."""
    from tslip_opt.results import TRAJECTORY_COLUMNS

    return "\n".join(
        f"| `{key}` | " + ", ".join(f"`{c}` ({u})" for c, u in labels) + " |"
        for key, labels in TRAJECTORY_COLUMNS.items()
    )


def vpb_fold_rows() -> str:
    """The table of the committed curve of folds (``benchmarks/results/vpb_folds.json``):
    the fold's VP radius at each speed."""
    data = json.loads((ROOT / "benchmarks" / "results" / "vpb_folds.json").read_text())
    folds = [f for f in data["folds"] if f["status"] == "success"]
    if len(folds) != len(data["folds"]):
        raise PluginError("benchmarks/results/vpb_folds.json has folds that are not certified")
    return "\n".join(
        [
            "| speed (m/s) | " + " | ".join(f"{f['fold_in_value']:g}" for f in folds) + " |",
            "|---|" + "---|" * len(folds),
            "| fold r_VP (m) | " + " | ".join(f"{f['parameter']:.5f}" for f in folds) + " |",
        ]
    )


def reproduction_counts() -> str:
    """The verdict counts of the committed protocol run (``results/paper_protocol``: its
    ``report/reproduction.json`` and ``summary.csv``), in a sentence."""
    import csv
    from collections import Counter

    run = ROOT / "results" / "paper_protocol"
    verdicts = Counter(
        r["verdict"] for r in json.loads((run / "report" / "reproduction.json").read_text())
    )
    with open(run / "summary.csv", newline="") as fh:
        statuses = [row["status"] for row in csv.DictReader(fh)]
    words = {
        "agree": "agree",
        "partial": "partly agree",
        "disagree": "disagree",
        "paper-inconsistent": "show the paper contradicting itself",
        "not-testable": "cannot be tested on this grid",
    }
    if set(verdicts) - set(words):
        raise PluginError(f"unknown verdicts in reproduction.json: {set(verdicts) - set(words)}")
    parts = [f"{verdicts[v]} {text}" for v, text in words.items() if verdicts[v]]
    return (
        f"Of the {sum(verdicts.values())} rows of the committed protocol run, "
        + ", ".join(parts[:-1])
        + f" and {parts[-1]}; {statuses.count('success')} of its "
        f"{len(statuses)} (case, take-off) solves certify."
    )


MARKERS = {
    "trajectory-columns": trajectory_rows,
    "reproduction-counts": reproduction_counts,
    "vpb-folds": vpb_fold_rows,
    "statuses": status_rows,
    "first-gait-problem": lambda: f"```yaml\n{FIRST_GAIT.read_text().rstrip()}\n```",
    "first-gait-show": lambda: fenced(command_output(["show", str(first_gait())])),
    "first-gait-figures": lambda: "\n".join(
        f"- `{name}`: {title}"
        for name, (title, _) in __import__(
            "tslip_opt.figures", fromlist=["SOLUTION_FIGURES"]
        ).SOLUTION_FIGURES.items()
    ),
    "objectives": lambda: "\n".join(
        f"| `{entry.name}` | {entry.unit} |"
        for entry in __import__("tslip_opt.objectives", fromlist=["OBJECTIVES"]).OBJECTIVES
    ),
}


# --- the hooks ---------------------------------------------------------------------------------


def on_config(config):
    """No background compiles from a docs build; figures without a display."""
    os.environ.setdefault("TSLIP_OPT_COMPILE", "never")
    os.environ.setdefault("MPLBACKEND", "Agg")
    return config


def on_files(files, config):
    """Add the generated pages and figures."""
    resolved = load_problem_mapping({"gait": {"speed": 4.0}})
    solution = json.loads((first_gait() / "solution.json").read_text())
    pages = {
        "reference/problem-files.md": problem_keys_page(problem_schema(), resolved),
        "reference/cli.md": cli_page(),
        "reference/api.md": api_page(),
        "reference/results.md": results_page(solution, sample_branch()),
    }
    images = {**gait_figures(), f"{FIGURE_DIR}/tslip-model.svg": model_sketch.svg()}
    for path, content in {**pages, **images}.items():
        files.append(File.generated(config, path, content=content))
    return files


def load_problem_mapping(data: dict) -> dict:
    """The resolved form of a problem given as a mapping (what ``tslip-opt check`` prints)."""
    import tslip_opt

    return tslip_opt.load_problem(data).resolved()


def on_page_markdown(markdown, page, config, files):
    """Replace the ``<!-- gen:NAME -->`` markers of a page."""
    import re

    def replace(match):
        name = match.group(1)
        if name not in MARKERS:
            raise PluginError(
                f"{page.file.src_uri}: unknown marker gen:{name} (known: {sorted(MARKERS)})"
            )
        return MARKERS[name]()

    markdown = re.sub(r"<!-- include: ([\w./-]+) -->", lambda m: included(m.group(1)), markdown)
    return re.sub(r"<!-- gen:([\w-]+) -->", replace, markdown)


def included(path: str) -> str:
    """A Markdown file of the repository (e.g. a benchmark's results), its headings two levels
    down so that they sit under the page's own sections."""
    source = ROOT / path
    if not source.is_file():
        raise PluginError(f"included file {path} does not exist")
    text = source.read_text(encoding="utf-8")
    return "\n".join("##" + line if line.startswith("#") else line for line in text.splitlines())
