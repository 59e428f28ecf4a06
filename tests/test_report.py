"""rodvision report: builds from small inputs, every figure and the table present, valid HTML; the
numbers in the table are the measures of the inputs; verdicts and uncertainties are right."""

import base64
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.files import write_json
from rodsim.rodtable import write_rod_table
from rodsim.sweep import DONE_FILE, PILE_FILE, PileTask, pile_dir_name
from rodsim.tasks import SCHEDULER_ENV
from rodvision.commands.report import run as run_report_command
from rodvision.report import REPORT_FILE, TABLE_FILE, build_report
from rodvision.report.curves import correlation_length_L
from rodvision.report.inputs import load_experiment
from rodvision.report.selection import select
from rodvision.report.table import our_estimates
from rodvision.report.paper import AGREEMENT_SIGMA, PAPER_NUMBERS, PaperNumber, verdict
from rodvision.report.stats import Estimate, bootstrap_estimate, mean_estimate
from rodvision.report.study import load_study
from rodvision.report import figures as report_figures
from rodsim.study import EFFECTS_FILE, STUDY_FILE, SUMMARY_FILE, effects, summarise

FIGURE_STEMS = (
    "fig1_angle_distribution", "fig2_order_vs_height", "fig3_void_distribution", "fig4_orientational_correlation",
    "fig5_normalised_correlation", "fig6_contact_and_order_vs_alpha", "fig7_number_density",
)
SIM_ALPHAS = (10.0, 20.0)


