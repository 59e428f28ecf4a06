"""
The paper's measures of one pile
================================

``rodvision.measures.measure_pile`` computes every measure of Stokely, Diacou & Franklin (2003)
from a rod table. Here, the true table of a bundled sample photo (2000 rods of aspect ratio 12).
"""

from pathlib import Path

import matplotlib.pyplot as plt

from rodsim.rodtable import read_rod_table
from rodvision.measures import measure_pile

samples = Path.cwd().resolve().parents[1] / "sample_images"
table = read_rod_table(samples / "alpha12_clean.truth.csv")
measures = measure_pile(table, box_width_d=336.0, n_bootstrap=20)
scalars = measures.scalars
for name in ("n_rods", "Q", "Q_inf", "packing_fraction", "contact_number", "number_density_L2", "void_exponent"):
    print(f"{name}: {scalars[name]:.3f}" if isinstance(scalars[name], float) else f"{name}: {scalars[name]}")

# %%
# The order against height, Q_h(h), and the orientational correlation Q~(r):

curves = measures.curves
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.5))
q_h = curves["order_vs_height"]
left.plot(q_h["h_L"], q_h["Q_h"], marker="o", markersize=3)
left.set_xlabel("h / L")
left.set_ylabel("Q_h")
q_r = curves["orientational_correlation"]
right.plot(q_r["r_L"], q_r["Q_tilde"], label="pile")
right.plot(q_r["r_L"], q_r["Q_tilde_analytic"], label="all allowed angles equally likely")
right.axhline(scalars["Q_inf"], linestyle="--", color="grey", label="Q~_inf")
right.set_xlabel("r / L")
right.set_ylabel("Q~(r)")
right.legend()
fig.tight_layout()
