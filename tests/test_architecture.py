"""The package's shape (docs/architecture.md, issue 18): the layers of the import-linter
contract in pyproject.toml hold, no module depends on itself through others, and no
module imports another package's private names.

The import graph is grimp's (the library import-linter is built on): every ``import``
statement of ``src/ehalab``, those inside functions included."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "ehalab"
ROOT = SRC.parent

grimp = pytest.importorskip("grimp")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources() -> list[Path]:
    return sorted(PKG.rglob("*.py"))


@pytest.fixture(scope="module")
def graph():
    sys.path.insert(0, str(SRC))
    try:
        return grimp.build_graph("ehalab", cache_dir=None)
    finally:
        sys.path.remove(str(SRC))


def test_no_module_imports_itself_through_others(graph):
    """No import cycle between modules (the three circles of issue 18 and any new one).
    The package ``ehalab`` itself is left out: it imports the API it re-exports, and a
    module reading ``ehalab.__version__`` does not make a cycle at run time."""
    cycles = []
    for m in sorted(graph.modules):
        if m == "ehalab":
            continue
        for n in graph.find_modules_directly_imported_by(m):
            if n in (m, "ehalab"):
                continue
            chain = graph.find_shortest_chain(importer=n, imported=m)
            if chain and "ehalab" not in chain:
                cycles.append(" -> ".join((m, *chain)))
    assert cycles == []


def test_a_cycle_would_be_found(graph):
    """The check above can fail: a chain back exists where one is known to."""
    assert graph.find_shortest_chain(importer="ehalab.paper.reproduce",
                                     imported="ehalab.model.scenario")
    assert graph.find_shortest_chain(importer="ehalab.model.scenario",
                                     imported="ehalab.paper.reproduce") is None


def _private_imports(me: str, is_package: bool, text: str) -> list[str]:
    """``from X import _name`` / ``import X._mod`` in module ``me`` (source ``text``)
    where the private part belongs to a package ``me`` is not inside of."""
    pkg = me if is_package else me.rpartition(".")[0]
    bad = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("ehalab"):
                continue
            names = [target + "." + a.name for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.startswith("ehalab")]
        else:
            continue
        for full in names:
            parts = full.split(".")
            for i, part in enumerate(parts):
                if part.startswith("_") and not part.startswith("__"):
                    # the package the private name belongs to; the names of a private module
                    # (``studies._common``) are its package's
                    cut = i - 1 if i and parts[i - 1].startswith("_") else i
                    owner = ".".join(parts[:cut])
                    if not (me == owner or me.startswith(owner + ".")):
                        bad.append(f"{me}:{node.lineno} imports {full}")
                        break
    return bad


def test_no_module_imports_another_packages_private_names():
    """A private name (``_x``) is used only inside the package that owns it: the
    package's utilities ``ehalab._atomic`` and ``ehalab._optional`` anywhere in ehalab,
    ``ehalab.studies._spec`` and the helpers of ``ehalab.studies._common`` inside
    ehalab.studies, a public module's ``_helper`` in no other module."""
    bad = [b for p in _sources()
           for b in _private_imports(_module_name(p), p.name == "__init__.py", p.read_text())]
    assert bad == []


def test_the_private_name_rule_can_fail():
    """The rule flags what it should (a sibling's private helper, another subpackage's
    private module) and nothing else."""
    src = ("from ..model.scenario import _convert\nfrom ..studies import _spec\n"
           "from .._atomic import write_text\nfrom . import control\nfrom ._x import y\n"
           "import ehalab.studies._store\n")
    assert _private_imports("ehalab.sim.probe", False, src) == [
        "ehalab.sim.probe:1 imports ehalab.model.scenario._convert",
        "ehalab.sim.probe:2 imports ehalab.studies._spec",
        "ehalab.sim.probe:6 imports ehalab.studies._store"]
    assert _private_imports("ehalab.studies.probe", False, src)[:1] == [
        "ehalab.studies.probe:1 imports ehalab.model.scenario._convert"]
    inner = "from ._common import _base\nfrom .._atomic import _x\n"
    assert _private_imports("ehalab.studies._tune", False, inner) == []
    assert _private_imports("ehalab.sim.loop", False, "from ..studies._common import _base\n") == [
        "ehalab.sim.loop:1 imports ehalab.studies._common._base"]


