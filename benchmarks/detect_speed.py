"""Speed (and memory) of rod detection, against OpenCV's line segment detector on the same photo.

A pile of 2000 rods (alpha 12, poured and settled by ``rodsim.pile.build_pile`` in a box 200 D
wide) is rendered at 8 px/D (about 1632 x 2160 px, 3.5 Mpx, the height depending on how the pile
settles; issue 4 speaks of about 2.6 Mpx). In the same process, interleaved, this script times

- the baseline: ``cv2.createLineSegmentDetector().detect`` on the 8-bit photo,
- ``rodvision.detection.detect_rods`` with the rod size given, and with it calibrated from the photo,
- that calibration alone (``rodvision.detection.calibrate.estimate_rod_size_px``),
- the whole ``rodvision analyze`` of the photo as a PNG file, size calibrated
  (:func:`rodvision.analyze.analyze_photo` and :func:`rodvision.analyze.write_photo_outputs`:
  loading, cell, calibration, detection, measures, rod table, voids and overlay written), and
  with the size given (``--diameter-px``, ``--length-px``: a batch of photos of one set-up
  calibrated once),

and prints the median CPU time (``time.process_time``, every thread of the process counted) of
several runs of each, the runs of the five taken in turn, and their ratios to the baseline (the
targets of issue 4: detection at most twice LSD, the whole analyze at most four times). With
``--parts`` it also prints the CPU time of each step of that analyze around the detector
(loading, finding the cell, the pile measures, writing the rod table, voids and overlay). With
``--memory`` it runs, each in a child process on a 24 Mpx photo (the 3.5 Mpx one tiled 3 x 3,
cut to 24 Mpx from the top), the detector with the rod size given and the whole analyze with
the size calibrated (outputs written), and prints each process's peak resident memory (target:
under 1 GB).

Run::

    /work/venv/bin/python benchmarks/detect_speed.py [--repeats 3] [--condition typical] [--parts] [--memory]
"""

import argparse
import resource
import subprocess
import sys
import time

import numpy as np

N_RODS = 2000
ALPHA = 12.0
BOX_WIDTH_D = 200.0
PX_PER_D = 8.0
BIG_PIXELS = 24e6  # of the photo of the memory test


def render_benchmark_photo(condition):
    from rodsim.pile import build_pile
    from rodsim.render import CONDITIONS, render_photo

    started = time.perf_counter()
    pile = build_pile(ALPHA, 1, width_d=BOX_WIDTH_D, n_rods=N_RODS)
    photo = render_photo(pile.table, PX_PER_D, box_width_d=pile.meta["box_width"], seed=1, **CONDITIONS[condition])
    print(f"pile of {len(pile.table)} rods, alpha {ALPHA:g}, rendered at {PX_PER_D:g} px/D ({condition}): "
          f"{photo.image.shape[1]} x {photo.image.shape[0]} = {photo.image.size / 1e6:.2f} Mpx "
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


def speed(photo, repeats):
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
    given = {"diameter_px": PX_PER_D, "length_px": ALPHA * PX_PER_D}
    detect_rods(image, **given)  # compile and warm the caches before timing
    with tempfile.TemporaryDirectory() as folder:
        photo_path = write_photo(photo, Path(folder) / "pile.png")["image"]

        def analyze(**size):
            analysis = analyze_photo(photo_path, **size)
            write_photo_outputs(analysis, folder)
            return analysis

        runs = {
            "cv2 LSD detect (baseline)": lambda: lsd.detect(image),
            "rodvision detect_rods, size given": lambda: detect_rods(image, **given),
            "rodvision detect_rods, size calibrated": lambda: detect_rods(image),
            "  of which the calibration": lambda: estimate_rod_size_px(image),
            "rodvision analyze, size calibrated": analyze,
            "rodvision analyze, size given": lambda: analyze(**given),
        }
        results = interleaved_cpu_times(runs, repeats)
    baseline = results["cv2 LSD detect (baseline)"][0]
    print(f"\nmedian CPU time of {repeats} runs each:")
    for name, (seconds, result) in results.items():
        line = f"  {name:40s} {seconds:7.3f} s   {seconds / baseline:5.2f} x LSD"
        if name.startswith("rodvision"):
            scores = detection_scores(result.rods, photo.truth)
            line += f"   F1 {scores['f1']:.3f} ({scores['n_detected']} found, {scores['n_truth']} true)"
        print(line)
    print("  targets: detect_rods at most 2 x LSD, analyze at most 4 x LSD")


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
    print(f"\nanalyze around the detector, median CPU time of {repeats} runs each:")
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
        rods = detect_rods(image, diameter_px=PX_PER_D, length_px=ALPHA * PX_PER_D).rods
        n_pixels, what = image.size, "detect_rods, size given"
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"  {what}, {n_pixels / 1e6:.1f} Mpx: {len(rods)} rods in {time.perf_counter() - started:.1f} s, "
          f"peak resident memory {peak_mb:.0f} MB (target < 1024 MB)")


def memory(photo):
    import tempfile
    from pathlib import Path

    import cv2

    with tempfile.TemporaryDirectory() as folder:
        big = np.tile(photo.image, (3, 3))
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
    parser.add_argument("--condition", default="typical", help="imaging condition of rodsim.render.CONDITIONS")
    parser.add_argument("--parts", action="store_true", help="also time each step of analyze around the detector")
    parser.add_argument("--memory", action="store_true", help="also measure peak memory on a 24 Mpx photo")
    parser.add_argument("--memory-child", metavar="FILE", help=argparse.SUPPRESS)
    parser.add_argument("--whole-analyze", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child(args.memory_child, args.whole_analyze)
        return
    photo = render_benchmark_photo(args.condition)
    speed(photo, args.repeats)
    if args.parts:
        analyze_parts(photo, args.repeats)
    if args.memory:
        memory(photo)


if __name__ == "__main__":
    main()
