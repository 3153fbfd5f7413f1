"""The type stubs name what the extension has: every public name of ``ballbot._ballbot`` and
``ballbot.model`` is in its ``.pyi``, with the same parameters for the functions."""

import ast
import inspect
from pathlib import Path

import pytest

import ballbot
from ballbot import _ballbot, model

PACKAGE = Path(ballbot.__file__).resolve().parent


def stubbed(file: str) -> dict[str, ast.AST]:
    tree = ast.parse((PACKAGE / file).read_text())
    names = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names[node.target.id] = node
    return names


def parameters(node: ast.FunctionDef) -> list[str]:
    a = node.args
    return [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs if p.arg != "self"]


@pytest.mark.parametrize(
    "module, file, public",
    [
        (_ballbot, "_ballbot.pyi", [n for n in dir(_ballbot) if not n.startswith("_")]),
        (model, "model.pyi", model.__all__),
    ],
)
def test_every_public_name_is_stubbed_with_its_parameters(module, file, public):
    stubs = stubbed(file)
    assert sorted(set(public) - set(stubs)) == []
    for name in public:
        item = getattr(module, name)
        if callable(item) and not isinstance(item, type):
            signature = inspect.signature(item)
            assert list(signature.parameters) == parameters(stubs[name]), name


def test_the_input_stub_has_every_attribute():
    stub = stubbed("_ballbot.pyi")["Input"]
    declared = {n.name for n in stub.body if isinstance(n, ast.FunctionDef)}
    attributes = {n for n in dir(ballbot.Input()) if not n.startswith("_")}
    assert attributes <= declared, attributes - declared
