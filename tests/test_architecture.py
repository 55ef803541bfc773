"""The layout's rules (#47), read from the source with ``ast``: the library's packages import only
downward, the entry points are leaves over the library, no library function runs past 80 lines, and the
README's layout table names every package of the tree."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "omnimimic_jax"
# Bottom to top: a package may import its own modules and those of the packages before it.
LAYERS = ("core", "motion", "labels", "env", "learn", "policy", "evaluation", "experiment", "tracking")
MAX_FUNCTION_LINES = 80
# What an entry point may import from experiments/: the shared options and the named configs.
SHARED_SCRIPT_MODULES = {"cli", "configs"}


def _imported_modules(path: Path) -> list[tuple[int, str]]:
    """``(line, dotted module)`` of every import in ``path``, function-level ones included; ``from a
    import b`` gives ``a.b`` (b may be a module)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out += [(node.lineno, f"{node.module}.{alias.name}") for alias in node.names]
    return out


def _package_of(path: Path) -> str:
    return path.relative_to(LIBRARY).parts[0].removesuffix(".py")


def test_every_library_package_has_a_layer():
    packages = {p.name for p in LIBRARY.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    loose = {p.stem for p in LIBRARY.glob("*.py")} - {"__init__"}
    assert packages == set(LAYERS) and not loose, (packages ^ set(LAYERS), loose)


def test_library_packages_import_only_downward():
    upward = []
    for path in LIBRARY.rglob("*.py"):
        if path.parent == LIBRARY:
            continue
        own = LAYERS.index(_package_of(path))
        for line, module in _imported_modules(path):
            parts = module.split(".")
            if parts[0] in ("experiments", "benchmarks", "tests"):
                upward.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
            elif parts[0] == "omnimimic_jax" and len(parts) > 1 and parts[1] in LAYERS:
                if LAYERS.index(parts[1]) > own:
                    upward.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert not upward, "\n".join(upward)


def test_entry_points_import_no_other_entry_point():
    crossing = []
    for folder in ("experiments", "benchmarks"):
        for path in (ROOT / folder).glob("*.py"):
            for line, module in _imported_modules(path):
                parts = module.split(".")
                if parts[0] == "experiments" and len(parts) > 1 and parts[1] not in SHARED_SCRIPT_MODULES:
                    crossing.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert not crossing, "\n".join(crossing)


def test_no_library_function_is_longer_than_80_lines():
    long = []
    for path in LIBRARY.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {lines} lines")
    assert not long, "\n".join(long)


def test_readme_layout_table_matches_the_tree():
    readme = (ROOT / "README.md").read_text()
    table = readme[readme.index("## Layout") :].split("\n## ")[0]
    listed = re.findall(r"^\| `([^`]+)`", table, flags=re.MULTILINE)
    missing = [p for p in listed if not (ROOT / p).exists()]
    assert not missing, f"the README's layout table names paths that do not exist: {missing}"
    listed_packages = {p.split("/")[1] for p in listed if p.startswith("omnimimic_jax/")}
    assert listed_packages == set(LAYERS), listed_packages ^ set(LAYERS)
    # ... in the order of the layers, as the table's first line says
    order = [p.split("/")[1] for p in listed if p.startswith("omnimimic_jax/")]
    assert order == list(LAYERS)
    for folder in ("experiments", "benchmarks", "notebooks", "tests", "motion_bank", "artifacts"):
        assert f"| `{folder}/` |" in table, folder
