"""The type stubs describe the module: every name they declare exists, and every public name is declared."""

import ast
import pathlib

import hype

STUB = pathlib.Path(hype.__file__).with_name("__init__.pyi")


def declared():
    tree = ast.parse(STUB.read_text())
    out, own = {}, {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for base in node.bases:
                if isinstance(base, ast.Name):
                    members |= own.get(base.id, set())
            for item in node.body:
                if isinstance(item, ast.AnnAssign):
                    members.add(item.target.id)
                elif isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                    members.add(item.name)
            own[node.name] = members
            if not node.name.startswith("_"):
                out[node.name] = members
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = None
    return out


def test_every_declared_name_exists():
    for name, members in declared().items():
        assert hasattr(hype, name), name
        for m in members or ():
            assert hasattr(getattr(hype, name), m), f"{name}.{m}"


def test_every_public_name_is_declared():
    names = set(declared()) | {"default_models_dir", "bundled_scenes_dir", "ParseError"}
    assert set(hype.__all__) <= names, set(hype.__all__) - names
    for cls in ("Planner", "PlannerConfig", "Scene", "Case", "PlanResult"):
        public = {m for m in dir(getattr(hype, cls)) if not m.startswith("_")}
        assert public <= declared()[cls], (cls, public - declared()[cls])


def test_everything_has_a_docstring():
    for name in hype.__all__:
        obj = getattr(hype, name)
        if callable(obj):
            assert obj.__doc__, name
