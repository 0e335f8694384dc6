"""The shape of the verification package: data flows one way (no import circle), no stage
names a model, the C test programs come from templates shipped as package data."""
from __future__ import annotations

import ast
import re
import tomllib
from importlib import resources
from pathlib import Path

from dynogen import registry
from dynogen.verify import ctext

ROOT = Path(__file__).resolve().parents[1]
VERIFY = ROOT / "python" / "dynogen" / "verify"
#: processor in the loop: another stage with its own owner
OUTSIDE = {"pil"}
#: test helpers may pick models (the default one)
TEST_HELPERS = {"testing"}


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The verify modules `path` imports, at module level or inside functions."""
    deps = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                names = [node.module.split(".")[0]] if node.module else [a.name for a in node.names]
            elif node.level == 0 and (node.module or "").startswith("dynogen.verify"):
                parts = node.module.split(".")
                names = [parts[2]] if len(parts) > 2 else [a.name for a in node.names]
            else:
                names = []
            deps |= {n for n in names if n in modules}
    return deps - {path.stem}


def test_no_import_circle_in_the_verification_package():
    modules = {p.stem for p in VERIFY.glob("*.py")} - {"__init__"}
    graph = {m: _imports(VERIFY / f"{m}.py", modules) for m in modules}
    done: set[str] = set()

    def visit(node, stack):
        assert node not in stack, "import circle: " + " -> ".join(stack + [node])
        if node in done:
            return
        for dep in sorted(graph[node]):
            visit(dep, stack + [node])
        done.add(node)

    for m in sorted(graph):
        visit(m, [])
    # the old circle backtoback -> cbuild -> coverage -> backtoback is gone for good
    assert "coverage" not in graph["cbuild"] and "backtoback" not in graph["coverage"]


def test_no_stage_names_a_model():
    """No string of a verification stage is a model's name or holds its C prefix, and no
    stage imports a model's own module (docstrings may mention them); no template holds
    a prefix either. (The speed-controller vector generator runs the bench plant
    to close its loops: a plant, not a model the stage verifies.)"""
    names = {m.name for m in registry.models()}
    prefixes = {m.c_prefix for m in registry.models()}
    own = {mod.__name__ for m in registry.models() for mod in m.traced_modules
           if mod.__name__.startswith("dynogen.controller.")}
    own -= {"dynogen.controller.input_guard", "dynogen.controller.adhesion_limit"}  # shared
    files = [p for p in VERIFY.glob("*.py") if p.stem not in OUTSIDE | TEST_HELPERS]
    files += [ROOT / "python" / "dynogen" / "commands" / "verify.py", ROOT / "codegen" / "harness.py",
              ROOT / "codegen" / "reference.py", ROOT / "codegen" / "compilers.py"]
    for path in files:
        strings, imports = _strings_and_imports(path)
        for text in strings:
            assert text not in names, (path.name, text)
            for w in prefixes:
                assert not re.search(rf"(?<!\w){re.escape(w)}(?!\w)", text), (path.name, w, text)
        for module in imports:
            assert module not in own, (path.name, module)
    for path in list((VERIFY / "templates").glob("*.j2")) + list((ROOT / "codegen" / "cffi_templates").glob("*.j2")):
        text = path.read_text()
        for w in prefixes:
            assert not re.search(rf"(?<!\w){re.escape(w)}(?!\w)", text), (path.name, w)


def _strings_and_imports(path: Path) -> tuple[list[str], list[str]]:
    """(string constants but docstrings, absolute names of the imported modules) of a
    Python file of the dynogen package."""
    tree = ast.parse(path.read_text())
    package = "dynogen.codegen" if path.parent.name == "codegen" else \
        "dynogen." + path.parent.name
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    strings, imports = [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            strings.append(node.value)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parent + ([node.module] if node.module else []))
            imports += [base] + [f"{base}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            imports += [a.name for a in node.names]
    return strings, imports


def test_c_programs_come_from_packaged_templates():
    root = resources.files("dynogen.verify").joinpath("templates")
    for name in ctext.TEMPLATES:
        assert root.joinpath(name).is_file(), name
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "templates/*.j2" in data["package-data"]["dynogen.verify"]
    assert "cffi_templates/*.j2" in data["package-data"]["dynogen.codegen"]
    # no C program inside the Python sources of the stage
    for path in VERIFY.glob("*.py"):
        for text in _strings_and_imports(path)[0]:
            assert "int main(" not in text and "#include <" not in text, path.name
            assert not re.search(r"^\s*(?:static )?(?:void|uint32_t|float\w*|double) \w+\(", text,
                                 re.M), (path.name, text[:200])
