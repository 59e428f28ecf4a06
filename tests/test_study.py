"""rodsim study: one knob at a time around a preset on the sweep's machinery; its summary and
effect tables against the piles they come from; resumable; bad knobs refused in one line."""

import json
import os

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from rodsim.cli import main as rodsim_main
from rodsim.commands.study import knob_values
from rodsim.errors import InputError
from rodsim.files import read_json
from rodsim.study import (
    BASELINE, EFFECTS_FILE, PILES_FILE, STUDY_FILE, SUMMARY_FILE, effects, plan_study, run_study, summarise,
)
from rodsim.sweep import PILE_FILE, pile_dir_name, run_sweep
from rodsim.tasks import SCHEDULER_ENV

ALPHAS = (1.0, 2.0)
PILES = 2
TINY = {"n_rods": 50}  # under a second a pile, and 2 L above the floor's bulk margin at alpha 2
KNOBS = {"group_size": [3, 10], "energy_tol": [0.01]}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    with pytest.MonkeyPatch.context() as patch:
        patch.delenv(SCHEDULER_ENV, raising=False)
        table = run_study(out, KNOBS, ALPHAS, PILES, 9, base_options=TINY, progress=False)
    return out, table


def test_every_setting_is_built_with_its_knob_and_the_same_seeds(study):
    out, table = study
    settings = ["baseline", "group_size=3", "group_size=10", "energy_tol=0.01"]
    assert list(dict.fromkeys(table["setting"])) == settings
    assert len(table) == len(settings) * len(ALPHAS) * PILES and set(table["status"]) == {"done"}
    for row in table.itertuples():
        meta = read_json(out / row.setting / pile_dir_name(row.alpha, row.pile) / "pile.json")
        assert meta["seed"] == row.seed and meta["n_rods"] == 50
        if row.knob != BASELINE:
            assert str(meta[row.knob]) == row.value
    assert table.groupby(["alpha", "pile"])["seed"].nunique().eq(1).all()  # one draw per (alpha, pile)
    assert (table[table["knob"] == BASELINE]["value"] == "project").all()
    on_disk = pd.read_csv(out / PILES_FILE, dtype={"value": str})
    pd.testing.assert_series_equal(on_disk["Q"], table["Q"], check_exact=False, rtol=1e-9)
    record = read_json(out / STUDY_FILE)
    assert record["state"] == "finished" and record["knobs"] == KNOBS and record["base_options"] == TINY
    assert record["preset"] == "project" and [task["status"] for task in record["tasks"]] == ["done"] * len(table)


def test_the_baseline_is_the_sweep_of_the_preset(study, tmp_path):
    out, _ = study
    run_sweep(tmp_path, ALPHAS, PILES, 9, pile_options=TINY, progress=False)
    for alpha in ALPHAS:
        for index in range(PILES):
            relative = pile_dir_name(alpha, index)
            pd.testing.assert_frame_equal(pd.read_csv(out / BASELINE / relative / PILE_FILE),
                                          pd.read_csv(tmp_path / relative / PILE_FILE))


def test_summary_and_effects_are_those_of_the_piles(study):
    out, table = study
    summary = pd.read_csv(out / SUMMARY_FILE, dtype={"value": str})
    effect = pd.read_csv(out / EFFECTS_FILE, dtype={"value": str})
    assert {"Q", "Q_bulk", "contact_number", "contact_number_no_rattlers", "Q2_plus_S2"} <= set(summary["measure"])
    for cell in summary.itertuples():
        values = table[(table["knob"] == cell.knob) & (table["value"] == cell.value) & (table["alpha"] == cell.alpha)][cell.measure].dropna()
        assert cell.n == len(values) and cell.mean == pytest.approx(values.mean())
        if cell.n > 1:
            half = stats.t.ppf(0.975, cell.n - 1) * values.std() / np.sqrt(cell.n)
            assert (cell.ci_lo, cell.ci_hi) == pytest.approx((values.mean() - half, values.mean() + half))
    cells = set(zip(summary["knob"], summary["alpha"], summary["measure"]))
    varied = summary[summary["knob"] != BASELINE]
    assert len(effect) == sum((BASELINE, alpha, measure) in cells for alpha, measure in zip(varied["alpha"], varied["measure"])) > 30
    assert not effect.duplicated(["knob", "value", "alpha", "measure"]).any()
    q = summary[summary["measure"] == "Q"].set_index(["knob", "value", "alpha"])
    for row in effect[effect["measure"] == "Q"].itertuples():
        mine, base = q.loc[(row.knob, row.value, row.alpha)], q.loc[(BASELINE, "project", row.alpha)]
        assert row.effect == pytest.approx(mine["mean"] - base["mean"])
        assert row.effect_se == pytest.approx(np.hypot(mine["se"], base["se"]))
        assert row.flagged == (abs(row.effect) > 2 * row.effect_se)


