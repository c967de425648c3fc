"""The structure of the package (docs/architecture.md): no import cycles between modules, every package installed,
``tidemmps check`` free of Taichi. The layering itself is the import-linter contract in pyproject.toml, which
``.ci/run`` checks with ``lint-imports``."""

import subprocess
import sys
import tomllib

import grimp

from tests.conftest import REPO


def strongly_connected(graph) -> list[set[str]]:
    """The import cycles of a grimp graph: its strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []
    counter = [0]

    def visit(module):
        index[module] = low[module] = counter[0]
        counter[0] += 1
        stack.append(module)
        on_stack.add(module)
        for imported in graph.find_modules_directly_imported_by(module):
            if imported not in index:
                visit(imported)
                low[module] = min(low[module], low[imported])
            elif imported in on_stack:
                low[module] = min(low[module], index[imported])
        if low[module] == index[module]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == module:
                    break
            if len(component) > 1:
                found.append(component)

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return found


def test_no_module_imports_itself_through_others():
    """No circle of imports between modules, counting the imports inside functions."""
    assert strongly_connected(grimp.build_graph("tidemmps")) == []


def test_every_package_is_installed():
    """pyproject.toml lists every package of the source tree (a package missing there is absent from a wheel)."""
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.relative_to(REPO).parent.parts) for p in (REPO / "tidemmps").rglob("__init__.py")}
    assert listed - {"tidemmps.scenes"} == found


def test_check_imports_no_taichi():
    """``tidemmps check`` describes a scene on the host: Taichi is not even imported (nothing compiles)."""
    code = ("import sys; from tidemmps.scene import load_scene, builtin_scene_path; "
            "from tidemmps.scene.describe import describe; "
            "describe(load_scene(builtin_scene_path('dam_break_block'))); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'taichi'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
