"""Speed (and memory) of rod detection at 3, 5, 8 and 12 px/D, against OpenCV's line segment detector on the same photo.

At each scale a pile of alpha 12 (poured and settled by ``rodsim.pile.build_pile``, box and
height chosen so that the photo has about ``--mpx`` megapixels, 1.5 by default, at that scale:
more rods at the coarser scales) is rendered. On each photo, in the same process, interleaved,
this script times

- the baseline: ``cv2.createLineSegmentDetector().detect`` on the 8-bit photo,
- ``rodvision.detection.detect_rods`` with the rod size given, and with it calibrated from the photo,
- that calibration alone (``rodvision.detection.calibrate.estimate_rod_size_px``),
- the whole ``rodvision analyze`` of the photo as a PNG file, size calibrated
  (:func:`rodvision.analyze.analyze_photo` and :func:`rodvision.analyze.write_photo_outputs`:
  loading, cell, calibration, detection, measures, rod table, voids and overlay written), and
  with the size given (``--diameter-px``, ``--length-px``: a batch of photos of one set-up
  calibrated once),

and prints the median CPU time (``time.process_time``, every thread of the process counted) of
several runs of each, the runs taken in turn, and their ratios to the baseline; then one line
per scale of those ratios beside the targets of issue 15 (detect_rods at most 2 x LSD and the
whole analyze at most 3 x at 5 px/D and above; 4 x and 6 x at 3 px/D). Only the ratios mean
anything on a loaded machine. With ``--parts`` it also prints, per scale, the CPU time of each
step of that analyze around the detector (loading, finding the cell, the pile measures, writing
the rod table, voids and overlay). With ``--memory`` it runs, each in a child process on a 24 Mpx
photo (the 8 px/D one tiled and cut to 24 Mpx from the top), the detector with the rod size given
and the whole analyze with the size calibrated (outputs written), and prints each process's peak
resident memory (target: under 1 GB).

Run::

    /work/venv/bin/python benchmarks/detect_speed.py [--repeats 3] [--scales 3 5 8 12] [--mpx 1.5]
        [--condition typical] [--parts] [--memory]
"""

import argparse
import math
import resource
import subprocess
import sys
import time

import numpy as np

ALPHA = 12.0
SCALES_PX_PER_D = (3.0, 5.0, 8.0, 12.0)
PHOTO_MPX = 1.5
"""Default size of each scale's photo, in megapixels (the same at every scale, so that the ratios compare)."""
MEMORY_PX_PER_D = 8.0
"""Scale of the photo that the memory test tiles."""
BIG_PIXELS = 24e6  # of the photo of the memory test
BASELINE = "cv2 LSD detect (baseline)"
TARGET_RATIOS = {"fine": (2.0, 3.0), "coarse": (4.0, 6.0)}
"""Issue 15: (detect_rods, whole analyze) at most these times LSD, at >= 5 px/D (fine) and below (coarse)."""


def render_benchmark_photo(px_per_d, condition, mpx):
    """A pile rendered at ``px_per_d`` in about ``mpx`` megapixels: a box about as high as wide."""
    from rodsim.pile import build_pile
    from rodsim.render import CONDITIONS, TOP_MARGIN_D, WALL_D, render_photo

    started = time.perf_counter()
    side_d = math.sqrt(mpx * 1e6) / px_per_d
    width_d, height_d = side_d - 2 * WALL_D, side_d - WALL_D - TOP_MARGIN_D - ALPHA
    pile = build_pile(ALPHA, 1, width_d=width_d, height_d=height_d)
    photo = render_photo(pile.table, px_per_d, box_width_d=pile.meta["box_width"], seed=1, **CONDITIONS[condition])
    print(f"\n{px_per_d:g} px/D: pile of {len(pile.table)} rods, alpha {ALPHA:g}, box {width_d:.0f} D, rendered "
          f"({condition}): {photo.image.shape[1]} x {photo.image.shape[0]} = {photo.image.size / 1e6:.2f} Mpx "
          f"in {time.perf_counter() - started:.1f} s")
    return photo


def interleaved_cpu_times(runs, repeats):
    """Median CPU time (s) of each of ``runs`` (name -> function), the runs taken in turn so
    that every one sees the same load of the machine, and the last result of each."""
    times = {name: [] for name in runs}
    results = {}
    for _ in range(repeats):
        for name, run in runs.items():
            started = time.process_time()
            results[name] = run()
            times[name].append(time.process_time() - started)
    return {name: (float(np.median(times[name])), results[name]) for name in runs}