def test_effects_of_a_hand_made_table():
    rows = [("baseline", "project", 10.0, x) for x in (1.0, 2.0, 3.0)] + [("k", "1", 10.0, x) for x in (4.0, 5.0, 6.0)] \
        + [("k", "2", 10.0, x) for x in (1.5, 2.0, 2.5)]
    piles = pd.DataFrame(rows, columns=["knob", "value", "alpha", "Q"]).assign(status="done")
    summary = summarise(piles)
    assert summary["mean"].tolist() == [2.0, 5.0, 2.0] and summary["n"].tolist() == [3, 3, 3]
    found = effects(summary).set_index("value")
    se = np.sqrt(1 / 3 + 1 / 3)  # each sd 1 over sqrt(3)
    assert found.loc["1", "effect"] == 3.0 and found.loc["1", "effect_se"] == pytest.approx(se)
    assert found.loc["1", "ci_hi"] - found.loc["1", "effect"] == pytest.approx(stats.t.ppf(0.975, 4) * se)  # Welch: 4
    assert found.loc["1", "flagged"] and not found.loc["2", "flagged"]


def test_a_study_run_again_builds_only_what_is_new(study, tmp_path):
    run_study(tmp_path, {"group_size": [3]}, [2.0], 1, 4, base_options=TINY, progress=False)
    kept = tmp_path / "group_size=3" / pile_dir_name(2.0, 0) / PILE_FILE
    kept_mtime = os.stat(kept).st_mtime_ns
    table = run_study(tmp_path, {"group_size": [3, 10]}, [2.0], 1, base_options=TINY, progress=False)
    assert list(zip(table["setting"], table["status"])) == [("baseline", "skipped"), ("group_size=3", "skipped"),
                                                          ("group_size=10", "done")]
    assert os.stat(kept).st_mtime_ns == kept_mtime and read_json(tmp_path / STUDY_FILE)["root_seed"] == 4
    with pytest.raises(InputError, match="base options"):  # one folder, one set of fixed options
        run_study(tmp_path, {"group_size": [3]}, [2.0], 1, base_options={"n_rods": 40}, progress=False)


def test_a_preset_other_than_the_project_is_passed_as_the_protocol(tmp_path):
    planned = plan_study(tmp_path, "paper", {"window": [100, 5000]}, [10.0], 2, 1, base_options=TINY)
    assert [(setting.name, task.pile_options) for setting, task in planned[::2]] == [
        ("baseline", {"protocol": "paper", "n_rods": 50}), ("window=100", {"protocol": "paper", "n_rods": 50, "window": 100}),
        ("window=5000", {"protocol": "paper", "n_rods": 50, "window": 5000})]
    assert plan_study(tmp_path, "project", {"window": [100]}, [10.0], 1, 1)[0][1].pile_options == {}


def test_options_of_one_alpha_go_to_its_piles_in_every_setting(tmp_path):
    """alpha_options adds keywords to the piles of one aspect ratio only, in the baseline and in
    every knob's setting; the study folder keeps them like its other fixed options."""
    small = {2: {"n_rods": 20}}
    table = run_study(tmp_path, {"group_size": [3]}, [1.0, 2.0], 1, 5, base_options=TINY, alpha_options=small,
                      progress=False)
    for row in table.itertuples():
        meta = read_json(tmp_path / row.setting / pile_dir_name(row.alpha, row.pile) / "pile.json")
        assert meta["rods"] == (20 if row.alpha == 2.0 else 50)
    assert read_json(tmp_path / STUDY_FILE)["alpha_options"] == {"2": {"n_rods": 20}}
    rerun = run_study(tmp_path, {"group_size": [3]}, [1.0, 2.0], 1, base_options=TINY, alpha_options=small,
                      progress=False)
    assert set(rerun["status"]) == {"skipped"}
    with pytest.raises(InputError, match="alpha options"):
        run_study(tmp_path, {"group_size": [3]}, [1.0, 2.0], 1, base_options=TINY, progress=False)
    with pytest.raises(InputError, match="alpha_options: aspect ratio 5 is not one"):
        plan_study(tmp_path, "project", {"group_size": [3]}, [1.0], 1, 1, alpha_options={5: {"n_rods": 20}})
    with pytest.raises(InputError, match="alpha_options 1: group_size is a varied knob"):
        plan_study(tmp_path, "project", {"group_size": [3]}, [1.0], 1, 1, alpha_options={1: {"group_size": 2}})


