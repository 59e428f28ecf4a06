"""``rodsim render``: a synthetic backlit photo of a rod table, with its ground truth."""

import argparse

from rodsim.cli_common import add_progress_option

CONDITION_NAMES = ("clean", "typical", "hard")
"""The keys of rodsim.render.CONDITIONS (not imported here, so that --help stays quick)."""

LOOK_CHOICES = ("random", "line", "body", "silhouette", "front_lit")
"""``--look``: any class of rodsim.looks.LOOK_CLASSES, or random (the class drawn from the seed)."""

DESCRIPTION = """\
Render the photo that the backlit experiment would take of a rod table: bright background,
each rod dark with a thin bright line along its axis, the cell's walls and floor as dark
bands. With --out STEM.png it writes three files:

  STEM.png          the photo (8 or 16 bit; JPEG artefacts, if asked for, are in the pixels)
  STEM.truth.csv    the rod table with pixel columns x_px, y_px, length_px, diameter_px in the
                    coordinates of the photo (angle_deg as seen; angle_pile_deg as in the pile)
  STEM.render.json  every imaging parameter

The cell (box width) and the rod shape come from the JSON beside the table (pile.csv ->
pile.json, as `rodsim pile` writes it) unless --box-width-d / --shape are given; without
either, the cell is the extent of the rods.

--look random --look-seed N draws the photo's whole look instead (see rodsim.looks): transparent
rods with a bright axial line, dark bodies, opaque silhouettes or front-lit rods, any background,
blur, noise, JPEG, gradient, dust and scratches, camera rotation, and the walls and floor in the
frame, partly in it or not at all (a window inside the pile; the truth then holds the rods whose
centre is in the window, in its pixel coordinates). --look CLASS draws a look of that class.
The drawn look is recorded under "look" in STEM.render.json. The imaging flags and --condition
do not apply to a drawn look.

--condition starts from a named set of imaging settings; any flag given overrides it:
  clean    no blur, no noise, even light (the defaults)
  typical  --photon-noise 0.03 --blur-d 0.3 --gradient 0.3 --jpeg-quality 85
  hard     --photon-noise 0.04 --blur-d 0.3 --gradient 0.5 --jpeg-quality 75 --line-contrast 0.4
"""

EPILOG = """\
examples:
  rodsim render pile.csv --px-per-d 5 --out photo.png
  rodsim render pile.csv --condition typical --rotation-deg 1.5 --seed 2 --out typical.png
  rodsim render pile.csv --look random --look-seed 7 --out look7.png
"""

IMAGING_FLAGS = (
    # (flag, type, metavar, help); each is a keyword argument of rodsim.render.render_photo
    ("--blur-d", float, "D", "optical blur: full width at half maximum of the Gaussian PSF, in D (default 0)"),
    ("--photon-noise", float, "F", "shot noise std at the background level, as a fraction of it (0.03 = 3 %%)"),
    ("--read-noise", float, "F", "brightness-independent noise std, as a fraction of the background level"),
    ("--gradient", float, "F", "illumination falls by this fraction across the image (0 to <1)"),
    ("--gradient-angle-deg", float, "DEG", "direction the light falls off, counter-clockwise from +x (default 0)"),
    ("--vignetting", float, "F", "illumination falls by this fraction from centre to corners (0 to <1)"),
    ("--line-contrast", float, "F", "brightness of the axial line, fraction of background - rim (default 0.85)"),
    ("--rim-contrast", float, "F", "darkness of the rims: 1 - rim / background (default 0.9)"),
    ("--rotation-deg", float, "DEG", "camera rotation: pile turned counter-clockwise as seen (|.| <= 45)"),
    ("--jpeg-quality", int, "Q", "pass the photo through JPEG at this quality, 1 to 100 (8-bit only)"),
    ("--bit-depth", int, "BITS", "8 or 16 (default 8)"),
    ("--seed", int, "N", "seed of the noise (default 0)"),
)


