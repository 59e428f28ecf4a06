"""``rodvision analyze``: find every rod in photos of 2-D rod piles and measure the piles."""

from pathlib import Path

from rodsim.cli_common import add_parallel_options, add_progress_option, print_batch_outcome

HELP = "find the rods in photos of rod piles; write rod tables, overlays and a batch summary"

DESCRIPTION = """\
Find every rod in backlit photos of a two-dimensional rod pile (PNG, JPEG or TIFF; 8- or 16-bit;
grey, or colour turned into grey with the BT.601 luma weights) and measure each pile.

The rod diameter and length in pixels are calibrated from each photo unless given; the cell's
walls and floor are found in the photo where it shows them, and pile coordinates are in rod
diameters D with the origin at the floor at the left wall and y up (a photo that shows neither,
a window inside the pile, has its origin at its lower-left corner; the summary says which). The
camera rotation comes from the walls and floor only: 0, with rotation_found false in the
summary, when none is seen; --rotation-deg sets it.

For each photo P it writes, in the output folder:
  P.rods.csv     one row a rod: x, y, angle_deg, length, diameter (D, in the pile), x_px, y_px,
                 length_px, diameter_px, angle_seen_deg (pixels, as seen on the photo; the
                 angles differ by the camera rotation, found or given), score (how sure the
                 detector is)
  P.overlay.png  the rods drawn on the photo, coloured by angle
  P.voids.csv    one row a void of the pile
and for the batch summary.csv (one row per photo) and summary.json (the same, the settings and
the failures). A photo that cannot be read, or holds no rods, is listed at the end with a
one-line reason on stderr; the others go on and the exit code is 1.
"""

EPILOG = """\
examples:
  rodvision analyze photos/*.png --out results/
  rodvision analyze photos/ --out results/ --diameter-px 5.2 --length-px 62 --jobs 2
  rodvision analyze crops/ --out results/ --rotation-deg 1.5
  rodvision analyze photos/ --out results/ --look silhouette --min-score 0.2
"""


def add_parser(subparsers):
    """Add the ``analyze`` subcommand."""
    import argparse

    parser = subparsers.add_parser(
        "analyze", help=HELP, description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("photos", nargs="+", metavar="PHOTO", help="photo files, or folders of photos")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    parser.add_argument(
        "--diameter-px", type=float, default=None, metavar="PX", help="rod diameter in pixels (default: calibrated per photo)"
    )
    parser.add_argument(
        "--length-px", type=float, default=None, metavar="PX", help="rod length in pixels, tip to tip (default: calibrated per photo)"
    )
    parser.add_argument(
        "--look", choices=("auto", "line", "body", "silhouette"), default="auto",
        help="what a rod looks like: learned from each photo (auto), or forced: a bright axial line (line), a dark "
             "body whose line is too faint (body), opaque rods without a line (silhouette) (default: %(default)s)",
    )
    parser.add_argument(
        "--min-score", type=float, default=None, metavar="X",
        help="drop rods scoring below X, 0 to 1 (default: 0.3; lower finds more faint rods, and more false ones)",
    )
    parser.add_argument(
        "--rotation-deg",
        type=float,
        default=None,
        metavar="DEG",
        help="camera rotation, counter-clockwise as seen (default: from the walls and floor in each photo, 0 if none)",
    )
    add_parallel_options(parser)
    add_progress_option(parser)
    parser.set_defaults(func=run)


def run(args):
    """Analyse the photos; return 0 if all succeeded, 1 if any failed."""
    from rodsim.files import ensure_output_folder
    from rodvision.analyze import analyze_batch
    from rodvision.measures.warmup import compiling_in_background

    ensure_output_folder(args.out)
    # on a fresh install, the measures' kernels compile on another core while the first photo is detected
    with compiling_in_background():
        summary = analyze_batch(
            args.photos,
            args.out,
            diameter_px=args.diameter_px,
            length_px=args.length_px,
            rotation_deg=args.rotation_deg,
            look=args.look,
            min_score=args.min_score,
            jobs=args.jobs,
            scheduler=args.scheduler,
            progress=not args.no_progress,
        )
    n_ok = len(summary.rows) - summary.n_failed
    print_batch_outcome(
        "rodvision analyze",
        f"{len(summary.rows)} photos: {n_ok} analysed, {summary.n_failed} failed; "
        f"summary in {Path(args.out) / 'summary.csv'}",
        [failure["error"] for failure in summary.failures])
    return 1 if summary.n_failed else 0
