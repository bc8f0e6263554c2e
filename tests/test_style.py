"""Code style the review asks for that ruff does not check: no function over 80 lines."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "tslip_opt"
MAX_LINES = 80
#: functions left long on purpose: (module, function name) -> why
EXEMPT: dict[tuple[str, str], str] = {}


def long_functions(source: str, limit: int = MAX_LINES) -> list[tuple[str, int]]:
    """(qualified name, lines) of every function or method of ``source`` longer than ``limit``."""
    found = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                lines = child.end_lineno - child.lineno + 1
                if not isinstance(child, ast.ClassDef) and lines > limit:
                    found.append((name, lines))
                visit(child, name + ".")

    visit(ast.parse(source), "")
    return found


def test_the_check_finds_a_long_function():
    body = "".join(f"        x{i} = {i}\n" for i in range(MAX_LINES))
    assert long_functions(f"class C:\n    def f():\n{body}") == [("C.f", MAX_LINES + 1)]
    assert long_functions(f"def g():\n{body[:-len(body) // MAX_LINES]}") == []


def test_no_function_over_80_lines():
    found = [f"{path.name}: {name} ({lines} lines)" for path in sorted(PACKAGE.glob("*.py"))
             for name, lines in long_functions(path.read_text())
             if (path.stem, name) not in EXEMPT]
    assert not found, "split these functions: " + ", ".join(found)
