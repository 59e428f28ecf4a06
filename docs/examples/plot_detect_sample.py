"""
Find the rods in a photo and check them against the truth
=========================================================

``rodvision.analyze.analyze_photo`` runs the whole photo path on one photo: load, find the cell
and the pile, calibrate the rod size, find the rods and measure the pile. The bundled sample
photos are rendered from simulated piles, so their truth tables sit beside them and the rods
found can be matched to the true ones.
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from rodvision.analyze import analyze_photo
from rodvision.detection import detection_scores, draw_overlay, load_photo

samples = Path.cwd().resolve().parents[1] / "sample_images"
photo_path = samples / "alpha12_typical.png"
truth = pd.read_csv(photo_path.with_name("alpha12_typical.truth.csv"))

analysis = analyze_photo(photo_path)
print(f"rods found: {len(analysis.rods)} (truth {len(truth)})")
print(f"calibrated D = {analysis.diameter_px:.2f} px, L = {analysis.length_px:.1f} px")
scores = detection_scores(analysis.rods, truth)
print(f"precision {scores['precision']:.3f}, recall {scores['recall']:.3f}, F1 {scores['f1']:.3f}")

# %%
# The overlay: each rod found is drawn tip to tip, coloured by its angle. A crop of the photo:

photo = load_photo(photo_path)
overlay = draw_overlay(photo.image, analysis.rods, analysis.region.cell)
rows, cols = slice(300, 600), slice(300, 700)
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
left.imshow(photo.image[rows, cols], cmap="gray")
left.set_title("photo")
right.imshow(overlay[rows, cols, ::-1])
right.set_title("rods found")
for ax in (left, right):
    ax.set_axis_off()

# %%
# The angles found against the true ones (the measures see the pile's angles):

fig, ax = plt.subplots(figsize=(6, 3.5))
bins = np.linspace(-90, 90, 37)
ax.hist(truth["angle_deg"], bins=bins, histtype="step", label="truth", linewidth=2)
ax.hist(analysis.rods["angle_seen_deg"], bins=bins, histtype="step", label="found")
ax.set_xlabel("angle (degrees)")
ax.set_ylabel("rods")
ax.legend()
fig.tight_layout()