@pytest.mark.skipif(shutil.which("lint-imports") is None, reason="import-linter not installed")
def test_import_linter_contracts_hold():
    """``lint-imports`` (the contracts of pyproject.toml: the layers, the reference
    models apart) passes on the source tree, as in .ci/run."""
    env = {"PYTHONPATH": str(SRC), "PATH": __import__("os").environ["PATH"]}
    r = subprocess.run(["lint-imports", "--no-cache"], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "0 broken" in r.stdout


def _doc_layers() -> list[str]:
    """The layer picture of docs/architecture.md: the first column of the code block
    after the ``<!-- layers`` marker, top to bottom."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text.split("<!-- layers", 1)[1].split("```", 2)[1]
    rows = [line.split("  ")[0].strip() for line in block.splitlines() if line.strip()]
    return [" | ".join(p.strip() for p in r.split("|")) for r in rows]


def _contract(contract_id: str) -> dict:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (c,) = [c for c in cfg["contracts"] if c["id"] == contract_id]
    return c


def test_the_layer_picture_is_the_contract():
    """docs/architecture.md draws the layers import-linter checks, in the same order, and
    every subpackage of ehalab (and the command line) stands in it."""
    layers = [" | ".join(p.strip() for p in row.split("|")) for row in _contract("layers")["layers"]]
    assert _doc_layers() == layers
    named = {p.strip() for row in layers for p in row.split("|")}
    subpackages = {d.name for d in PKG.iterdir() if (d / "__init__.py").is_file()}
    assert subpackages | {"cli"} == named


def test_every_subpackage_says_what_it_may_import():
    """Each subpackage's __init__ docstring names what lives there and what it may import."""
    for d in sorted(PKG.iterdir()):
        init = d / "__init__.py"
        if init.is_file():
            doc = ast.get_docstring(ast.parse(init.read_text())) or ""
            assert "May import" in doc or "may import" in doc, d.name


def _from_imports(path: Path, root_pkg: str | None) -> list[tuple[int, str, str]]:
    """(line, module, name) of every ``from ehalab... import name`` in a file, those inside
    functions included (most of the package's imports are lazy)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            parts = root_pkg.split(".")
            target = ".".join(parts[: len(parts) - (node.level - 1)] + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        if target == "ehalab" or target.startswith("ehalab."):
            out.extend((node.lineno, target, a.name) for a in node.names)
    return out


def test_every_lazy_import_resolves():
    """Each ``from ehalab.x import y`` in src/, tests/ and benchmarks/ names a module and
    a name that exist (an import inside a function fails only when it runs; a move can
    leave one behind)."""
    import importlib

    files = [(p, _module_name(p)) for p in _sources()]
    files += [(p, None) for d in ("tests", "benchmarks") for p in sorted((ROOT / d).glob("*.py"))]
    missing = []
    for path, mod in files:
        pkg = None if mod is None else (mod if path.name == "__init__.py" else mod.rpartition(".")[0])
        for line, target, name in _from_imports(path, pkg):
            try:
                m = importlib.import_module(target)
            except ImportError as exc:
                if exc.name and not exc.name.startswith("ehalab"):
                    continue  # an optional dependency missing here
                missing.append(f"{path.relative_to(ROOT)}:{line}: {target} ({exc})")
                continue
            if not hasattr(m, name):
                try:
                    importlib.import_module(f"{target}.{name}")
                except ImportError:
                    missing.append(f"{path.relative_to(ROOT)}:{line}: {target}.{name}")
    assert missing == []


#: the size rule (issue 18): no module over MAX_MODULE_LINES lines, no function or method
#: over MAX_FUNCTION_LINES lines of code. A function's docstring does not count (numpydoc
#: docstrings are long by design, and tests/test_docstrings.py wants them); blank lines and
#: comments inside the code do. Vendored and generated files are not Python here (uPlot
#: in studio/static/vendor/ is JavaScript), so every .py file of src/ehalab is checked.
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80


def _oversize(text: str, name: str) -> list[str]:
    """What breaks the size rule in one module's source."""
    out = []
    n = len(text.splitlines())
    if n > MAX_MODULE_LINES:
        out.append(f"{name}: {n} lines")
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = node.end_lineno - node.lineno + 1
            doc = node.body[0] if node.body else None
            if (isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant)
                    and isinstance(doc.value.value, str)):
                lines -= doc.end_lineno - doc.lineno + 1
            if lines > MAX_FUNCTION_LINES:
                out.append(f"{name}:{node.lineno} {node.name}(): {lines} lines of code")
    return out


def test_no_module_over_600_lines_no_function_over_80():
    bad = [b for p in _sources() for b in _oversize(p.read_text(), str(p.relative_to(ROOT)))]
    assert bad == []


def test_the_size_rule_can_fail():
    """A long function fails, its docstring does not count, a long module fails."""
    body = "".join(f"    x{i} = {i}\n" for i in range(79))
    doc = '    """' + "doc\n" * 50 + '    """\n'
    assert _oversize(f"def f():\n{doc}{body}", "m") == []  # def + 79: 80 lines of code
    assert _oversize(f"def f():\n{doc}{body}    return 1\n", "m") == ["m:1 f(): 81 lines of code"]
    assert _oversize("x = 1\n" * 601, "m") == ["m: 601 lines"]