@pytest.mark.parametrize("knobs, base, match", [
    ({"no_such_knob": [1]}, TINY, "--vary no_such_knob: not a keyword"),
    ({"n_rods": [20, 40]}, TINY, "also fixed"),
    ({"group_size": [3, 3]}, TINY, "distinct"),
    ({}, TINY, "at least one"),
])
def test_bad_knobs_are_refused(tmp_path, knobs, base, match):
    with pytest.raises(InputError, match=match):
        run_study(tmp_path, knobs, [2.0], 1, 0, base_options=base, progress=False)
    assert not (tmp_path / STUDY_FILE).exists()


def test_command_line_runs_a_study_and_parses_knobs(tmp_path, capsys):
    assert knob_values("group-size=3,10") == ("group_size", [3, 10])
    assert knob_values("lattice_d=0.5,1") == ("lattice_d", [0.5, 1])
    assert knob_values("protocol=paper") == ("protocol", ["paper"])
    argv = ["study", "--vary", "lattice_d=0.1", "--vary", "max_step_d=0.2", "--alpha", "2", "--piles", "1",
            "--seed", "2", "--rods", "20", "--jobs", "1", "--no-progress", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(argv)
    assert exit_info.value.code == 0
    assert "3 piles: 3 built" in capsys.readouterr().out
    assert json.loads((tmp_path / STUDY_FILE).read_text())["knobs"] == {"lattice_d": [0.1], "max_step_d": [0.2]}
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(["study", "--vary", "window", "--alpha", "2", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(["study", "--vary", "window=5", "--vary", "window=6", "--alpha", "2", "--out", str(tmp_path / "b")])
    assert exit_info.value.code == 2 and "given twice" in capsys.readouterr().err


def test_friction_is_a_knob_of_a_study_on_the_rigid_engine(tmp_path):
    """The engine is a pile option like the others: a study of the rigid engine varies its friction,
    and each pile's JSON records the engine and the friction it was built with."""
    pytest.importorskip("pymunk")
    run_study(tmp_path, {"friction": [0.2, 1.0]}, [5.0], 1, 3,
              base_options={"engine": "rigid", "n_rods": 12, "width_d": 30.0}, progress=False)
    frictions = {}
    for meta_path in tmp_path.glob("*/*/*/pile.json"):
        meta = json.loads(meta_path.read_text())
        assert meta["engine"] == "rigid"
        frictions[meta_path.parts[-4]] = meta["friction"]
    assert sorted(frictions.values()) == [0.2, 0.5, 1.0]  # the baseline keeps build_rigid_pile's default


def test_the_command_line_studies_friction_on_the_rigid_engine(tmp_path, capsys):
    pytest.importorskip("pymunk")
    argv = ["study", "--engine", "rigid", "--restitution", "0.2", "--vary", "friction=0,1", "--alpha", "5",
            "--piles", "1", "--seed", "3", "--rods", "12", "--width-d", "30", "--jobs", "1", "--no-progress",
            "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(argv)
    assert exit_info.value.code == 0 and "3 piles: 3 built" in capsys.readouterr().out
    built = {}
    for setting in ("baseline", "friction=0", "friction=1"):
        meta = read_json(tmp_path / setting / pile_dir_name(5.0, 0) / "pile.json")
        assert meta["engine"] == "rigid" and meta["restitution"] == 0.2
        built[setting] = meta["friction"]
    assert built == {"baseline": 0.5, "friction=0": 0.0, "friction=1": 1.0}
    assert read_json(tmp_path / STUDY_FILE)["base_options"]["engine"] == "rigid"


def test_a_knob_the_engine_does_not_take_is_refused(tmp_path):
    with pytest.raises(InputError, match="--vary friction: not a keyword"):
        run_study(tmp_path, {"friction": [0.2]}, [5.0], 1, 0, base_options=TINY, progress=False)
