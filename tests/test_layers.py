"""The one-way layering: rodvision may import rodsim, rodsim never imports rodvision; the detection
stages import one another one way."""

import ast
import graphlib
import subprocess
import sys
from pathlib import Path

import rodsim
import rodvision.detection

RODSIM_DIR = Path(rodsim.__file__).resolve().parent
DETECTION_DIR = Path(rodvision.detection.__file__).resolve().parent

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


def detection_modules_imported(source):
    """The modules of ``rodvision.detection`` that a Python source imports, anywhere in it."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module == "rodvision.detection":
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rodvision.detection."):
            yield node.module.split(".")[2]
        elif isinstance(node, ast.Import):
            yield from (alias.name.split(".")[2] for alias in node.names if alias.name.startswith("rodvision.detection."))


def test_the_detection_stages_import_one_another_without_a_cycle():
    sources = {path.stem: path.read_text(encoding="utf-8") for path in DETECTION_DIR.glob("*.py") if path.stem != "__init__"}
    assert len(sources) >= 15
    graph = {name: set(detection_modules_imported(source)) & set(sources) for name, source in sources.items()}
    assert "calibrate" in graph["detect"] and "look" in graph["calibrate"]  # the scan sees them
    list(graphlib.TopologicalSorter(graph).static_order())  # raises CycleError on a cycle


def test_the_detection_scan_sees_every_form_of_import():
    source = ("from rodvision.detection import ridges, segments\nimport rodvision.detection.look\n"
              "def f():\n    from rodvision.detection.calibrate import estimate_rod_size_px\n")
    assert sorted(detection_modules_imported(source)) == ["calibrate", "look", "ridges", "segments"]
