"""rodsim sweep: the same piles on a two-worker Dask cluster as serially; resumable; failures
reported while the other piles finish; seeds spawned per (alpha, pile) from one root."""

import os

import numpy as np
import pandas as pd
import pytest

from rodsim.cli import main as rodsim_main
from rodsim.errors import InputError
from rodsim.files import read_json
from rodsim.sweep import (
    DEFAULT_MEASURE, DONE_FILE, PILE_FILE, SUMMARY_FILE, SWEEP_FILE, pile_dir_name, pile_seed, plan_sweep, run_sweep,
    sweep_command,
)
from rodsim.tasks import SCHEDULER_ENV

ALPHAS = (10.0, 20.0)
PILES = 2
TINY = {"width_d": 60.0, "height_d": 25.0}  # a few dozen rods: each pile builds in well under a second


@pytest.fixture(scope="module")
def serial_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    with pytest.MonkeyPatch.context() as patch:  # module scope: before the autouse fixture
        patch.delenv(SCHEDULER_ENV, raising=False)
        summary = run_sweep(out, ALPHAS, PILES, 7, pile_options=TINY, progress=False)
    return out, summary


def read_piles(out):
    return {(alpha, i): pd.read_csv(out / pile_dir_name(alpha, i) / PILE_FILE) for alpha in ALPHAS for i in range(PILES)}


def test_serial_sweep_writes_every_pile_and_the_summary(serial_sweep):
    out, summary = serial_sweep
    assert list(summary["status"]) == ["done"] * len(ALPHAS) * PILES
    assert list(zip(summary["alpha"], summary["pile"])) == [(a, i) for a in ALPHAS for i in range(PILES)]
    on_disk = pd.read_csv(out / SUMMARY_FILE)
    assert len(on_disk) == len(summary)
    for row in on_disk.itertuples():
        pile_dir = out / pile_dir_name(row.alpha, row.pile)
        table = pd.read_csv(pile_dir / PILE_FILE)
        assert row.n_rods == len(table)
        assert row.Q == pytest.approx(np.cos(2 * np.deg2rad(table["angle_deg"])).mean())
        assert read_json(pile_dir / "pile.json")["seed"] == row.seed == pile_seed(7, row.alpha, row.pile)
        assert (pile_dir / "measures" / "measures.json").is_file()
        assert read_json(pile_dir / DONE_FILE)["row"]["seed"] == row.seed
    record = read_json(out / SWEEP_FILE)
    assert record["root_seed"] == 7 and record["state"] == "finished" and record["pile_options"] == TINY
    assert record["measure"] == DEFAULT_MEASURE
    assert [task["status"] for task in record["tasks"]] == ["done"] * len(summary)


def test_two_worker_cluster_gives_the_same_piles_as_serial(serial_sweep, cluster, tmp_path):
    serial_out, serial_summary = serial_sweep
    summary = run_sweep(tmp_path, ALPHAS, PILES, 7, pile_options=TINY, scheduler=cluster.scheduler_address,
                        progress=False)
    assert list(summary["seed"]) == list(serial_summary["seed"])
    assert set(summary["status"]) == {"done"}
    serial_piles, cluster_piles = read_piles(serial_out), read_piles(tmp_path)
    for key in serial_piles:
        pd.testing.assert_frame_equal(cluster_piles[key], serial_piles[key])


def test_resume_skips_finished_piles_and_rebuilds_unfinished_ones(tmp_path):
    run_sweep(tmp_path, ALPHAS, PILES, 3, pile_options=TINY, progress=False)
    kept = tmp_path / pile_dir_name(10.0, 0) / PILE_FILE
    kept_mtime = os.stat(kept).st_mtime_ns
    # a pile killed mid-way: its table is there but its marker (written last) is not
    (tmp_path / pile_dir_name(20.0, 1) / DONE_FILE).unlink()
    summary = run_sweep(tmp_path, ALPHAS, PILES, progress=False, pile_options=TINY)
    assert list(summary["status"]) == ["skipped", "skipped", "skipped", "done"]
    assert os.stat(kept).st_mtime_ns == kept_mtime
    assert read_json(tmp_path / SWEEP_FILE)["root_seed"] == 3  # kept from the first run


