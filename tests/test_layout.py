"""The layout and the docs stay true: links resolve inside the repository, the files
and functions the docs name exist, imports point app -> physics -> mocap, and every
module imports on its own (no import cycles)."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LAYERS = {"mocap": set(), "physics": {"mocap"}, "app": {"physics", "mocap"}}


def _slug(heading: str) -> str:
    """The anchor a code host (GitHub) gives a heading."""
    s = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return s.replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", md.read_text(), flags=re.S)
    return {_slug(m) for m in re.findall(r"^#{1,6} (.+)$", text, flags=re.M)}


def _links(md: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", md.read_text(), flags=re.S)
    return re.findall(r"\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("md", DOCS, ids=lambda p: p.name)
def test_links_resolve_inside_the_repository(md):
    assert md.exists()
    for link in _links(md):
        if re.match(r"[a-z]+://", link) or link.startswith("mailto:"):
            continue
        path, _, anchor = link.partition("#")
        target = (md.parent / path).resolve() if path else md
        assert target.is_relative_to(ROOT), f"{md.name}: {link} leaves the repository"
        assert target.exists(), f"{md.name}: {link} does not exist"
        if anchor and target.suffix == ".md":
            assert anchor in _anchors(target), f"{md.name}: {link}: no such heading"


def _defined(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    return names


@pytest.mark.parametrize("md", DOCS, ids=lambda p: p.name)
def test_files_and_functions_the_docs_name_exist(md):
    text = md.read_text()
    named = 0
    for path in set(re.findall(r"`((?:mocap|app|physics|configs|tests|assets)/[\w/.\-*]+)`",
                               text)):
        if "*" not in path:
            assert (ROOT / path).exists(), f"{md.name} names {path}, which does not exist"
    for path, inner in re.findall(r"`((?:mocap|app|physics)/[\w/]+\.py)` \(([^)]*)\)", text):
        defined = _defined(ROOT / path)
        for name in re.findall(r"`(\w+)`", inner):
            named += 1
            assert name in defined, f"{md.name}: {path} defines no {name}"
    if md.name == "design.md":
        assert named >= 30  # the paper's steps, each with its functions


def _imports(path: Path) -> set[str]:
    tops = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            tops |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            tops.add(node.module.split(".")[0])
    return tops


def test_imports_point_app_physics_mocap():
    checked = 0
    for layer, allowed in LAYERS.items():
        for path in (ROOT / layer).rglob("*.py"):
            upward = (_imports(path) & set(LAYERS)) - allowed - {layer}
            assert not upward, f"{path.relative_to(ROOT)} imports {sorted(upward)}"
            checked += 1
    assert checked > 60


def test_every_package_says_what_it_owns():
    for init in [*(ROOT / "mocap").rglob("__init__.py"), *(ROOT / "app").rglob("__init__.py"),
                 ROOT / "physics" / "__init__.py"]:
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and len(doc) > 40, f"{init.relative_to(ROOT)} has no docstring"


def test_every_module_imports_on_its_own():
    """Each module imported first, in a clean slate: an import cycle shows as an
    ImportError for whichever module happens to start it."""
    modules = sorted(
        ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for layer in LAYERS for p in (ROOT / layer).rglob("*.py") if p.name != "__main__.py")
    script = (
        "import importlib, sys\n"
        "failed = []\n"
        f"for m in {modules!r}:\n"
        "    for k in [k for k in sys.modules if k.split('.')[0] in ('mocap', 'physics', 'app')]:\n"
        "        del sys.modules[k]\n"
        "    try:\n"
        "        importlib.import_module(m)\n"
        "    except Exception as e:\n"
        "        failed.append(f'{m}: {e!r}')\n"
        "print('\\n'.join(failed))\n"
        "sys.exit(1 if failed else 0)\n")
    r = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
