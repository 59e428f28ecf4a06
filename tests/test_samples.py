"""The bundled sample photos are what ``sample_images/make_samples.py`` makes today.

A change to the simulator or the renderer that alters them fails here: regenerate them with
``python sample_images/make_samples.py`` and say so in the commit.
"""

import importlib.util
import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from rodsim.render import write_photo
from rodsim.rodtable import PILE_COLUMNS

SAMPLES_DIR = Path(__file__).resolve().parent.parent / "sample_images"


def _make_samples():
    spec = importlib.util.spec_from_file_location("make_samples", SAMPLES_DIR / "make_samples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def made():
    """The script's module and the piles it builds."""
    make_samples = _make_samples()
    return make_samples, make_samples.build_piles(sorted(make_samples.PILES))


def test_every_sample_truth_is_the_pile_the_script_builds(made):
    make_samples, piles = made
    for name, pile_name, _, _ in make_samples.SAMPLES:
        truth = pd.read_csv(SAMPLES_DIR / f"{name}.truth.csv")
        built = piles[pile_name].table
        assert len(truth) == len(built), name
        # a truth table gives angle_deg as seen (camera rotation included), the pile's in angle_pile_deg
        truth = truth.assign(angle_deg=truth["angle_pile_deg"])
        for column in PILE_COLUMNS:
            # the CSV holds 10 significant digits
            np.testing.assert_allclose(truth[column], built[column], rtol=1e-9, atol=1e-8, err_msg=f"{name}: {column}")


@pytest.mark.parametrize("name", [sample[0] for sample in _make_samples().SAMPLES])
def test_every_sample_photo_is_rendered_pixel_for_pixel(made, name, tmp_path):
    # noise, blur and the turned camera are seeded in the script: every photo comes back exactly
    make_samples, piles = made
    sample = next(s for s in make_samples.SAMPLES if s[0] == name)
    photo = make_samples.render_sample(sample, piles)
    committed = cv2.imread(str(SAMPLES_DIR / f"{name}.png"), cv2.IMREAD_UNCHANGED)
    assert committed.dtype == photo.image.dtype and committed.shape == photo.image.shape
    assert np.array_equal(committed, photo.image)
    # the truth's pixel columns and the imaging parameters written beside it are today's too
    paths = write_photo(photo, tmp_path / f"{name}.png")
    assert json.loads(paths["meta"].read_text()) == json.loads((SAMPLES_DIR / f"{name}.render.json").read_text())
    pd.testing.assert_frame_equal(pd.read_csv(paths["truth"]), pd.read_csv(SAMPLES_DIR / f"{name}.truth.csv"))


def test_the_samples_stay_small():
    make_samples = _make_samples()
    total = sum(path.stat().st_size for path in SAMPLES_DIR.iterdir() if path.is_file())
    assert total <= make_samples.MAX_TOTAL_BYTES