def test_extending_a_sweep_builds_only_the_new_piles(tmp_path):
    run_sweep(tmp_path, [10.0], 1, 5, pile_options=TINY, progress=False)
    summary = run_sweep(tmp_path, [10.0, 20.0], 1, 5, pile_options=TINY, progress=False)
    assert list(summary["status"]) == ["skipped", "done"]


def test_failed_pile_is_reported_and_the_others_finish(tmp_path, capsys):
    blocked = tmp_path / pile_dir_name(20.0, 0)
    blocked.parent.mkdir(parents=True)
    blocked.write_text("a file where the pile's folder should be")
    argv = ["sweep", "--alpha", "10,20", "--piles", "2", "--seed", "4", "--out", str(tmp_path), "--jobs", "1",
            "--width-d", "60", "--height-d", "25", "--no-progress"]
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(argv)
    assert exit_info.value.code == 1
    summary = pd.read_csv(tmp_path / SUMMARY_FILE)
    assert list(summary["status"]) == ["done", "done", "failed", "done"]
    failed = summary[summary["status"] == "failed"].iloc[0]
    assert failed["alpha"] == 20.0 and failed["pile"] == 0 and failed["error"]
    output = capsys.readouterr()
    assert "4 piles: 3 built, 0 already done, 1 failed" in output.out
    assert output.err.splitlines() == [f"rodsim sweep: failed: {failed['error']}"]
    assert failed["error"].startswith(f"{blocked}: ")
    record = read_json(tmp_path / SWEEP_FILE)
    assert [task["status"] for task in record["tasks"]] == ["done", "done", "failed", "done"]


def test_seeds_depend_only_on_root_alpha_and_index(tmp_path):
    one = {(t.alpha, t.index): t.seed for t in plan_sweep(tmp_path, [10, 20], 3, 11)}
    other = {(t.alpha, t.index): t.seed for t in plan_sweep(tmp_path, [50, 20, 10], 4, 11)}
    assert all(other[key] == seed for key, seed in one.items())
    assert len(set(one.values())) == len(one)
    assert pile_seed(11, 10, 0) != pile_seed(12, 10, 0)
    expected = np.random.SeedSequence(11, spawn_key=(20000, 2)).generate_state(1, dtype=np.uint32)[0]
    assert one[(20.0, 2)] == expected


def test_a_different_root_seed_or_pile_options_in_the_same_folder_is_refused(tmp_path):
    run_sweep(tmp_path, [10.0], 1, 5, pile_options=TINY, progress=False)
    with pytest.raises(InputError, match="root seed 5, not 6"):
        run_sweep(tmp_path, [10.0], 1, 6, pile_options=TINY, progress=False)
    with pytest.raises(InputError, match="pile options"):
        run_sweep(tmp_path, [10.0], 1, 5, pile_options={"width_d": 80.0}, progress=False)


@pytest.mark.parametrize(
    "alphas, piles, seed, match",
    [([], 1, 0, "--alpha"), ([0.5], 1, 0, "--alpha"), ([10, 10], 1, 0, "repeated"), ([10], 0, 0, "--piles"),
     ([10], 1, -1, "--seed")],
)
def test_nonsense_parameters_are_input_errors(tmp_path, alphas, piles, seed, match):
    with pytest.raises(InputError, match=match):
        plan_sweep(tmp_path, alphas, piles, seed)


def test_help_names_every_option(capsys):
    with pytest.raises(SystemExit):
        rodsim_main(["sweep", "--help"])
    text = capsys.readouterr().out
    for option in ("--alpha", "--piles", "--out", "--seed", "--jobs", "--scheduler", "--width-d", "--rods", "--measure"):
        assert option in text
    assert DEFAULT_MEASURE in text


class RodCount:
    """What :func:`count_rods` returns: the measures of a pile, as a measuring step must."""

    def __init__(self, table, meta):
        self.scalars = {"n_rods": len(table), "top_d": float(table["y"].max()), "box_width_d": meta["box_width"]}

    def write(self, out_dir):
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "count.txt").write_text(str(self.scalars["n_rods"]))


