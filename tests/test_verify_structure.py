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
    """Neither a model's name, nor its C prefix, nor its Python module appears in a string
    or an import of a verification stage (docstrings may mention them), nor in a template."""
    words = set()
    for m in registry.models():
        words |= {m.name, m.c_prefix} | {mod.__name__.rsplit(".", 1)[-1] for mod in m.traced_modules
                                         if mod.__name__.startswith("dynogen.controller.")}
    words -= {"input_guard", "adhesion_limit", "elementary"}   # shared by the speed controllers
    files = [p for p in VERIFY.glob("*.py") if p.stem not in OUTSIDE | TEST_HELPERS]
    files += [ROOT / "python" / "dynogen" / "commands" / "verify.py", ROOT / "codegen" / "harness.py",
              ROOT / "codegen" / "reference.py", ROOT / "codegen" / "compilers.py"]
    for path in files:
        for text in _strings_and_imports(path):
            for w in sorted(words):
                assert not re.search(rf"(?<![\w-]){re.escape(w)}(?![\w-])", text), (path.name, w, text)
    for path in (VERIFY / "templates").glob("*.j2"):
        for w in sorted(words):
            assert not re.search(rf"(?<![\w-]){re.escape(w)}(?![\w-])", path.read_text()), (path.name, w)
    for path in (ROOT / "codegen" / "cffi_templates").glob("*.j2"):
        assert "dynogen_ctrl" not in path.read_text()


def _strings_and_imports(path: Path) -> list[str]:
    """String constants (but docstrings) and imported names of a Python file."""
    tree = ast.parse(path.read_text())
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            out.append(node.value)
        elif isinstance(node, ast.ImportFrom):
            out.append((node.module or "") + " " + " ".join(a.name for a in node.names))
        elif isinstance(node, ast.Import):
            out.append(" ".join(a.name for a in node.names))
    return out


def test_c_programs_come_from_packaged_templates():
    root = resources.files("dynogen.verify").joinpath("templates")
    for name in ctext.TEMPLATES:
        assert root.joinpath(name).is_file(), name
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "templates/*.j2" in data["package-data"]["dynogen.verify"]
    assert "cffi_templates/*.j2" in data["package-data"]["dynogen.codegen"]
    # no C program inside the Python sources of the stage
    for path in VERIFY.glob("*.py"):
        for text in _strings_and_imports(path):
            assert "int main(" not in text and "#include <" not in text, path.name
            assert not re.search(r"^\s*(?:static )?(?:void|uint32_t|float\w*|double) \w+\(", text,
                                 re.M), (path.name, text[:200])