def speed(photo, px_per_d, repeats):
    """Time LSD and rodvision on one photo; print the times and return {run name: ratio to LSD}."""
    import tempfile
    from pathlib import Path

    import cv2

    from rodsim.render import write_photo
    from rodvision.analyze import analyze_photo, write_photo_outputs
    from rodvision.detection.calibrate import estimate_rod_size_px
    from rodvision.detection import detect_rods
    from rodvision.detection.matching import detection_scores

    image = photo.image
    lsd = cv2.createLineSegmentDetector()
    given = {"diameter_px": px_per_d, "length_px": ALPHA * px_per_d}
    detect_rods(image, **given)  # compile and warm the caches before timing
    with tempfile.TemporaryDirectory() as folder:
        photo_path = write_photo(photo, Path(folder) / "pile.png")["image"]

        def analyze(**size):
            analysis = analyze_photo(photo_path, **size)
            write_photo_outputs(analysis, folder)
            return analysis

        runs = {
            BASELINE: lambda: lsd.detect(image),
            "rodvision detect_rods, size given": lambda: detect_rods(image, **given),
            "rodvision detect_rods, size calibrated": lambda: detect_rods(image),
            "  of which the calibration": lambda: estimate_rod_size_px(image),
            "rodvision analyze, size calibrated": analyze,
            "rodvision analyze, size given": lambda: analyze(**given),
        }
        results = interleaved_cpu_times(runs, repeats)
    baseline = results[BASELINE][0]
    print(f"median CPU time of {repeats} runs each:")
    for name, (seconds, result) in results.items():
        line = f"  {name:40s} {seconds:7.3f} s   {seconds / baseline:5.2f} x LSD"
        if name.startswith("rodvision"):
            scores = detection_scores(result.rods, photo.truth)
            line += f"   F1 {scores['f1']:.3f} ({scores['n_detected']} found, {scores['n_truth']} true)"
        print(line)
    return {name: seconds / baseline for name, (seconds, _) in results.items() if name != BASELINE}


def print_ratios(ratios):
    """One line per scale: the ratios to LSD beside the targets of issue 15."""
    print("\nratios to LSD on the same photo (CPU time; the targets of issue 15 in brackets):")
    for px_per_d, by_name in ratios.items():
        detect_max, analyze_max = TARGET_RATIOS["fine" if px_per_d >= 5 else "coarse"]
        print(f"  {px_per_d:4g} px/D: detect_rods size given {by_name['rodvision detect_rods, size given']:5.2f} "
              f"(<= {detect_max:g}), calibrated {by_name['rodvision detect_rods, size calibrated']:5.2f} (<= {detect_max:g}); "
              f"analyze calibrated {by_name['rodvision analyze, size calibrated']:5.2f} (<= {analyze_max:g}), "
              f"size given {by_name['rodvision analyze, size given']:5.2f}; "
              f"calibration alone {by_name['  of which the calibration']:5.2f}")


def analyze_parts(photo, repeats):
    """Print the median CPU time of each step of the analyze of ``photo`` around the detector."""
    import tempfile
    from pathlib import Path

    from rodsim.render import write_photo
    from rodsim.rodtable import write_rod_table
    from rodvision.analyze import analyze_photo, write_photo_outputs
    from rodvision.detection.imageio import load_photo
    from rodvision.measures import measure_pile
    from rodvision.detection.overlay import draw_overlay, write_overlay
    from rodvision.detection.pile_region import find_cell

    with tempfile.TemporaryDirectory() as folder:
        photo_path = write_photo(photo, Path(folder) / "pile.png")["image"]
        analysis = analyze_photo(photo_path)
        as_seen = analysis.rods.assign(angle_deg=analysis.rods["angle_seen_deg"])
        canvas = draw_overlay(analysis.image, as_seen, analysis.region.cell)
        steps = {
            "load_photo": lambda: load_photo(photo_path, dtype=np.float32),  # as analyze_photo loads it
            "find_cell": lambda: find_cell(analysis.image),
            "measure_pile": lambda: measure_pile(analysis.rods, box_width_d=analysis.region.box_width_d),
            "write_photo_outputs": lambda: write_photo_outputs(analysis, folder),
            "  of which draw_overlay": lambda: draw_overlay(analysis.image, as_seen, analysis.region.cell),
            "  of which write_overlay (PNG)": lambda: write_overlay(Path(folder) / "overlay.png", canvas),
            "  of which write_rod_table": lambda: write_rod_table(analysis.rods, Path(folder) / "rods.csv"),
        }
        results = interleaved_cpu_times(steps, repeats)
    print(f"analyze around the detector, median CPU time of {repeats} runs each:")
    for name, (seconds, _) in results.items():
        print(f"  {name:40s} {seconds:7.3f} s")
    total = sum(results[name][0] for name in steps if not name.startswith(" "))
    print(f"  {'together (the four steps above)':40s} {total:7.3f} s")


