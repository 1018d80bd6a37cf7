"""The stubs (nullspace/_native.pyi) name exactly the module's public members, each class's
public attributes, and every one has a docstring."""

import ast
import inspect
from pathlib import Path

import nullspace
from nullspace import _native

STUB = Path(nullspace.__file__).with_name("_native.pyi")


def stub_members():
    """Each stub class's public members (None for a function)."""
    out = {}
    for node in ast.parse(STUB.read_text()).body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for n in node.body:
                if isinstance(n, ast.FunctionDef) and not n.name.startswith("_"):
                    members.add(n.name)
                elif isinstance(n, ast.AnnAssign):
                    members.add(n.target.id)
            out[node.name] = members
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = None
    return out


def public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def test_stubs_name_the_module_members():
    stubs = stub_members()
    assert set(stubs) == public(_native)
    assert set(nullspace.__all__) == public(_native)
    for name, members in stubs.items():
        obj = getattr(_native, name)
        if members is None:
            continue
        if issubclass(obj, BaseException):
            # Exceptions: their own attributes (`RunError.run` is set on raised ones).
            assert members <= {"run"}, (name, members)
            continue
        assert members == public(obj), (name, members ^ public(obj))


def test_every_public_item_has_a_docstring():
    for name in public(_native):
        obj = getattr(_native, name)
        assert inspect.getdoc(obj), name
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for member in public(obj):
                assert inspect.getdoc(getattr(obj, member)), f"{name}.{member}"
