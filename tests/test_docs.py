"""The documentation site: it builds strictly (a warning is an error); every code block of its
pages and of the README runs or is checked (yaml files validated, set-up and cluster commands
parsed, shown output compared), none hides in an indented block; the commands and names its
prose gives are valid; its generated references list exactly the problem-file keys of the JSON
Schema and every command of the argument parser; its study pages show the committed results."""

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from .conftest import ROOT

DOCS = ROOT / "docs"
README = ROOT / "README.md"
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
#: code blocks that run, and code blocks that are checked without running here: a ``yaml`` block
#: is a file (its first line ``# file: NAME``) that the page's later blocks use and that is
#: validated as a problem or sweep file; ``sh`` blocks are the set-up commands (venv and pip
#: install), which .ci/run itself runs; ``console`` blocks are commands for other machines (a
#: Dask cluster), whose arguments are parsed; ``text`` is output (after "prints": the output of
#: the block before it, checked)
RUN, SHOWN = ("bash", "python"), ("yaml", "sh", "text", "console")
SETUP_LINE = re.compile(r"^(python3 -m venv \.venv|\. \.venv/bin/activate|pip install -e \S+)$")
#: pages whose code blocks another test runs (and checks the output of): page -> that test file
RUN_ELSEWHERE = {"guide/python.md": "tests/test_api.py"}
HAVE_MKDOCS = all(importlib.util.find_spec(m) for m in ("mkdocs", "material", "mkdocstrings"))
NEEDS_DOCS_EXTRA = pytest.mark.skipif(
    not HAVE_MKDOCS, reason="the docs extra is not installed (pip install -e '.[docs]')"
)
#: an inline command with one of these is a synopsis (``[-o DIR]``, ``csv|mat``), not an example
SYNOPSIS = re.compile(r"[\[\]|…]|\.\.\.")
#: a command named in a sentence, not an example: ``tslip-opt solve``, ``tslip-opt perturb DIR``
MENTION = re.compile(r"^tslip-opt [a-z]+(?: [A-Z_]+)*$")
PROBLEM_FILE = re.compile(r"\bproblems/[\w.-]+\.yaml\b")


def pages() -> list[str]:
    """Every hand-written page, relative to docs/."""
    return sorted(
        p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if "hooks" not in p.parts
    )


def sources() -> dict[str, str]:
    """The text of every page and of the README, by name."""
    texts = {page: (DOCS / page).read_text(encoding="utf-8") for page in pages()}
    return {**texts, "README.md": README.read_text(encoding="utf-8")}


def blocks(page: str) -> list[tuple[str, str]]:
    """(language, code) of every fenced block of a page (or ``README.md``), in order."""
    return FENCE.findall(sources()[page])


def test_fences_are_found():
    text = 'a\n```bash\necho 1\n```\n\n```python title="x"\nprint(2)\n```\n'
    assert FENCE.findall(text) == [("bash", "echo 1\n"), ("python", "print(2)\n")]


def code_outside_fences(text: str) -> list[str]:
    """The code blocks Markdown makes of a page's text outside its fenced blocks (indented
    blocks, unclosed or ``~~~`` fences): each one is an example that nothing runs."""
    import markdown

    rest = FENCE.sub("", text)
    stray = re.findall(r"^[ \t]*(?:```|~~~).*$", rest, re.M)
    extensions = ["admonition", "attr_list", "tables", "toc", "pymdownx.superfences"]
    html = markdown.markdown(rest, extensions=extensions + ["pymdownx.details"])
    return stray + re.findall(r"<pre>.*?</pre>", html, re.S)


@NEEDS_DOCS_EXTRA
def test_code_outside_fenced_blocks_is_found():
    text = "a\n\n    tslip-opt solve x.yaml\n\n```bash\necho 1\n```\n- item\n\n    more text\n"
    assert len(code_outside_fences(text)) == 1  # the indented command; the list text is no code
    assert code_outside_fences("- a\n\n    ```bash\n    echo 1\n    ```\n")  # in a list


@NEEDS_DOCS_EXTRA
def test_every_code_block_is_fenced():
    for name, text in sources().items():
        assert code_outside_fences(text) == [], f"{name}: a code block that is not run"


