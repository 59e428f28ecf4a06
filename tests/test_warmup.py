"""The measures' kernels compiled ahead of need, beside the detection (rodvision.measures.warmup).

Each step runs in a fresh Python process with its own empty numba cache, as on a fresh install.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SAMPLE = REPO / "sample_images" / "alpha12_typical"

START_AND_LEAVE = """
from rodvision.measures.warmup import compiling_in_background, kernels_cached
cached = kernels_cached()
with compiling_in_background() as child:
    started = child is not None
print(cached, started, started and child.poll() is not None)
"""

MEASURE_COUNTING_COMPILES = """
import json, sys
import numba.core.event as event
import pandas as pd

compiled = []
class Compiles(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__module__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Compiles())

from rodvision.measures import measure_pile
measure_pile(pd.read_csv(sys.argv[1]), box_width_d=float(sys.argv[2]), with_curves=False)
print(len([module for module in compiled if module.startswith(("rodvision", "rodsim"))]))
"""


def _python(cache_dir, *argv):
    """stdout of ``python argv`` with numba's cache in ``cache_dir``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    return subprocess.run([sys.executable, *argv], env=env, capture_output=True, text=True, check=True).stdout.split()


def test_the_warm_up_starts_on_an_empty_cache_and_leaves_it_holding_what_a_pile_measure_compiles(tmp_path):
    cache_dir = tmp_path / "numba_cache"
    # nothing cached: a child is started, and stopped when the block ends
    assert _python(cache_dir, "-c", START_AND_LEAVE) == ["False", "True", "True"]

    _python(cache_dir, "-m", "rodvision.measures.warmup")
    # a real pile's rods (not the warm-up's random ones), measured as analyze measures a photo's
    box_width_d = json.loads(SAMPLE.with_suffix(".render.json").read_text())["box_width_d"]
    assert _python(cache_dir, "-c", MEASURE_COUNTING_COMPILES, str(SAMPLE.with_suffix(".truth.csv")), str(box_width_d)) == ["0"]
    # and then nothing is started
    assert _python(cache_dir, "-c", START_AND_LEAVE) == ["True", "False", "False"]


def test_where_no_process_can_be_started_the_block_runs_without_one(monkeypatch):
    from rodvision.measures import warmup

    def refused(*args, **kwargs):
        raise OSError("no processes left")

    monkeypatch.setattr(warmup, "kernels_cached", lambda: False)
    monkeypatch.setattr(warmup.subprocess, "Popen", refused)
    ran = []
    with warmup.compiling_in_background() as child:
        ran.append(child)
    assert ran == [None]