def memory_child(path, whole_analyze):
    """In a child process: detect on (or analyze) the big photo at ``path``, print peak RSS."""
    started = time.perf_counter()
    if whole_analyze:
        import tempfile

        from rodvision.analyze import analyze_photo, write_photo_outputs

        with tempfile.TemporaryDirectory() as folder:
            analysis = analyze_photo(path)
            write_photo_outputs(analysis, folder)
        n_pixels, rods, what = analysis.image.size, analysis.rods, "analyze, size calibrated"
    else:
        from rodvision.detection import detect_rods

        image = np.load(path)
        rods = detect_rods(image, diameter_px=MEMORY_PX_PER_D, length_px=ALPHA * MEMORY_PX_PER_D).rods
        n_pixels, what = image.size, "detect_rods, size given"
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"  {what}, {n_pixels / 1e6:.1f} Mpx: {len(rods)} rods in {time.perf_counter() - started:.1f} s, "
          f"peak resident memory {peak_mb:.0f} MB (target < 1024 MB)")


def memory(photo):
    """Peak memory of detect_rods and of the whole analyze on the photo tiled to 24 Mpx, each in a child process."""
    import tempfile
    from pathlib import Path

    import cv2

    with tempfile.TemporaryDirectory() as folder:
        tiles = math.ceil(math.sqrt(BIG_PIXELS / photo.image.size))
        big = np.tile(photo.image, (tiles + 1, tiles))  # a row of tiles more than needed: cut from the top
        big = big[big.shape[0] - int(BIG_PIXELS // big.shape[1]) :]
        array_path, photo_path = Path(folder) / "big.npy", Path(folder) / "big.png"
        np.save(array_path, big)
        cv2.imwrite(str(photo_path), big)
        del big
        print("\nmemory, each in a child process:")
        subprocess.run([sys.executable, __file__, "--memory-child", str(array_path)], check=True)
        subprocess.run([sys.executable, __file__, "--memory-child", str(photo_path), "--whole-analyze"], check=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs of each detector (median reported)")
    parser.add_argument("--scales", type=float, nargs="+", default=list(SCALES_PX_PER_D), metavar="PX_PER_D",
                        help="scales to measure at (default 3 5 8 12)")
    parser.add_argument("--mpx", type=float, default=PHOTO_MPX, help="size of each photo in megapixels (default 1.5)")
    parser.add_argument("--condition", default="typical", help="imaging condition of rodsim.render.CONDITIONS")
    parser.add_argument("--parts", action="store_true", help="also time each step of analyze around the detector")
    parser.add_argument("--memory", action="store_true", help="also measure peak memory on a 24 Mpx photo")
    parser.add_argument("--memory-child", metavar="FILE", help=argparse.SUPPRESS)
    parser.add_argument("--whole-analyze", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child(args.memory_child, args.whole_analyze)
        return
    if args.repeats < 1 or args.mpx <= 0:
        parser.error("--repeats must be at least 1 and --mpx positive")
    ratios, photos = {}, {}
    for px_per_d in args.scales:
        photos[px_per_d] = render_benchmark_photo(px_per_d, args.condition, args.mpx)
        ratios[px_per_d] = speed(photos[px_per_d], px_per_d, args.repeats)
        if args.parts:
            analyze_parts(photos[px_per_d], args.repeats)
    print_ratios(ratios)
    if args.memory:
        print(f"\nmemory photo: {MEMORY_PX_PER_D:g} px/D")
        if MEMORY_PX_PER_D not in photos:
            photos[MEMORY_PX_PER_D] = render_benchmark_photo(MEMORY_PX_PER_D, args.condition, args.mpx)
        memory(photos[MEMORY_PX_PER_D])


if __name__ == "__main__":
    main()