def random_rod_table(alpha, seed, n_rods=160, width_L=6.0, height_L=4.0):
    """Rods of one length scattered over a box (they may cross: enough for the report's plumbing)."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame({
        "x": rng.uniform(0, width_L * alpha, n_rods),
        "y": rng.uniform(0, height_L * alpha, n_rods),
        "angle_deg": np.clip(rng.normal(0.0, 35.0, n_rods), -89.9, 90.0),
        "length": float(alpha),
        "diameter": 1.0,
    })


def write_results(folder, n_photos=3, alpha=12.0):
    """A `rodvision analyze`-like folder: P.rods.csv per photo and a summary.json with box widths."""
    tables = {}
    for i in range(n_photos):
        table = random_rod_table(alpha, 100 + i)
        write_rod_table(table, folder / f"photo{i}.rods.csv")
        tables[f"photo{i}"] = table
    write_json(folder / "summary.json", {"photos": [{"file": f"photos/{stem}.png", "status": "ok",
                                                     "box_width_d": 6.0 * alpha} for stem in tables]
                                         + [{"file": "photos/broken.png", "status": "failed", "error": "unreadable"}]})
    return tables


def write_finished_sweep(folder, piles=2):
    """A `rodsim sweep`-like folder of finished piles (pile.csv, pile.json, done.json marker)."""
    tables = {}
    for alpha in SIM_ALPHAS:
        for index in range(piles):
            task = PileTask(alpha, index, seed=index, pile_dir=str(folder / pile_dir_name(alpha, index)))
            table = random_rod_table(alpha, int(alpha) * 10 + index)
            write_rod_table(table, f"{task.pile_dir}/{PILE_FILE}")
            write_json(f"{task.pile_dir}/pile.json", {"alpha": alpha, "box_width": 6.0 * alpha, "shape": "rectangle"})
            write_json(f"{task.pile_dir}/{DONE_FILE}", {"task": task.identity(), "row": {"alpha": alpha}})
            tables[(alpha, index)] = table
    write_json(folder / "sweep.json", {"root_seed": 1, "alphas": list(SIM_ALPHAS), "piles": piles,
                                       "pile_options": {"width_d": 60.0, "n_rods": 160}})
    return tables


class ReportParser(HTMLParser):
    """Collect figure ids, embedded images and table rows of the report."""

    def __init__(self):
        super().__init__()
        self.figure_ids, self.images, self.rows, self.open_tags = [], [], 0, []
        self.text = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag not in ("img", "meta"):
            self.open_tags.append(tag)
        if tag == "figure":
            self.figure_ids.append(attrs["id"])
        if tag == "img":
            self.images.append(attrs["src"])
        if tag == "tr":
            self.rows += 1

    def handle_endtag(self, tag):
        assert self.open_tags and self.open_tags[-1] == tag, f"</{tag}> closes <{self.open_tags[-1:]}>"
        self.open_tags.pop()

    def handle_data(self, data):
        self.text.append(data)


def parse(path):
    parser = ReportParser()
    parser.feed(path.read_text(encoding="utf-8"))
    parser.close()
    assert parser.open_tags == []
    return parser


@pytest.fixture(scope="module")
def full_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    photo_tables = write_results(root / "results")
    pile_tables = write_finished_sweep(root / "sweep")
    with pytest.MonkeyPatch.context() as patch:  # module scope: before the autouse fixture
        patch.delenv(SCHEDULER_ENV, raising=False)
        report_path = build_report(root / "results", root / "sweep", root / "out", progress=False)
    return report_path, photo_tables, pile_tables


def test_report_has_every_figure_embedded_and_as_files(full_report):
    report_path, _, _ = full_report
    parsed = parse(report_path)
    assert parsed.figure_ids == list(FIGURE_STEMS)
    assert len(parsed.images) == len(FIGURE_STEMS)
    for src in parsed.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    for stem in FIGURE_STEMS:
        assert (report_path.parent / f"{stem}.png").read_bytes()[:4] == b"\x89PNG"
        assert (report_path.parent / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"


def test_report_table_has_every_paper_number(full_report):
    report_path, _, _ = full_report
    parsed = parse(report_path)
    text = " ".join(parsed.text)
    for number in PAPER_NUMBERS:
        assert number.quantity in text
    table = pd.read_csv(report_path.parent / TABLE_FILE)
    assert list(table["key"]) == [number.key for number in PAPER_NUMBERS]
    assert table["verdict"].notna().all()


def test_report_says_what_was_run_and_what_was_skipped(full_report):
    report_path, photo_tables, pile_tables = full_report
    text = " ".join(parse(report_path).text)
    assert f"Experiment: {len(photo_tables)} photos" in text
    assert f"Simulation: {len(pile_tables)} piles" in text
    assert "rodsim sweep --alpha 10,20 --piles 2 --seed 1 --width-d 60.0 --rods 160 --out DIR." in text
    assert "photos/broken.png: failed in rodvision analyze (unreadable)" in text


def test_table_numbers_are_the_measures_of_the_inputs(full_report):
    report_path, photo_tables, pile_tables = full_report
    table = pd.read_csv(report_path.parent / TABLE_FILE).set_index("key")
    # Q computed here directly from the angles, independently of rodvision.measures
    q_photos = [np.cos(2 * np.deg2rad(t["angle_deg"])).mean() for t in photo_tables.values()]
    assert table.loc["Q_exp", "ours_value"] == pytest.approx(np.mean(q_photos), abs=1e-6)
    assert table.loc["Q_exp", "ours_error"] == pytest.approx(np.std(q_photos, ddof=1) / np.sqrt(len(q_photos)), rel=1e-4)
    assert table.loc["Q_exp", "ours_n"] == len(photo_tables)
    # no pile reaches alpha 50 or 100: those numbers are reported as not measured, not invented
    for key in ("contact_number_long", "Q_asymptote_sim", "rcm_constant", "contact_number_short"):
        assert table.loc[key, "verdict"] == "not measured"
    # Q~_inf of the simulation comes from the piles beside the experiment (alpha 10 is closest to 12)
    assert "α = 10" in table.loc["Q_inf_sim", "ours_from"]


def test_report_without_experiment_says_so(tmp_path):
    write_finished_sweep(tmp_path / "sweep", piles=1)
    report_path = build_report(None, tmp_path / "sweep", tmp_path / "out", progress=False)
    parsed = parse(report_path)
    assert "no experiment given (--experiment)" in " ".join(parsed.text)
    assert "fig5_normalised_correlation" in parsed.figure_ids
    table = pd.read_csv(tmp_path / "out" / TABLE_FILE).set_index("key")
    assert table.loc["Q_exp", "verdict"] == "not measured"


def test_report_command_refuses_missing_inputs(tmp_path):
    class Args:
        experiment, simulation, study, out, jobs, scheduler, no_progress = None, None, None, str(tmp_path / "out"), 1, None, True

    with pytest.raises(InputError, match="give --experiment"):
        run_report_command(Args())
    with pytest.raises(InputError, match="no such folder"):
        build_report(tmp_path / "nowhere", None, tmp_path / "out", progress=False)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="nothing to report"):
        build_report(tmp_path / "empty", None, tmp_path / "out", progress=False)
    assert not (tmp_path / "out" / REPORT_FILE).exists()


def test_corrupt_rod_table_is_skipped_and_named(tmp_path):
    write_results(tmp_path / "results", n_photos=1)
    (tmp_path / "results" / "bad.rods.csv").write_text("x,y\n1,2\n")
    experiment = load_experiment(tmp_path / "results", progress=False)
    assert [sample.name for sample in experiment.samples] == ["photo0"]
    assert any("bad.rods.csv" in problem and "missing column" in problem for problem in experiment.problems)


@pytest.mark.parametrize(
    "ours, paper, expected",
    [
        (Estimate(0.70, 0.01, 5, ""), PaperNumber("k", "q", 0.68, 0.03, ""), "agrees (0.6 σ)"),
        (Estimate(0.80, 0.04, 5, ""), PaperNumber("k", "q", 0.68, 0.03, ""), "differs by +0.12 (2.4 σ)"),
        (Estimate(3.0, float("nan"), 1, ""), PaperNumber("k", "q", 3.2, None, ""), "differs by -0.2 (uncertainty unknown)"),
        (Estimate(float("nan"), float("nan"), 0, ""), PaperNumber("k", "q", 3.2, None, ""), "not measured"),
    ],
)
def test_verdict(ours, paper, expected):
    assert verdict(ours, paper) == expected


def test_agreement_threshold_is_two_combined_sigma():
    paper = PaperNumber("k", "q", 1.0, 0.3, "")
    just_inside = Estimate(1.0 + 0.999 * AGREEMENT_SIGMA * 0.5, 0.4, 3, "")
    just_outside = Estimate(1.0 + 1.001 * AGREEMENT_SIGMA * 0.5, 0.4, 3, "")
    assert verdict(just_inside, paper).startswith("agrees")
    assert verdict(just_outside, paper).startswith("differs")


def test_mean_estimate_is_mean_and_standard_error():
    estimate = mean_estimate([1.0, 2.0, 3.0, np.nan, 6.0], "piles")
    assert estimate.value == 3.0
    assert estimate.error == pytest.approx(np.std([1, 2, 3, 6], ddof=1) / 2.0)
    assert estimate.n == 4 and estimate.method == "standard error over 4 piles"
    single = mean_estimate([2.5], "photos", own_errors=[0.1])
    assert (single.value, single.error, single.n) == (2.5, 0.1, 1)


def test_bootstrap_error_of_a_mean_matches_the_standard_error():
    values = list(np.random.default_rng(3).normal(0.0, 1.0, 40))
    estimate = bootstrap_estimate(values, np.mean, "piles", n_boot=2000, seed=1)
    assert estimate.value == pytest.approx(np.mean(values))
    assert estimate.error == pytest.approx(np.std(values, ddof=1) / np.sqrt(len(values)), rel=0.1)


def test_correlation_length_is_the_last_crossing_of_the_threshold():
    r_L = np.arange(0.05, 3.0, 0.1)
    curve = pd.DataFrame({"r_L": r_L, "mean": np.exp(-r_L / 0.5)})  # falls below 0.1 at 0.5 ln 10
    assert correlation_length_L(curve, 0.1) == pytest.approx(0.5 * np.log(10), abs=0.01)
    bumpy = pd.DataFrame({"r_L": r_L, "mean": np.where(r_L < 1.5, 0.05, 0.0) + np.where(np.isclose(r_L, 1.25), 0.5, 0)})
    assert 1.25 < correlation_length_L(bumpy, 0.1) < 1.35
    assert np.isnan(correlation_length_L(pd.DataFrame({"r_L": r_L, "mean": np.ones_like(r_L)}), 0.1))


def test_photos_of_similar_alpha_form_one_set_and_the_set_nearest_12_is_the_experiment(tmp_path):
    folder = tmp_path / "results"
    tables = {"a": random_rod_table(11.8, 1), "b": random_rod_table(12.3, 2), "c": random_rod_table(40.0, 3)}
    for stem, table in tables.items():
        write_rod_table(table, folder / f"{stem}.rods.csv")
    experiment = load_experiment(folder, progress=False)
    assert experiment.alphas == [12.1, 40.0]  # 11.8 and 12.3 are one set, labelled by their median (12.05)
    selection = select(experiment, load_experiment(None))
    assert selection.exp_alpha == 12.1 and sorted(s.name for s in selection.exp_samples) == ["a", "b"]
    q_exp, basis = our_estimates(selection)["Q_exp"]
    q_near_12 = [np.cos(2 * np.deg2rad(tables[stem]["angle_deg"])).mean() for stem in ("a", "b")]
    assert q_exp.value == pytest.approx(np.mean(q_near_12), abs=1e-6)
    assert basis == "2 photos at α ≈ 12.1"


def test_upper_bound_agrees_below_and_differs_above():
    bound = PaperNumber("k", "q", 2.0, None, "", upper_bound=True)
    assert verdict(Estimate(0.6, 0.2, 5, ""), bound) == "agrees (below the bound)"
    assert verdict(Estimate(2.1, 0.1, 5, ""), bound) == "agrees (1.0 σ)"
    assert verdict(Estimate(2.9, 0.1, 5, ""), bound) == "differs by +0.9 (9.0 σ)"


def write_study(folder):
    """A `rodsim study`-like folder: its tables from a hand-made pile table (known means)."""
    rng = np.random.default_rng(5)
    rows = []
    for knob, value, shift in (("baseline", "project", 0.0), ("group_size", "10", 0.0), ("group_size", "40", 0.3),
                               ("window", "500", 0.0)):
        for alpha in (2.0, 10.0):
            for pile in range(4):
                rows.append({"knob": knob, "value": value, "alpha": alpha, "pile": pile, "status": "done",
                             "Q": 0.1 * np.log10(alpha) + shift + 0.01 * rng.standard_normal(),
                             "contact_number": 3.5 + 0.05 * rng.standard_normal()})
    piles = pd.DataFrame(rows)
    folder.mkdir()
    summary = summarise(piles)
    summary.to_csv(folder / SUMMARY_FILE, index=False)
    effects(summary).to_csv(folder / EFFECTS_FILE, index=False)
    write_json(folder / STUDY_FILE, {"preset": "project", "knobs": {"group_size": [10, 40], "window": [500]},
                                     "piles": 4, "root_seed": 3, "base_options": {"n_rods": 30}})
    return summary


def test_study_section_draws_each_knob_and_the_effect_table(tmp_path):
    summary = write_study(tmp_path / "study")
    report_path = build_report(None, None, tmp_path / "out", study_dir=tmp_path / "study", progress=False)
    parsed = parse(report_path)
    assert parsed.figure_ids == ["study_group_size", "study_window"]
    assert all((tmp_path / "out" / f"{stem}{suffix}").is_file() for stem in parsed.figure_ids for suffix in (".png", ".pdf"))
    assert all(base64.b64decode(src.split(",", 1)[1]).startswith(b"\x89PNG") for src in parsed.images)
    text = " ".join(parsed.text)
    assert "preset project" in text and "group_size = 10, 40" in text
    # the effect table: one row per knob value and measure; Q's shift of 0.3 at group_size 40 is flagged
    html_text = report_path.read_text(encoding="utf-8")
    found = effects(summary).set_index(["knob", "value", "measure", "alpha"])
    shifted = found.loc[("group_size", "40", "Q", 10.0)]
    assert shifted["flagged"] and shifted["effect"] == pytest.approx(0.3, abs=0.03)
    half = 0.5 * (shifted["ci_hi"] - shifted["ci_lo"])
    assert f'<td class="differs">{shifted["effect"]:+.3g} ± {half:.2g}</td>' in html_text
    assert html_text.count('class="differs"') == found["flagged"].sum() >= 2
    assert parsed.rows == 1 + 3 * 2  # header, then 3 knob values x 2 measures


def test_study_figure_plots_the_summary(tmp_path):
    summary = write_study(tmp_path / "study")
    drawn = report_figures.figure_study(load_study(tmp_path / "study"), "group_size")
    q_axes = drawn.figure.axes[0]
    assert q_axes.get_ylabel() == "Q = ⟨cos 2θ⟩"
    plotted = {bars.get_label(): (list(bars.lines[0].get_xdata()), list(bars.lines[0].get_ydata()))
               for bars in q_axes.containers}
    q = summary[summary["measure"] == "Q"]
    for label, (knob, value) in (("baseline (project)", ("baseline", "project")), ("group_size = 40", ("group_size", "40"))):
        cell = q[(q["knob"] == knob) & (q["value"] == value)].sort_values("alpha")
        assert plotted[label][0] == cell["alpha"].tolist()
        assert plotted[label][1] == pytest.approx(cell["mean"].tolist())
    baseline = q[q["knob"] == "baseline"].sort_values("alpha")
    bars = next(bars for bars in q_axes.containers if bars.get_label() == "baseline (project)")
    segments = np.array(bars.lines[2][0].get_segments())  # the error bars: (alpha, lo) to (alpha, hi)
    np.testing.assert_allclose(segments[:, :, 1], baseline[["ci_lo", "ci_hi"]].to_numpy())
    assert "window = 500" not in plotted


def test_a_study_folder_without_its_tables_is_refused(tmp_path):
    (tmp_path / "study").mkdir()
    with pytest.raises(InputError, match="no summary.csv"):
        build_report(None, None, tmp_path / "out", study_dir=tmp_path / "study", progress=False)
    with pytest.raises(InputError, match="no such folder"):
        build_report(None, None, tmp_path / "out", study_dir=tmp_path / "nowhere", progress=False)


def write_photos_of_piles(root, piles, evidence, relative=False):
    """A results folder of photos P, each with ``P.rods.csv``; ``piles`` maps photo -> the pile it
    shows, told by ``evidence``: ``"render"`` (render.json naming the source table) or ``"truth"``
    (the truth table beside the photo). Returns photo -> its rod table."""
    (root / "photos").mkdir(parents=True)
    truths = {pile: random_rod_table(12.0, 500 + i) for i, pile in enumerate(sorted(set(piles.values())))}
    tables, rows = {}, []
    for i, (stem, pile) in enumerate(sorted(piles.items())):
        tables[stem] = random_rod_table(12.0, 200 + i)  # what the detector found: differs photo to photo
        write_rod_table(tables[stem], root / "results" / f"{stem}.rods.csv")
        if evidence == "render":
            write_json(root / "photos" / f"{stem}.render.json", {"source_table": f"piles/{pile}.csv", "px_per_d": 5 + i})
        else:
            write_rod_table(truths[pile], root / "photos" / f"{stem}.truth.csv")
        photo = f"photos/{stem}.png" if relative else str(root / "photos" / f"{stem}.png")
        rows.append({"file": photo, "status": "ok", "box_width_d": 72.0})
    write_json(root / "results" / "summary.json", {"photos": rows})
    return tables


def _q(table):
    return np.cos(2 * np.deg2rad(table["angle_deg"])).mean()


def test_two_photos_of_one_pile_carry_no_interval(tmp_path):
    tables = write_photos_of_piles(tmp_path, {"a": "pile1", "b": "pile1"}, "render")
    report_path = build_report(tmp_path / "results", None, tmp_path / "out", progress=False)
    table = pd.read_csv(tmp_path / "out" / TABLE_FILE).set_index("key")
    one_pile = "one pile, 2 photos: no interval across piles"
    for key in ("Q_exp", "packing_fraction_exp", "Q_inf_exp", "void_exponent_exp", "correlation_length_exp"):
        assert table.loc[key, "uncertainty_from"] == one_pile, key
        assert np.isnan(table.loc[key, "ours_error"]) and table.loc[key, "ours_n"] == 1
    assert table.loc["Q_exp", "ours_value"] == pytest.approx(np.mean([_q(t) for t in tables.values()]), abs=1e-6)
    text = " ".join(parse(report_path).text)
    assert one_pile in text and "they show 1 distinct piles" in text


def test_photos_with_the_same_truth_are_averaged_per_pile(tmp_path):
    tables = write_photos_of_piles(tmp_path, {"a": "pile1", "b": "pile1", "c": "pile2"}, "truth", relative=True)
    experiment = load_experiment(tmp_path / "results", progress=False)
    assert {sample.name: sample.pile for sample in experiment.samples} == {"a": "a", "b": "a", "c": "c"}
    q_exp, _ = our_estimates(select(experiment, load_experiment(None)))["Q_exp"]
    per_pile = [np.mean([_q(tables["a"]), _q(tables["b"])]), _q(tables["c"])]
    assert q_exp.value == pytest.approx(np.mean(per_pile), abs=1e-6)
    assert q_exp.error == pytest.approx(np.std(per_pile, ddof=1) / np.sqrt(2), rel=1e-4)
    assert (q_exp.n, q_exp.method) == (2, "standard error over 2 piles (3 photos, averaged per pile)")


def test_piles_are_told_by_their_tables_content_not_their_paths(tmp_path, monkeypatch):
    """Two piles both rendered from a ``pile.csv`` given as that relative path are two piles; the
    same table in two folders is one."""
    from rodsim.cli import main as rodsim_main

    contents = {"a": random_rod_table(12.0, 700), "b": random_rod_table(12.0, 701), "c": random_rod_table(12.0, 700)}
    rows = []
    for folder, table in contents.items():
        write_rod_table(table, tmp_path / folder / "pile.csv")
        write_json(tmp_path / folder / "pile.json", {"box_width": 72.0})
        monkeypatch.chdir(tmp_path / folder)
        photo = tmp_path / "photos" / f"{folder}.png"
        with pytest.raises(SystemExit) as done:
            rodsim_main(["render", "pile.csv", "--px-per-d", "2", "--no-progress", "--out", str(photo)])
        assert done.value.code == 0
        (tmp_path / "photos" / f"{folder}.truth.csv").unlink()  # leave the render.json as the only evidence
        write_rod_table(table, tmp_path / "results" / f"{folder}.rods.csv")
        rows.append({"file": str(photo), "status": "ok", "box_width_d": 72.0})
    write_json(tmp_path / "results" / "summary.json", {"photos": rows})
    experiment = load_experiment(tmp_path / "results", progress=False)
    assert {sample.name: sample.pile for sample in experiment.samples} == {"a": "a", "b": "b", "c": "a"}


# --------------------------------------------------------------------------- figures and table against measure_pile


@pytest.fixture(scope="module")
def measured_inputs(tmp_path_factory):
    """The full report's inputs loaded as the report loads them, and each one measured here directly."""
    from rodvision.measures import measure_pile
    from rodvision.report.inputs import load_simulation

    root = tmp_path_factory.mktemp("measured")
    photo_tables = write_results(root / "results")
    pile_tables = write_finished_sweep(root / "sweep")
    photos = [measure_pile(table, box_width_d=6.0 * 12.0) for table in photo_tables.values()]
    piles = {key: measure_pile(table, box_width_d=6.0 * key[0]) for key, table in pile_tables.items()}
    selection = select(load_experiment(root / "results", progress=False), load_simulation(root / "sweep", progress=False))
    return selection, photos, piles


