"""The package's layering, read from its import statements (docs/architecture.md).

    model, control, sim.loop, sim.serial_loop  the compiled numerical core: numpy, numba and math only (and _jit_cache)
    controllers, config       the controller declarations and their registry; schemas and run identity
    sim                       compiling a config, the loop, the result and what is computed from it
    pipeline, store           studies and the runner; the HDF5 store
    report, cli               read the store, write reports; the command line

Nothing below the pipeline imports the pipeline, the store or the report; the import graph has no
cycle, counting imports inside functions too; and no module loads a sibling through importlib.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "tsm_pipeline"
CORE = ("model", "control", "sim.loop", "sim.serial_loop")
CORE_EXTERNAL = {"numpy", "numba", "math", "__future__", "collections"}  # collections: namedtuple records
# model.jit imports _jit_cache before it defines the decorators: it only chooses where numba caches the kernels
CORE_INTERNAL = (*CORE, "_jit_cache")
BELOW_PIPELINE = ("model", "control", "controllers", "config", "sim", "paper", "_version", "defaults")
ABOVE = ("pipeline", "store", "report", "cli")


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = [p for p in rel.parts if p != "__init__"]
    return ".".join(parts)


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _imports(path: Path) -> list[tuple[str, bool, int]]:
    """(absolute module, is_internal, line) for every import in the file, nested ones included."""
    tree = ast.parse(path.read_text(), str(path))
    name = _module_name(path)
    package = name.split(".") if _is_package(path) else name.split(".")[:-1]
    package = [p for p in package if p]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                internal = alias.name == "tsm_pipeline" or alias.name.startswith("tsm_pipeline.")
                out.append((alias.name.removeprefix("tsm_pipeline").lstrip(".") if internal else alias.name,
                            internal, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                target = ".".join([*base, *([node.module] if node.module else [])])
                if node.module:
                    out.append((target, True, node.lineno))
                    continue
                for alias in node.names:  # "from . import x": x is a submodule, or a name of the package
                    sub = f"{target}.{alias.name}".lstrip(".")
                    out.append((sub if _exists(sub) else target, True, node.lineno))
            else:
                mod = node.module or ""
                internal = mod == "tsm_pipeline" or mod.startswith("tsm_pipeline.")
                out.append((mod.removeprefix("tsm_pipeline").lstrip(".") if internal else mod, internal, node.lineno))
    return out


def _exists(module: str) -> bool:
    path = PACKAGE.joinpath(*module.split("."))
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _in(module: str, layers: tuple[str, ...]) -> bool:
    return any(module == layer or module.startswith(layer + ".") for layer in layers)


def test_the_tree_has_the_documented_subpackages():
    for sub in ("model", "control", "controllers", "config", "sim", "pipeline", "store", "report"):
        assert (PACKAGE / sub / "__init__.py").exists(), sub


@pytest.mark.parametrize("module", [m for m in MODULES if _in(m, CORE)])
def test_the_numerical_core_imports_only_numpy_numba_math_and_itself(module):
    for target, internal, line in _imports(MODULES[module]):
        if internal:
            assert _in(target, CORE_INTERNAL), f"{module}:{line} imports tsm_pipeline.{target}, outside the core"
        else:
            assert target.split(".")[0] in CORE_EXTERNAL, f"{module}:{line} imports {target}"


@pytest.mark.parametrize("module", [m for m in MODULES if _in(m, BELOW_PIPELINE)])
def test_nothing_below_the_pipeline_imports_the_pipeline_store_or_report(module):
    for target, internal, line in _imports(MODULES[module]):
        if internal:
            assert not _in(target, ABOVE), f"{module}:{line} imports tsm_pipeline.{target}"


def test_the_store_does_not_import_the_pipeline_the_report_or_the_cli():
    for module in (m for m in MODULES if _in(m, ("store",))):
        for target, internal, line in _imports(MODULES[module]):
            if internal:
                assert not _in(target, ("pipeline", "report", "cli")), f"{module}:{line} imports {target}"


def test_the_store_reader_and_writer_do_not_import_each_other():
    for a, b in (("store.reader", "store.writer"), ("store.writer", "store.result_store")):
        assert not any(t == b for t, internal, _ in _imports(MODULES[a]) if internal), f"{a} imports {b}"


def test_the_import_graph_has_no_cycle():
    graph = {m: {t for t, internal, _ in _imports(p) if internal and t in MODULES and t != m}
             for m, p in MODULES.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_no_module_loads_the_package_through_importlib():
    for module, path in MODULES.items():
        text = path.read_text()
        assert "import_module(" not in text and "__import__(" not in text, module


# --- the equation index of docs/architecture.md ----------------------------------------------

ARCHITECTURE = PACKAGE.parent / "docs" / "architecture.md"
_ROW = re.compile(r"^\| (?P<eqs>\(\d\.\d+\)[^|]*) \| [^|]* \| `(?P<name>[\w.]+)` \|$")
# The equations the index must cover (issue 8): the model, the bounds, both controllers, the differentiators.
REQUIRED = {"2.1", "2.3", "2.4", "2.8", "2.9", "2.10", "2.14", "2.15", "3.9", "3.10", "3.12", "3.13", "3.23",
            "3.25", "3.26", "3.27", "3.28", "4.2", "4.4", "4.5"}


def _equation_index() -> list[tuple[list[str], str]]:
    text = ARCHITECTURE.read_text().split("## Equation index", 1)[1]
    rows = [_ROW.match(line) for line in text.splitlines() if line.startswith("| (")]
    assert all(rows), "a row of the equation index does not read | (x.y) | what | `qualified.name` |"
    return [(re.findall(r"\d\.\d+", m["eqs"]), m["name"]) for m in rows]


def _resolve(name: str):
    """The module, class or function of a qualified name."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(name)


