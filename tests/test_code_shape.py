"""The package's code stays in short functions: none in opiga_ti/ over 80 lines
(docstring included). Two functions of the kernels are longer, `physics._func_act` (one
robot's step: a Taichi func inlined into both schedules' kernels) and `World.__init__`
(the fields declared once, in one place): CONTRIBUTING.md says why."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "opiga_ti"
MAX_LINES = 80


def test_no_function_in_the_package_is_over_80_lines():
    long = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_LINES:
                    long.append(
                        f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {node.name} {lines}"
                    )
    assert not long, long