def add_parser(subparsers):
    """Add the ``render`` subcommand."""
    parser = subparsers.add_parser(
        "render", help="render a synthetic backlit photo of a rod table, with its ground truth",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("table", metavar="TABLE.csv", help="rod table (x, y, angle_deg, length, diameter in D)")
    parser.add_argument("--out", metavar="PHOTO.png", default=None,
                        help="photo to write (default: the table's name with .png)")
    parser.add_argument("--px-per-d", type=float, default=5.0, metavar="S",
                        help="scale, pixels per D, 2 to 30 (default 5)")
    parser.add_argument("--condition", choices=CONDITION_NAMES, default=None,
                        help="named imaging settings to start from (default clean)")
    parser.add_argument("--look", choices=LOOK_CHOICES, default=None,
                        help="draw the whole look of the photo from --look-seed (random: the class too)")
    parser.add_argument("--look-seed", type=int, default=None, metavar="N",
                        help="seed of the drawn look, a non-negative integer (with --look)")
    parser.add_argument("--box-width-d", type=float, default=None, metavar="W",
                        help="cell width in D (default: from the pile's JSON, else the extent of the rods)")
    parser.add_argument("--shape", choices=("rectangle", "spherocylinder"), default=None,
                        help="rod outline (default: from the pile's JSON, else rectangle)")
    add_progress_option(parser)
    imaging = parser.add_argument_group("imaging (override --condition)")
    for flag, kind, metavar, text in IMAGING_FLAGS:
        imaging.add_argument(flag, type=kind, default=None, metavar=metavar, help=text)
    parser.set_defaults(func=run)


def run(args):
    """Render the photo and write it with its truth; return 0."""
    from pathlib import Path

    from rodsim.errors import InputError
    from rodsim.files import ensure_output_file, file_sha256
    from rodsim.render import CONDITIONS, render_photo, write_photo
    from rodsim.rodtable import pile_cell, read_pile_meta, read_rod_table

    table_path = Path(args.table)
    out = ensure_output_file(args.out or table_path.with_suffix(".png"))
    table = read_rod_table(table_path)
    box_width_d, shape = pile_cell(read_pile_meta(table_path), source=table_path.with_suffix(".json"))
    box_width_d = args.box_width_d if args.box_width_d is not None else box_width_d
    settings = {}
    for flag, *_ in IMAGING_FLAGS:
        name = flag.lstrip("-").replace("-", "_")
        if getattr(args, name) is not None:
            settings[name] = getattr(args, name)
    if args.look is not None:
        photo = _render_drawn_look(args, table, box_width_d, args.shape or shape, settings)
    else:
        if args.look_seed is not None:
            raise InputError("--look-seed: needs --look")
        condition = args.condition or "clean"
        photo = render_photo(table, args.px_per_d, box_width_d=box_width_d,
                             shape=args.shape or shape, progress=not args.no_progress,
                             **{**CONDITIONS[condition], **settings})
        photo.meta.update(condition=condition)
    photo.meta.update(source_table=str(table_path), source_table_sha256=file_sha256(table_path))
    paths = write_photo(photo, out)
    rows, cols = photo.image.shape
    print(f"wrote {paths['image']} ({cols} x {rows} px, {len(photo.truth)} rods), {paths['truth']}, {paths['meta']}")
    return 0


def _render_drawn_look(args, table, box_width_d, shape, settings):
    """The photo in the look drawn from ``--look`` and ``--look-seed`` (no imaging flags allowed)."""
    from rodsim.errors import InputError
    from rodsim.looks import draw_look, render_look_photo

    if args.look_seed is None:
        raise InputError("--look: needs --look-seed N")
    if settings or args.condition is not None:
        given = ", ".join(["--condition"] * (args.condition is not None) + ["--" + k.replace("_", "-") for k in settings])
        raise InputError(f"--look: the drawn look sets every imaging parameter; drop {given}")
    look = draw_look(args.look_seed, None if args.look == "random" else args.look)
    return render_look_photo(table, args.px_per_d, look, box_width_d=box_width_d, shape=shape,
                             progress=not args.no_progress)