def test_every_block_is_run_or_checked():
    for name in sources():
        for language, code in blocks(name):
            assert language in RUN + SHOWN, f"{name}: a ```{language} block (not run)"
            if language == "yaml":
                assert code.startswith("# file: "), f"{name}: a yaml block without `# file:`"
            if language == "sh" and name != "README.md":
                steps = [s.strip() for line in code.splitlines() for s in line.split("&&")]
                assert all(SETUP_LINE.match(s) for s in steps), f"{name}: sh block {code!r}"


def test_pages_run_elsewhere_are_run_there():
    for page, test_file in RUN_ELSEWHERE.items():
        assert page in (ROOT / test_file).read_text(), f"{test_file} does not run {page}"


def yaml_files(name: str) -> dict[str, str]:
    """The yaml blocks of a page: file name -> content."""
    return {
        code.splitlines()[0].removeprefix("# file: ").strip(): code
        for language, code in blocks(name)
        if language == "yaml"
    }


def validate_input_file(path: Path) -> None:
    """Load a problem or sweep file through the spec (a one-line SpecError if invalid)."""
    from tslip_opt.spec import SWEEP_KEYS, load_problem, read_yaml
    from tslip_opt.sweep_spec import load_sweep

    data = read_yaml(path)
    is_sweep = isinstance(data, dict) and any(k in data for k in SWEEP_KEYS)
    (load_sweep if is_sweep else load_problem)(path)


def test_every_yaml_block_is_a_valid_problem_or_sweep_file(tmp_path):
    checked = 0
    for name in sources():
        directory = tmp_path / name.replace("/", "_")  # as run: problems/ beside the files
        directory.mkdir()
        (directory / "problems").symlink_to(ROOT / "problems")
        for file_name, code in yaml_files(name).items():
            (directory / file_name).write_text(code)
            validate_input_file(directory / file_name)
            checked += 1
    assert checked >= 10


def test_the_short_protocol_sweep_is_the_protocol():
    """The reproduction page's runnable sweep has the paper protocol's base problem and
    overrides, only fewer cases."""
    small = yaml.safe_load(yaml_files("guide/reproduction.md")["protocol_small.yaml"])
    full = yaml.safe_load((ROOT / "problems" / "paper_protocol.yaml").read_text())
    assert small["base"] == full["base"] and small["overrides"] == full["overrides"]


def inline_commands(text: str) -> list[str]:
    """The commands a page names in its prose (inline code spans, also across a line break)
    and in its ``console`` blocks, synopses left out."""
    spans = re.findall(r"(?<!`)`([^`]+)`(?!`)", FENCE.sub("", text))
    lines = [
        line
        for lang, code in FENCE.findall(text)
        if lang == "console"
        for line in code.splitlines()
    ]
    commands = [" ".join(c.split()) for c in spans + lines]
    prefixes = ("tslip-opt ", "python benchmarks/", "dask ")
    return [
        c
        for c in commands
        if c.startswith(prefixes) and not SYNOPSIS.search(c) and not MENTION.match(c)
    ]


def parse_benchmark_arguments(script: Path, arguments: list[str]) -> None:
    """Parse ``arguments`` with the argument parser of a benchmark script, running nothing
    else than its imports (its parser's ``parse_args`` stops the script)."""
    import argparse
    import runpy

    class Parsed(Exception):
        pass

    def parse(parser, args=None, namespace=None):
        original(parser, args, namespace)
        raise Parsed

    original = argparse.ArgumentParser.parse_args
    argv = sys.argv
    try:
        argparse.ArgumentParser.parse_args = parse
        sys.argv = [str(script), *arguments]
        with pytest.raises(Parsed):
            runpy.run_path(str(script), run_name="__main__")
    finally:
        argparse.ArgumentParser.parse_args = original
        sys.argv = argv