def _plotted(axes):
    """label -> (x, y, half error bar) of every errorbar series drawn on ``axes``."""
    series = {}
    for bars in axes.containers:
        line, _, (bar_lines,) = bars.lines if bars.lines[2] else (bars.lines[0], None, (None,))
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        half = np.full_like(y, np.nan)
        if bar_lines is not None:
            segments = np.array(bar_lines.get_segments())
            half = 0.5 * (segments[:, 1, 1] - segments[:, 0, 1])
        series[bars.get_label()] = (x, y, half)
    return series


def _expected_mean(measures, curve, x, y):
    """Mean and standard error over piles of one measure_pile curve, bin by bin (bins to 1e-9)."""
    frames = pd.concat([m.curves[curve][[x, y]].assign(bin=lambda f: f[x].round(9)) for m in measures])
    grouped = frames.dropna(subset=[y]).groupby("bin")[y]
    error = (grouped.std(ddof=1) / np.sqrt(grouped.count())).fillna(0.0)
    return grouped.mean().index.to_numpy(), grouped.mean().to_numpy(), error.to_numpy()


@pytest.mark.parametrize("make, curve, x, y", [
    (report_figures.figure_angle_distribution, "angle_distribution", "theta_deg", "P_per_rad"),
    (report_figures.figure_order_vs_height, "order_vs_height", "h_L", "Q_h"),
    (report_figures.figure_orientational_correlation, "orientational_correlation", "r_L", "Q_tilde"),
])
def test_curve_figures_plot_the_mean_measured_curves(measured_inputs, make, curve, x, y):
    selection, photos, piles = measured_inputs
    plotted = _plotted(make(selection).figure.axes[0])
    experiment, simulation = _plotted_labels(selection)
    assert set(plotted) == {experiment, simulation}
    near_12 = [piles[(10.0, 0)], piles[(10.0, 1)]]  # the simulated alpha nearest the photos' 12
    for label, measures in ((experiment, photos), (simulation, near_12)):
        bins, mean, error = _expected_mean(measures, curve, x, y)
        found_x, found_y, found_half = plotted[label]
        np.testing.assert_allclose(found_x, bins, atol=1e-9)
        # the report measures the rod tables as written (10 significant digits)
        np.testing.assert_allclose(found_y, mean, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(found_half, error, rtol=1e-6, atol=1e-9)
        assert np.ptp(found_y) > 0.05  # a real curve, not a flat line


def _plotted_labels(selection):
    return (f"experiment (α ≈ {selection.exp_alpha:g}, {len(selection.exp_samples)} photos)",
            f"simulation (α = {selection.sim_alpha:g}, {len(selection.sim_samples)} piles)")


def test_scalar_figures_plot_the_mean_measures_against_alpha(measured_inputs):
    selection, photos, piles = measured_inputs
    contact_axes, order_axes = report_figures.figure_contact_and_order(selection).figure.axes
    (density_axes,) = report_figures.figure_number_density(selection, None).figure.axes
    for axes, key in ((contact_axes, "contact_number"), (order_axes, "Q"), (density_axes, "number_density_L2")):
        plotted = _plotted(axes)
        x, y, half = plotted["simulation (mean over piles)"]
        assert x.tolist() == list(SIM_ALPHAS)
        for i, alpha in enumerate(SIM_ALPHAS):
            values = [piles[(alpha, index)].scalars[key] for index in range(2)]
            assert y[i] == pytest.approx(np.mean(values), rel=1e-6)
            assert half[i] == pytest.approx(np.std(values, ddof=1) / np.sqrt(2), rel=1e-6)
        x, y, _ = plotted["experiment (mean over photos)"]
        assert x.tolist() == [12.0]
        assert y[0] == pytest.approx(np.mean([m.scalars[key] for m in photos]), rel=1e-6)


def test_table_values_and_verdicts_for_known_inputs(full_report, measured_inputs):
    report_path, _, _ = full_report
    _, photos, piles = measured_inputs
    table = pd.read_csv(report_path.parent / TABLE_FILE).set_index("key")
    paper = {number.key: number for number in PAPER_NUMBERS}
    for key, measure in (("Q_exp", "Q"), ("packing_fraction_exp", "packing_fraction")):
        values = [m.scalars[measure] for m in photos]
        expected = Estimate(np.mean(values), np.std(values, ddof=1) / np.sqrt(3), 3, "")
        row = table.loc[key]
        assert row["ours_value"] == pytest.approx(expected.value, abs=1e-6)  # the table holds 6 digits
        assert row["ours_error"] == pytest.approx(expected.error, rel=1e-4)
        assert row["verdict"] == verdict(expected, paper[key])
    # scattered crossing rods pack far below the paper's 0.68 +- 0.03: the table must say they differ
    assert table.loc["packing_fraction_exp", "verdict"].startswith("differs by -")
    # Q~_inf of the simulation: the mean over the alpha-10 piles, beside the paper's 0.53
    q_inf = np.mean([piles[(10.0, index)].scalars["Q_inf"] for index in range(2)])
    assert table.loc["Q_inf_sim", "ours_value"] == pytest.approx(q_inf, abs=1e-6)  # the table holds 6 digits


def test_void_and_normalised_correlation_figures_plot_the_measured_voids_and_curves(measured_inputs):
    from rodvision.measures import void_distribution

    selection, photos, piles = measured_inputs
    lines = {line.get_label(): line for line in report_figures.figure_void_distribution(selection, {}).figure.axes[0].lines}
    experiment, simulation = _plotted_labels(selection)
    for label, measures in ((experiment, photos), (simulation, [piles[(10.0, 0)], piles[(10.0, 1)]])):
        areas = np.concatenate([m.voids["area_L2"].to_numpy() for m in measures])
        line = lines[f"{label}, {areas.size} voids"]
        expected = void_distribution(areas)
        expected = expected[expected["count"] > 0]
        assert areas.size > 100
        np.testing.assert_allclose(line.get_xdata(), expected["area_L2"], rtol=1e-6)
        np.testing.assert_allclose(line.get_ydata(), expected["V_percent_per_L2"], rtol=1e-6)
    lines = {line.get_label(): line for line in report_figures.figure_normalised_correlation(selection).figure.axes[0].lines}
    for alpha in SIM_ALPHAS:
        line = lines[f"simulation α = {alpha:g} (2 piles)"]
        bins, mean, _ = _expected_mean([piles[(alpha, index)] for index in range(2)], "orientational_correlation", "r_L",
                                       "Q_tilde_normalised")
        np.testing.assert_allclose(line.get_xdata(), bins, atol=1e-9)
        np.testing.assert_allclose(line.get_ydata(), mean, rtol=1e-6, atol=1e-9)
