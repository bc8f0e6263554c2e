"""The documentation site: it builds strictly (a warning is an error), every code block of its
pages runs, and its generated references list exactly the problem-file keys of the JSON Schema
and every command of the argument parser."""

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
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
#: code blocks that run, and code blocks that only show something: a ``yaml`` block whose first
#: line is ``# file: NAME`` is a file the page's later blocks use (other yaml blocks are snippets
#: and must parse); ``sh`` blocks are the set-up commands (venv and pip install), which .ci/run
#: itself runs; ``text`` and ``console`` are output
RUN, SHOWN = ("bash", "python"), ("yaml", "sh", "text", "console")
SETUP_LINE = re.compile(r"^(python3 -m venv \.venv|\. \.venv/bin/activate|pip install -e \S+)$")
#: pages whose code blocks another test runs (and checks the output of): page -> that test file
RUN_ELSEWHERE = {"guide/python.md": "tests/test_api.py"}
HAVE_MKDOCS = all(importlib.util.find_spec(m) for m in ("mkdocs", "material", "mkdocstrings"))


def pages() -> list[str]:
    """Every hand-written page, relative to docs/."""
    return sorted(
        p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if "hooks" not in p.parts
    )


def blocks(page: str) -> list[tuple[str, str]]:
    """(language, code) of every fenced block of a page, in order."""
    return FENCE.findall((DOCS / page).read_text(encoding="utf-8"))


def test_fences_are_found():
    text = 'a\n```bash\necho 1\n```\n\n```python title="x"\nprint(2)\n```\n'
    assert FENCE.findall(text) == [("bash", "echo 1\n"), ("python", "print(2)\n")]


def test_every_block_is_run_or_only_shown():
    for page in pages():
        text = (DOCS / page).read_text(encoding="utf-8")
        assert not re.search(r"^[ \t]+```", text, re.M), f"{page}: an indented fence (not run)"
        for language, code in blocks(page):
            assert language in RUN + SHOWN, f"{page}: a ```{language} block (not run)"
            if language == "yaml" and not code.startswith("# file: "):
                yaml.safe_load(code)  # a snippet: it must be YAML at least
            if language == "sh":
                steps = [s.strip() for line in code.splitlines() for s in line.split("&&")]
                assert all(SETUP_LINE.match(s) for s in steps), f"{page}: sh block {code!r}"


def test_pages_run_elsewhere_are_run_there():
    for page, test_file in RUN_ELSEWHERE.items():
        assert page in (ROOT / test_file).read_text(), f"{test_file} does not run {page}"


def run_page(page: str, directory: Path) -> None:
    """Run the code blocks of a page in order in ``directory`` (the repository's problems/
    linked there), writing its yaml files first where they stand."""
    (directory / "problems").symlink_to(ROOT / "problems")
    env = {
        **os.environ,
        "TSLIP_OPT_COMPILE": "never",
        "MPLBACKEND": "Agg",
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
    }
    for number, (language, code) in enumerate(blocks(page), 1):
        if language == "yaml":
            name = code.splitlines()[0].removeprefix("# file: ").strip()
            (directory / name).write_text(code)
            continue
        if language not in RUN:
            continue
        command = (
            ["bash", "-euo", "pipefail", "-c", code]
            if language == "bash"
            else [sys.executable, "-c", code]
        )
        out = subprocess.run(
            command, cwd=directory, env=env, capture_output=True, text=True, timeout=300
        )
        assert out.returncode == 0, f"{page}, block {number}:\n{code}\n{out.stdout}{out.stderr}"


@pytest.mark.parametrize(
    "page",
    [p for p in pages() if p not in RUN_ELSEWHERE and any(lang in RUN for lang, _ in blocks(p))],
)
def test_the_examples_of_a_page_run(page, tmp_path):
    run_page(page, tmp_path)


def test_the_readme_links_to_pages_that_exist():
    links = re.findall(r"\]\((docs/[^)#]+)", (ROOT / "README.md").read_text())
    assert len(links) > 10
    assert [link for link in links if not (ROOT / link).is_file()] == []


def test_the_readme_example_runs(tmp_path):
    section = (ROOT / "README.md").read_text().split("## One example", 1)[1].split("\n## ", 1)[0]
    ((language, code),) = FENCE.findall(section)
    commands = [line.strip() for line in section.splitlines() if line.startswith("    tslip-opt")]
    assert language == "yaml" and len(commands) == 1
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    (tmp_path / code.splitlines()[0].removeprefix("# ").strip()).write_text(code)
    env = {
        **os.environ,
        "TSLIP_OPT_COMPILE": "never",
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
    }
    out = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", commands[0]],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "winner (grid): speed=5" in out.stdout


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


@pytest.mark.skipif(
    not HAVE_MKDOCS, reason="the docs extra is not installed (pip install -e '.[docs]')"
)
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


@pytest.mark.skipif(
    not HAVE_MKDOCS, reason="the docs extra is not installed (pip install -e '.[docs]')"
)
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


@pytest.mark.skipif(
    not HAVE_MKDOCS, reason="the docs extra is not installed (pip install -e '.[docs]')"
)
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