def check_command(command: str) -> None:
    """A command named in the docs: its arguments parse, the files it names exist."""
    import shlex

    words = shlex.split(command)
    if words[0] == "tslip-opt":
        from tslip_opt import __version__
        from tslip_opt.cli import build_parser

        if words[1:] != [__version__]:  # else what `tslip-opt --version` prints
            build_parser().parse_args(words[1:])
    elif words[0] == "python":
        parse_benchmark_arguments(ROOT / words[1], words[2:])
    else:
        dask_worker = pytest.importorskip("distributed.cli.dask_worker")
        from distributed.cli import dask_scheduler

        cli = {"worker": dask_worker.main, "scheduler": dask_scheduler.main}[words[1]]
        cli.make_context(" ".join(words[:2]), words[2:])


def test_the_commands_named_in_the_prose_are_valid(capsys):
    """Each full study and cluster command the docs name but do not run (they take minutes, or
    other machines): its arguments parse, and the problem, sweep and benchmark files it names
    exist; every problem file a page names is valid."""
    commands = sorted({c for text in sources().values() for c in inline_commands(text)})
    assert len(commands) > 20
    for command in commands:
        try:
            check_command(command)
        except SystemExit as exc:  # --version and --help exit 0
            if exc.code:
                pytest.fail(f"`{command}`: {capsys.readouterr().err.strip()}")
    named = {m for text in sources().values() for m in PROBLEM_FILE.findall(text)}
    assert [name for name in sorted(named) if not (ROOT / name).is_file()] == []
    for name in sorted(named):
        validate_input_file(ROOT / name)


def python_name(dotted: str):
    """The module or attribute a dotted ``tslip_opt...`` name stands for (ImportError or
    AttributeError if there is none)."""
    import importlib

    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            target = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for part in parts[cut:]:
            target = getattr(target, part)
        return target
    raise ImportError(dotted)


def test_the_python_names_in_the_prose_exist():
    """Every ``tslip_opt.NAME`` the pages name (``tslip_opt.perturb.stabilize(directory)``) is a
    module or attribute of the package."""
    spans = [
        span.strip()
        for text in sources().values()
        for span in re.findall(r"(?<!`)`([^`]+)`(?!`)", FENCE.sub("", text))
    ]
    names = {m.group(1) for m in map(re.compile(r"^(tslip_opt(?:\.\w+)+)").match, spans) if m}
    assert len(names) > 10
    missing = []
    for name in sorted(names):
        try:
            python_name(name)
        except (ImportError, AttributeError):
            missing.append(name)
    assert missing == []


def page_env() -> dict:
    """The environment of a page's commands: no compiles, no display, this Python's scripts."""
    return {
        **os.environ,
        "TSLIP_OPT_COMPILE": "never",
        "MPLBACKEND": "Agg",
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
    }


def run_block(language: str, code: str, directory: Path) -> subprocess.CompletedProcess:
    """Run one bash or python block in ``directory``."""
    command = (
        ["bash", "-euo", "pipefail", "-c", code]
        if language == "bash"
        else [sys.executable, "-c", code]
    )
    return subprocess.run(
        command, cwd=directory, env=page_env(), capture_output=True, text=True, timeout=300
    )


NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def same_output(shown: str, printed: str) -> bool:
    """The output a page shows is what its block printed: the same words, and the same numbers
    to 2 % (or both below 1e-6: residuals), line by line."""
    shown_lines, printed_lines = shown.strip().splitlines(), printed.strip().splitlines()
    if len(shown_lines) != len(printed_lines):
        return False
    for a, b in zip(shown_lines, printed_lines):
        if NUMBER.sub("#", a).split() != NUMBER.sub("#", b).split():
            return False
        for x, y in zip(map(float, NUMBER.findall(a)), map(float, NUMBER.findall(b))):
            if abs(x - y) > 0.02 * max(abs(x), abs(y)) and max(abs(x), abs(y)) > 1e-6:
                return False
    return True


def test_shown_output_is_compared():
    assert same_output("radius 1.865 (k -7.94)\n", "radius 1.8651 (k -7.941)")
    assert not same_output("radius 1.865", "radius 1.7")
    assert not same_output("stable", "unstable")
    assert same_output("after 20 steps 3.51e-09", "after 20 steps 4.2e-09")


