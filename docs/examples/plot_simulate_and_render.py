"""
Build a pile and photograph it
==============================

``rodsim.pile.build_pile`` pours and settles a Monte-Carlo pile; ``rodsim.render.render_photo``
draws the backlit photo of it, with the exact truth table in the photo's pixels.
"""

import matplotlib.pyplot as plt

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo

pile = build_pile(8, seed=3, n_rods=150)
print(pile.meta["n_rods"], "rods,", f"box {pile.meta['box_width']:.0f} D wide")
photo = render_photo(pile.table, px_per_d=5, box_width_d=pile.meta["box_width"], seed=1, **CONDITIONS["typical"])

fig, ax = plt.subplots(figsize=(8, 4))
ax.imshow(photo.image, cmap="gray")
ax.set_axis_off()
fig.tight_layout()
