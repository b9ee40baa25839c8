"""The package's layers: no import cycle (lazy imports inside functions included), every
subpackage in the import-linter contract of `.importlinter`, the kernels importing only
Taichi, numpy, the standard library and the core, and drawing a run folder loading neither
Taichi nor plugins."""

import ast
import configparser
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def modules() -> dict[str, Path]:
    """Module name -> file of every module of the package, the kernels included."""
    out = {}
    for base, prefix in (
        (ROOT / "opiga_ti", ["opiga_ti"]),
        (ROOT / "kernels", ["opiga_ti", "kernels"]),
    ):
        for path in base.rglob("*.py"):
            parts = prefix + list(path.relative_to(base).with_suffix("").parts)
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports anywhere in its file (functions too)."""
    mods = modules()
    graph = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in mods]
                found = subs if len(subs) == len(node.names) else [base, *subs]
            else:
                continue
            for target in found:
                while target and target not in mods:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    targets.add(target)
        graph[name] = targets
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_even_through_imports_inside_functions():
    graph = import_graph()
    assert len(graph) > 60
    assert cycles(graph) == []
    # The check sees a cycle where there is one.
    assert cycles({**graph, "opiga_ti.core.values": {"opiga_ti.sim.simulator"}})


def test_every_subpackage_and_command_is_a_layer_of_the_contract():
    config = configparser.ConfigParser()
    config.read(ROOT / ".importlinter")
    layers = config["importlinter:contract:layers"]["layers"].split()
    named = {name.strip("()") for name in layers if name != "|"}
    packages = {p.name for p in (ROOT / "opiga_ti").iterdir() if (p / "__init__.py").is_file()}
    commands = {p.stem for p in (ROOT / "opiga_ti").glob("*.py") if p.stem != "__init__"}
    assert packages | commands | {"kernels"} == named


def test_the_kernels_import_only_taichi_numpy_and_the_core():
    allowed = ("opiga_ti.kernels", "opiga_ti.core")
    for name, targets in import_graph().items():
        if name.startswith("opiga_ti.kernels"):
            assert all(t.startswith(allowed) for t in targets), (name, targets)
    for path in (ROOT / "kernels").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module.split(".")[0]]
            else:
                continue
            outside = set(names) - {"taichi", "numpy"} - set(sys.stdlib_module_names)
            assert not outside, (path.name, outside)


def test_drawing_a_run_folder_loads_neither_taichi_nor_the_simulator():
    code = (
        "import sys, opiga_ti.figures.build, opiga_ti.analysis.report, opiga_ti.results.folder\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('taichi', 'opiga_plugin_spiral')"
        " or m.startswith(('opiga_ti.kernels', 'opiga_ti.sim', 'opiga_ti.controllers',"
        " 'opiga_ti.config', 'opiga_ti.experiments'))]\n"
        "print(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
    # The public names still load on first use.
    code = "import sys, opiga_ti; opiga_ti.simulate; print('taichi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "True", out.stderr