def count_rods(table, meta):
    """A measuring step of this module, named by the sweep tests as test_sweep:count_rods."""
    return RodCount(table, meta)


def test_the_measuring_step_is_the_named_function(tmp_path):
    summary = run_sweep(tmp_path, [10.0], 2, 5, pile_options=TINY, measure="test_sweep:count_rods", progress=False)
    assert list(summary["status"]) == ["done", "done"]
    assert "Q" not in summary and (summary["n_rods"] > 10).all()
    for row in summary.itertuples():
        pile_dir = tmp_path / pile_dir_name(row.alpha, row.pile)
        assert int((pile_dir / "measures" / "count.txt").read_text()) == len(pd.read_csv(pile_dir / PILE_FILE)) == row.n_rods
    record = read_json(tmp_path / SWEEP_FILE)
    assert record["measure"] == "test_sweep:count_rods"
    assert sweep_command(record).endswith("--measure test_sweep:count_rods --out DIR.")
    with pytest.raises(InputError, match="measure"):  # one folder, one measuring step
        run_sweep(tmp_path, [10.0], 2, 5, pile_options=TINY, progress=False)


@pytest.mark.parametrize("name, match", [("rodvision.measures", "MODULE:FUNCTION"), ("no_such_module:f", "cannot import"),
                                         ("rodvision.measures:no_such_function", "no function")])
def test_a_measuring_step_that_cannot_be_found_is_refused(tmp_path, name, match):
    with pytest.raises(InputError, match=match):
        run_sweep(tmp_path, [10.0], 1, 5, pile_options=TINY, measure=name, progress=False)
    assert not (tmp_path / SWEEP_FILE).exists()


def test_sweep_command_rebuilds_the_sweep():
    info = {"root_seed": 3, "alphas": [10.0, 20.0], "piles": 2, "pile_options": {"n_rods": 30, "periodic": True}}
    assert sweep_command(info) == "rodsim sweep --alpha 10,20 --piles 2 --seed 3 --rods 30 --periodic --out DIR."


def test_the_command_line_sweeps_the_rigid_engine(tmp_path, capsys):
    """``--engine rigid --friction F`` reaches every pile of a sweep and its record; the sweep's
    command line is rebuilt with them."""
    pytest.importorskip("pymunk")
    argv = ["sweep", "--engine", "rigid", "--friction", "0.3", "--restitution", "0", "--alpha", "5", "--piles", "2",
            "--seed", "4", "--rods", "12", "--width-d", "30", "--jobs", "1", "--no-progress", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(argv)
    assert exit_info.value.code == 0 and "2 piles: 2 built" in capsys.readouterr().out
    for index in range(2):
        meta = read_json(tmp_path / pile_dir_name(5.0, index) / "pile.json")
        assert (meta["engine"], meta["friction"], meta["restitution"], meta["rods"]) == ("rigid", 0.3, 0.0, 12)
    record = read_json(tmp_path / SWEEP_FILE)
    assert record["pile_options"] == {"n_rods": 12, "width_d": 30.0, "engine": "rigid", "friction": 0.3,
                                      "restitution": 0.0}
    assert "--engine rigid --friction 0.3 --restitution 0.0" in sweep_command(record)


@pytest.mark.parametrize("command", ["sweep", "study"])
@pytest.mark.parametrize("argv, named", [
    (["--engine", "rigid", "--protocol", "paper"], "--protocol: a Monte-Carlo option"),
    (["--engine", "rigid", "--periodic"], "--periodic: a Monte-Carlo option"),
    (["--friction", "0.3"], "--friction: applies to --engine rigid only"),
    (["--engine", "monte-carlo", "--restitution", "0.2"], "--restitution: applies to --engine rigid only"),
])
def test_batch_commands_refuse_options_of_the_other_engine(tmp_path, capsys, command, argv, named):
    vary = ["--vary", "group_size=3"] if command == "study" else []
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main([command, *vary, "--alpha", "5", "--piles", "1", "--jobs", "1", "--out", str(tmp_path / "o"), *argv])
    assert exit_info.value.code == 2 and named in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
