"""Regenerate the bundled sample photos, bit for bit (every pile and every photo has a fixed seed).

Run from the repository root: ``python sample_images/make_samples.py``. For each sample it writes,
beside this script, ``NAME.png`` (the photo), ``NAME.truth.csv`` (its rod table with pixel
columns) and ``NAME.render.json`` (the imaging parameters, with the pile's parameters under
``pile``), then prints the sizes; the whole folder must stay under 5 MB.

The piles come from the simulator, ``rodsim.pile.build_pile``:

- ``alpha12``: like the paper's experiment (Stokely, Diacou & Franklin 2003): 2000 rods of
  aspect ratio 12 in a cell 28 rod lengths wide (their 53 cm cell of 19 mm rods);
- ``alpha40``: a larger aspect ratio in a cell of the same width in D.

The ``alpha12`` photos run from clean to hard with the named conditions of
``rodsim.render.CONDITIONS`` (the ones the detector's accuracy benchmark uses); the ``alpha40``
photo is "typical" seen through a camera turned by 1.5 degrees, with 20 % vignetting. All are at
5 pixels per D so that the files stay small (noise is what costs: about 1 MB per noisy photo).
"""

import argparse
from pathlib import Path

HERE = Path(__file__).resolve().parent
PX_PER_D = 5.0
MAX_TOTAL_BYTES = 5_000_000

PILES = {
    "alpha12": {"alpha": 12, "seed": 1, "width_d": 28 * 12, "n_rods": 2000},
    "alpha40": {"alpha": 40, "seed": 2, "width_d": 28 * 12, "n_rods": 200},
}
"""Arguments of rodsim.pile.build_pile for each pile."""

SAMPLES = (
    # (name, pile, condition, further render_photo arguments)
    ("alpha12_clean", "alpha12", "clean", {"seed": 10}),
    ("alpha12_typical", "alpha12", "typical", {"seed": 11}),
    ("alpha12_hard", "alpha12", "hard", {"seed": 12}),
    ("alpha40_typical_turned", "alpha40", "typical", {"seed": 13, "rotation_deg": 1.5, "vignetting": 0.2}),
)


def build_piles(names):
    """Build the named piles with the simulator; return {name: pile} (``pile.table`` is the rod table)."""
    from rodsim.pile import build_pile

    piles = {}
    for name in names:
        print(f"building pile {name}: build_pile({', '.join(f'{k}={v}' for k, v in PILES[name].items())}) ...",
              flush=True)
        options = dict(PILES[name])
        piles[name] = build_pile(options.pop("alpha"), options.pop("seed"), progress=True, **options)
    return piles


def render_sample(sample, piles):
    """The photo (``rodsim.render.Photo``) of one entry of :data:`SAMPLES`, from the built ``piles``."""
    from rodsim.render import CONDITIONS, render_photo

    _, pile_name, condition, options = sample
    box_width_d = float(PILES[pile_name]["width_d"])
    photo = render_photo(piles[pile_name].table, PX_PER_D, box_width_d=box_width_d,
                         **{**CONDITIONS[condition], **options})
    photo.meta.update(condition=condition, pile={"name": pile_name, **PILES[pile_name]})
    return photo


def main():
    from rodsim.render import write_photo

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE, help="folder to write into (default: beside this script)")
    args = parser.parse_args()

    piles = build_piles(sorted({pile for _, pile, _, _ in SAMPLES}))
    for sample in SAMPLES:
        name, _, condition, _ = sample
        photo = render_sample(sample, piles)
        paths = write_photo(photo, args.out / f"{name}.png")
        rows, cols = photo.image.shape
        print(f"{paths['image'].name}: {cols} x {rows} px, {len(photo.truth)} rods, {condition}, "
              f"{paths['image'].stat().st_size / 1e6:.2f} MB")
    total = sum(path.stat().st_size for path in args.out.iterdir() if path.is_file())
    print(f"total {total / 1e6:.2f} MB in {args.out} (limit {MAX_TOTAL_BYTES / 1e6:g} MB)")
    if total > MAX_TOTAL_BYTES:
        raise SystemExit("sample_images is over its size limit")


if __name__ == "__main__":
    main()