def run_page(page: str, directory: Path) -> str:
    """Run the code blocks of a page in order in ``directory`` (the repository's problems/
    linked there), writing its yaml files first where they stand; a ``text`` block after a
    paragraph ending in "prints" must be the output of the block before it. The last block's
    output."""
    (directory / "problems").symlink_to(ROOT / "problems")
    text, last, printed = sources()[page], 0, None
    for number, match in enumerate(FENCE.finditer(text), 1):
        language, code = match.groups()
        prose, last = text[last : match.start()], match.end()
        if language == "yaml":
            name = code.splitlines()[0].removeprefix("# file: ").strip()
            (directory / name).write_text(code)
        elif language == "text" and prose.strip().endswith("prints") and printed is not None:
            assert same_output(code, printed), (
                f"{page}, block {number}: shown\n{code}printed\n{printed}"
            )
        elif language in RUN:
            out = run_block(language, code, directory)
            assert out.returncode == 0, f"{page}, block {number}:\n{code}\n{out.stdout}{out.stderr}"
            printed = out.stdout
    return printed


@pytest.mark.parametrize(
    "page",
    [p for p in pages() if p not in RUN_ELSEWHERE and any(lang in RUN for lang, _ in blocks(p))],
)
def test_the_examples_of_a_page_run(page, tmp_path):
    run_page(page, tmp_path)


def test_the_readme_links_to_pages_that_exist():
    links = re.findall(r"\]\((docs/[^)#]+)", README.read_text())
    assert len(links) > 10
    assert [link for link in links if not (ROOT / link).is_file()] == []


def test_the_readme_example_runs(tmp_path):
    assert "winner (grid): speed=5" in run_page("README.md", tmp_path)


def test_the_readme_set_up_commands_are_run():
    """The README's two set-up commands: the first one's commands are those of the getting-
    started page (run there), the second one is what .ci/run does."""
    first, second = [code for language, code in blocks("README.md") if language == "sh"]
    started = {
        line.strip()
        for language, code in blocks("getting-started.md")
        if language == "bash"
        for line in code.splitlines()
    }
    steps = [s.strip() for s in first.split("&&")]
    assert [s for s in steps if not SETUP_LINE.match(s) and s not in started] == []
    ci = (ROOT / ".ci" / "run").read_text().replace("python -m pip install --quiet", "pip install")
    steps = [s.strip() for s in second.split("&&")]
    assert [s for s in steps[2:] if s not in ci] == []  # after the venv, made fresh by .ci/run
    assert "--clear" in ci


def protocol_column(page_text: str) -> list[tuple[str, str, str, str]]:
    """(claim, paper, section, protocol cell) of the reproduction page's side-by-side table."""
    rows = []
    for line in page_text.splitlines():
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) == 7 and cells[0] not in ("claim", "---"):
            rows.append(tuple(cells[:4]))
    return rows


def test_the_reproduction_table_is_the_committed_protocol_run():
    """The protocol column of the side-by-side table is the committed reproduction.json of the
    protocol run, row by row."""
    committed = json.loads(
        (ROOT / "results" / "paper_protocol" / "report" / "reproduction.json").read_text()
    )
    want = [
        (r["claim"], r["paper"], r["section"], f"{r['ours']} ({r['verdict']})") for r in committed
    ]
    assert protocol_column((DOCS / "guide" / "reproduction.md").read_text()) == want


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site, built strictly."""
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "TSLIP_OPT_COMPILE": "never"}
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    return out


def schema_keys(schema: dict) -> set[str]:
    """Every key of the problem files' JSON Schema, sections too (``[]``: a list's items)."""
    defs, keys = schema["$defs"], set()

    def resolve(node):
        options = [o for o in node.get("anyOf", [node]) if o.get("type") != "null"]
        node = options[0]
        return defs[node["$ref"].rsplit("/", 1)[1]] if "$ref" in node else node

    def visit(node, prefix):
        for name, child in node.get("properties", {}).items():
            keys.add(prefix + name)
            child = resolve(child)
            visit(
                resolve(child["items"]) if child.get("type") == "array" else child,
                f"{prefix}{name}{'[]' if child.get('type') == 'array' else ''}.",
            )

    visit(schema, "")
    return keys


def table_keys(html: str) -> list[str]:
    """The keys in the first column of a page's tables."""
    return re.findall(r"<tr>\s*<td><code>([^<]+)</code></td>", html)


