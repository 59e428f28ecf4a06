"""The one-way layering: rodvision may import rodsim, rodsim never imports rodvision."""

import ast
import subprocess
import sys
from pathlib import Path

import rodsim

RODSIM_DIR = Path(rodsim.__file__).resolve().parent

IMPORT_ALL_WITHOUT_RODVISION = """
import importlib, pkgutil, sys

class NoRodvision:
    def find_spec(self, name, path=None, target=None):
        if name == "rodvision" or name.startswith("rodvision."):
            raise ImportError(f"rodvision is not importable here ({name})")
        return None

sys.meta_path.insert(0, NoRodvision())
import rodsim
failed = []
names = ["rodsim"] + [info.name for info in pkgutil.walk_packages(rodsim.__path__, "rodsim.")]
for name in names:
    try:
        importlib.import_module(name)
    except Exception as exc:
        failed.append(f"{name}: {type(exc).__name__}: {exc}")
print(len(names))
print("\\n".join(failed))
"""


def test_every_rodsim_module_imports_without_rodvision():
    done = subprocess.run([sys.executable, "-c", IMPORT_ALL_WITHOUT_RODVISION], capture_output=True, text=True,
                          check=True, cwd=RODSIM_DIR.parent)
    count, *failed = done.stdout.strip().splitlines()
    assert int(count) >= 15  # every module was tried: the package, its modules and its commands
    assert failed == []


def imported_modules(source):
    """The module names of every import statement of a Python source."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_no_rodsim_source_imports_rodvision():
    sources = sorted(RODSIM_DIR.rglob("*.py"))
    assert len(sources) >= 15
    offending = [f"{path.relative_to(RODSIM_DIR)}: {module}" for path in sources
                 for module in imported_modules(path.read_text(encoding="utf-8"))
                 if module == "rodvision" or module.startswith("rodvision.")]
    assert offending == []


def test_the_import_scan_sees_imports_inside_functions():
    source = "def f():\n    from rodvision.measures import measure_pile\n    import rodvision.report as r\n"
    assert list(imported_modules(source)) == ["rodvision.measures", "rodvision.report"]