def test_the_equation_index_covers_the_papers_model_and_controllers():
    listed = {eq for eqs, _ in _equation_index() for eq in eqs}
    assert REQUIRED <= listed, f"missing from the index: {sorted(REQUIRED - listed)}"


@pytest.mark.parametrize(("equations", "name"), _equation_index(), ids=lambda v: v if isinstance(v, str) else None)
def test_every_indexed_object_cites_its_equations_in_its_docstring(equations, name):
    doc = _resolve(name).__doc__ or ""
    for eq in equations:
        assert re.search(rf"(?<![\d.]){re.escape(eq)}(?!\d)", doc), f"{name}'s docstring does not cite ({eq})"


# --- a controller is one unit in one place (issue 21) -----------------------------------------

# The kind names of the task-space baselines as they are spelled in code, strings and comments (osc, osc_law,
# OSCController, Osc; jt_pd, jtpd, JtPd, JT_PD), not inside other words (oscillate).
KIND_NAMES = {
    "osc": re.compile(r"(?<![A-Za-z])(?:osc|OSC|Osc)(?![a-z])"),
    "jt_pd": re.compile(r"(?<![A-Za-z])(?:jt_?pd|JtPd|JT_PD)(?![a-z])"),
}


@pytest.mark.parametrize("kind", sorted(KIND_NAMES))
def test_a_controller_kind_is_named_only_by_the_registry_and_its_own_modules(kind):
    """Outside report/ and paper.py, a baseline's kind appears in the registry, its declaration
    (controllers/<kind>.py) and its compiled law (control/<kind>.py), and nowhere else: the schemas' union, the run
    identity, the compiled records, the loop and the continuous reference derive from the declaration."""
    named = {module for module, path in MODULES.items()
             if not _in(module, ("report", "paper")) and KIND_NAMES[kind].search(path.read_text())}
    assert named == {"controllers.registry", f"controllers.{kind}", f"control.{kind}"}, sorted(named)
