"""The type stubs name every native function, class and method, each with a docstring."""

import ast
import inspect
import pathlib

import glint
from glint import _glint

STUB = pathlib.Path(__file__).resolve().parents[2] / "python" / "glint" / "_glint.pyi"


def stub_names():
    tree = ast.parse(STUB.read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            top.add(node.target.id)
        if isinstance(node, ast.ClassDef):
            names = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    names.add(item.name)
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    names.add(item.target.id)
            members[node.name] = names
    return top, members


def test_every_native_name_has_a_stub():
    top, members = stub_names()
    native = {n for n in dir(_glint) if not n.startswith("__")}
    assert native - top == set(), "native names without a stub"
    for cls in (_glint.Scene, _glint.Hits, _glint.Material):
        own = {n for n, v in vars(cls).items() if not n.startswith("__")}
        assert own - members[cls.__name__] == set(), f"{cls.__name__} members without a stub"


def test_every_public_name_is_documented():
    for name in glint.__all__:
        obj = getattr(glint, name)
        if callable(obj):
            assert inspect.getdoc(obj), f"glint.{name} has no docstring"
    for name, member in vars(glint.Scene).items():
        if not name.startswith("_") and callable(member):
            assert inspect.getdoc(member), f"glint.Scene.{name} has no docstring"