@NEEDS_DOCS_EXTRA
def test_the_key_reference_lists_exactly_the_schema_keys(site):
    schema = json.loads(
        subprocess.run(
            [sys.executable, "-m", "tslip_opt", "schema"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    listed = table_keys((site / "reference" / "problem-files" / "index.html").read_text())
    assert len(listed) == len(set(listed))
    assert set(listed) == schema_keys(schema)
    assert {"gait.speed", "free.vp_radius.min", "objective[].targets.duty_factor"} <= set(listed)


@NEEDS_DOCS_EXTRA
def test_the_cli_reference_lists_every_command(site):
    import argparse

    from tslip_opt.cli import build_parser

    html = (site / "reference" / "cli" / "index.html").read_text()
    commands = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    names = list(commands[0].choices)
    assert "solve" in names and "continue" in names
    for name in names:
        assert f"<code>tslip-opt {name}</code>" in html, name
    for option in ("--retry-failed", "--max-points", "--objective"):
        assert f"<code>{option}</code>" in html


@NEEDS_DOCS_EXTRA
def test_the_api_reference_has_every_public_name(site):
    import tslip_opt

    html = (site / "reference" / "api" / "index.html").read_text()
    for name in tslip_opt.__all__:
        assert re.search(rf"<h2[^>]*>\s*tslip_opt\.{name}\s*<", html), name
    assert "validated like a problem file" in html  # Problem.replace's docstring, rendered


def test_the_model_sketch_draws_the_paper_conventions():
    """At touch-down (theta_L < 90 deg) the hip is behind and above the foot; a pronograde
    trunk (theta_C = 100 deg) puts the CoM ahead of and slightly below the hip."""
    import numpy as np

    spec = importlib.util.spec_from_file_location(
        "model_sketch", DOCS / "hooks" / "model_sketch.py"
    )
    sketch = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sketch)
    g = sketch.geometry()
    foot, hip, com = g["foot"], g["hip"], g["com"]
    assert hip[0] < foot[0] and hip[1] > 0
    leg_deg = np.degrees(np.arctan2(hip[1], foot[0] - hip[0]))  # from the ground behind the foot
    assert leg_deg == pytest.approx(sketch.LEG_ANGLE_DEG)
    assert com[0] > hip[0] and com[1] < hip[1]
    trunk_deg = np.degrees(np.arctan2(com[0] - hip[0], com[1] - hip[1]))  # from the vertical
    assert trunk_deg == pytest.approx(sketch.TRUNK_ANGLE_DEG)
    assert 0 < g["line_y"] < com[1]  # VPB above the hip-foot line lies between it and the CoM


@NEEDS_DOCS_EXTRA
def test_the_study_pages_show_their_committed_results(site):
    """The reproduction page's verdict counts, the curve of folds and the benchmark tables come
    from the committed result files."""
    from collections import Counter

    rows = json.loads(
        (ROOT / "results" / "paper_protocol" / "report" / "reproduction.json").read_text()
    )
    counts = Counter(r["verdict"] for r in rows)
    html = (site / "guide" / "reproduction" / "index.html").read_text()
    assert f"Of the {len(rows)} rows of the committed protocol run, {counts['agree']} agree" in html
    folds = json.loads((ROOT / "benchmarks" / "results" / "vpb_folds.json").read_text())["folds"]
    html = (site / "guide" / "continuation" / "index.html").read_text()
    assert all(f"{f['parameter']:.5f}" in html for f in folds) and len(folds) == 9
    html = (site / "studies" / "benchmarks" / "index.html").read_text()
    included = re.findall(
        r"<!-- include: ([\w./-]+) -->", (DOCS / "studies" / "benchmarks.md").read_text()
    )
    assert len(included) >= 3
    for name in included:  # every plain cell of the first data row of each file's first table
        lines = [line for line in (ROOT / name).read_text().splitlines() if line.startswith("|")]
        cells = [c.strip() for c in lines[2].strip("|").split("|")]
        plain = [c for c in cells if re.fullmatch(r"[\w .,/()%-]+", c)]
        assert plain and all(f"<td>{c}</td>" in html for c in plain), (name, plain)
