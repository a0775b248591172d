"""The checked-in type stubs describe the extension module (a small stubtest)."""

from __future__ import annotations

import ast
import inspect
import sys
from pathlib import Path

import clutch_env
from clutch_env import _native

STUB = Path(clutch_env.__file__).with_name("_native.pyi")


def _stub_tree():
    tree = ast.parse(STUB.read_text())
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    return functions, classes


def _stub_constants() -> set[str]:
    """The module constants the stub declares (``NAME: type``)."""
    tree = ast.parse(STUB.read_text())
    return {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}


def _params(fn: ast.FunctionDef) -> list[str]:
    names = [a.arg for a in fn.args.args]
    return [n for n in names if n != "self"]


def _runtime_params(obj) -> list[str]:
    return [p for p in inspect.signature(obj).parameters if p != "self"]


def test_stub_lists_every_public_name():
    functions, classes = _stub_tree()
    public = {n for n in dir(_native) if not n.startswith("_")}
    constants = _stub_constants()
    assert public == (set(functions) | set(classes) | constants) - {"__version__"}
    assert "__version__" in constants and hasattr(_native, "__version__")
    assert (STUB.parent / "py.typed").exists()


def test_stub_signatures_match():
    functions, classes = _stub_tree()
    for name, fn in functions.items():
        assert _params(fn) == _runtime_params(getattr(_native, name)), name
    for cname in ("VecEnv", "Policy"):
        cls = getattr(_native, cname)
        methods = {n.name: n for n in classes[cname].body if isinstance(n, ast.FunctionDef)}
        runtime = {n for n in dir(cls) if not n.startswith("_")}
        assert runtime == set(methods) - {"__init__"}, cname
        for mname, fn in methods.items():
            if mname == "__init__":
                if sys.version_info >= (3, 10):  # abi3 classes have no text signature before
                    assert _params(fn) == _runtime_params(cls), cname
            elif not any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list):
                assert _params(fn) == _runtime_params(getattr(cls, mname)), f"{cname}.{mname}"
    for cname in [c for c in classes if c.endswith("Error")]:
        assert issubclass(getattr(_native, cname), _native.ClutchEnvError)
