"""Time the paper's aspect-ratio sweep: 7 aspect ratios x 5 piles, built and measured on two cores.

The sweep is ``rodsim.sweep.run_sweep`` exactly as ``rodsim sweep`` runs it (default pile
parameters: box 10 L wide, piles 7 L high), on a local Dask cluster of ``--jobs`` workers. The
baseline, run in the same process on the same piles, is the same sweep with ``jobs=1`` (serial,
in process), so the ratio is the speed-up the cluster gives on this machine. Both sweeps must
give the same piles (checked). Printed: per aspect ratio the rods per pile and the mean build
and measure time per pile, the wall time of each sweep, their ratio, and the wall time against
the target of 15 minutes for the whole paper sweep.

Run::

    /work/venv/bin/python benchmarks/sweep_paper.py                       # the paper sweep (long)
    /work/venv/bin/python benchmarks/sweep_paper.py --alpha 10,100 --piles 1   # reduced
    /work/venv/bin/python benchmarks/sweep_paper.py --no-baseline          # cluster only

The sweep folders go to a temporary folder, removed at the end (``--keep DIR`` keeps them).
"""

import argparse
import logging
import tempfile
import time
from pathlib import Path

import pandas as pd

from rodsim.sweep import PILE_FILE, pile_dir_name, run_sweep

PAPER_ALPHAS = (10, 20, 50, 100, 200, 500, 1000)
PAPER_PILES = 5
TARGET_S = 15 * 60


def timed_sweep(out_dir, alphas, piles, jobs):
    """Run one sweep from scratch; return its summary and wall time in seconds."""
    start_s = time.perf_counter()
    summary = run_sweep(out_dir, alphas, piles, 1, jobs=jobs, progress=True)
    return summary, time.perf_counter() - start_s


def same_piles(summary, first_dir, second_dir):
    """True when both sweep folders hold identical rod tables for every pile of ``summary``."""
    for row in summary.itertuples():
        name = Path(pile_dir_name(row.alpha, row.pile)) / PILE_FILE
        if not pd.read_csv(first_dir / name).equals(pd.read_csv(second_dir / name)):
            return False
    return True


def per_alpha_table(summary):
    """Rods per pile and mean build / measure time per pile, by alpha."""
    done = summary[summary["status"] == "done"]
    return done.groupby("alpha").agg(piles=("pile", "size"), rods_per_pile=("n_rods", "mean"),
                                     build_s_per_pile=("build_time_s", "mean"),
                                     measure_s_per_pile=("measure_time_s", "mean"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--alpha", default=",".join(map(str, PAPER_ALPHAS)), help="comma-separated aspect ratios")
    parser.add_argument("--piles", type=int, default=PAPER_PILES, help="piles per aspect ratio")
    parser.add_argument("--jobs", type=int, default=2, help="workers of the local Dask cluster (default 2)")
    parser.add_argument("--no-baseline", action="store_true", help="skip the serial baseline")
    parser.add_argument("--keep", metavar="DIR", help="keep the sweep folders under DIR")
    args = parser.parse_args()
    logging.getLogger("distributed").setLevel(logging.ERROR)
    alphas = [float(a) for a in args.alpha.split(",")]

    with tempfile.TemporaryDirectory() as scratch:
        root = Path(args.keep) if args.keep else Path(scratch)
        cluster_summary, cluster_s = timed_sweep(root / "cluster", alphas, args.piles, args.jobs)
        print(f"\nsweep of {len(alphas)} aspect ratios x {args.piles} piles on {args.jobs} workers: "
              f"{cluster_s:.1f} s wall")
        print(per_alpha_table(cluster_summary).to_string(float_format=lambda v: f"{v:.2f}"))
        failed = cluster_summary[cluster_summary["status"] == "failed"]
        for row in failed.itertuples():
            print(f"FAILED alpha {row.alpha:g} pile {row.pile}: {row.error}")
        task_s = (cluster_summary["build_time_s"] + cluster_summary["measure_time_s"]).sum()
        print(f"sum of task times {task_s:.1f} s; tasks / wall = {task_s / cluster_s:.2f} "
              f"(ideal {args.jobs}, less for start-up and an uneven last task)")
        if not args.no_baseline:
            serial_summary, serial_s = timed_sweep(root / "serial", alphas, args.piles, 1)
            print(f"baseline, same sweep serial in process: {serial_s:.1f} s wall; "
                  f"speed-up {serial_s / cluster_s:.2f}x with {args.jobs} workers; same piles: "
                  f"{same_piles(serial_summary, root / 'cluster', root / 'serial')}")
        full = list(map(float, PAPER_ALPHAS)) == alphas and args.piles == PAPER_PILES
        verdict = "meets" if cluster_s <= TARGET_S else "MISSES"
        print(f"{'paper sweep' if full else 'this reduced sweep'}: {cluster_s / 60:.1f} min "
              f"(target for the paper sweep: {TARGET_S / 60:.0f} min){': ' + verdict if full else ''}")


if __name__ == "__main__":
    main()
