"""Every public function and method documents each of its parameters in a
numpydoc ``Parameters`` section (issue 13, point 10), as python-control's own
docstring test does; classes document their constructor's arguments under
``Parameters`` or, for data classes, ``Attributes``. The API reference
(docs/api, Sphinx + numpydoc) is built from these docstrings."""

import importlib
import inspect

import pytest

docscrape = pytest.importorskip("numpydoc.docscrape")

MODULES = ["ehalab", "ehalab.model.scenario", "ehalab.sim.simulate", "ehalab.analysis.summary",
           "ehalab.analysis.metrics", "ehalab.sim.controllers", "ehalab.analysis.linearize",
           "ehalab.sim.runplot", "ehalab.sim.runfile", "ehalab.model.columns", "ehalab.example",
           "ehalab.model.units", "ehalab.fmi.export", "ehalab.studies", "ehalab.paper.plots",
           "ehalab.paper.report", "ehalab.paper.reproduce", "ehalab.paper.claims",
           "ehalab.reference.refmodel", "ehalab.cli", "ehalab.model.circuit",
           "ehalab.analysis.summary", "ehalab.studio", "ehalab.sim.result", "ehalab.sim.control",
           "ehalab.sim.plant", "ehalab.sim.fmu_plant", "ehalab.sim.loop", "ehalab.model.drawing",
           "ehalab.model.symbols", "ehalab.studio.display"]


def _public():
    seen = set()
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", []):
            obj = getattr(mod, attr, None)
            if obj is None or id(obj) in seen or not callable(obj):
                continue
            if not getattr(obj, "__module__", "").startswith("ehalab"):
                continue
            seen.add(id(obj))
            yield f"{name}.{attr}", obj
            if inspect.isclass(obj):
                for mname, meth in vars(obj).items():
                    if mname.startswith("_") or not inspect.isfunction(meth):
                        continue
                    yield f"{name}.{attr}.{mname}", meth


def _documented(doc) -> set[str]:
    names = set()
    for section in ("Parameters", "Other Parameters", "Attributes"):
        for p in doc[section]:
            for n in p.name.split(","):
                names.add(n.strip().lstrip("*"))
    return names


def _missing(qual, obj) -> list[str]:
    if inspect.isclass(obj):
        if getattr(obj, "_is_protocol", False):
            return []
        try:
            sig = inspect.signature(obj)
        except (TypeError, ValueError):
            return []
        doc = [docscrape.ClassDoc(c, config={"show_class_members": False})
               for c in obj.__mro__ if c.__module__.startswith("ehalab")]
    else:
        sig = inspect.signature(obj)
        doc = docscrape.FunctionDoc(obj)
    params = [p for p in sig.parameters if p not in ("self", "cls")]
    if not params:
        return []
    have = set().union(*map(_documented, doc)) if isinstance(doc, list) else _documented(doc)
    return [p for p in params if p not in have]


def test_every_public_function_documents_its_parameters():
    problems = {q: m for q, obj in _public() if (m := _missing(q, obj))}
    assert not problems, "undocumented parameters:\n" + "\n".join(
        f"  {q}: {', '.join(m)}" for q, m in sorted(problems.items()))


def test_the_check_finds_a_missing_parameter():
    def f(a, b):
        """Do something.

        Parameters
        ----------
        a : int
            The first.
        """

    assert _missing("f", f) == ["b"]
