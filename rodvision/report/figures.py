"""The paper's figures, redrawn with our experiment and simulation.

Each ``figure_*`` function takes the report's :class:`~rodvision.report.selection.Selection` (the
two inputs, and the photos and piles set side by side) and returns a :class:`ReportFigure`
(None when neither input has what the figure needs). Markers follow the
paper: experiment as filled circles, simulation as asterisks.
"""

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from rodvision.report.curves import CORRELATION_THRESHOLD, mean_curve, pooled_void_areas_L2

EXPERIMENT_STYLE = {"marker": "o", "color": "black", "linestyle": "none", "markersize": 4}
SIMULATION_STYLE = {"marker": "*", "color": "tab:red", "linestyle": "none", "markersize": 6}
REFERENCE_STYLE = {"color": "grey", "linewidth": 0.8}  # thin grey guide lines: zero, paper values
FIGURE_SIZE_IN = (6.0, 4.2)
MIN_TICK_RATIO = 1.4  # a photo's alpha is ticked only this far (as a factor) from every other tick
PAPER_VOID_EXPONENT = 2.37


@dataclass(frozen=True)
class ReportFigure:
    """A figure of the report: a file stem, its paper counterpart, a caption and the drawing."""

    stem: str
    paper_figure: str
    title: str
    caption: str
    figure: Figure


def _new_figure(rows=1):
    figure = Figure(figsize=(FIGURE_SIZE_IN[0], FIGURE_SIZE_IN[1] * (1 + 0.55 * (rows - 1))), dpi=150,
                    layout="constrained")
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return figure, axes


def _errorbar(axes, curve, x, style, label):
    """Plot a :func:`mean_curve` with standard-error bars (none where they are unknown)."""
    error = curve["error"].fillna(0.0).to_numpy(float)
    axes.errorbar(curve[x], curve["mean"], yerr=error, label=label, capsize=2, elinewidth=0.8, **style)


def _labels(selection):
    """Legend labels of the photos and piles side by side, with their counts."""
    exp_label = sim_label = None
    if selection.exp_alpha is not None:
        exp_label = f"experiment (α ≈ {selection.exp_alpha:g}, {len(selection.exp_samples)} photos)"
    if selection.sim_alpha is not None:
        sim_label = f"simulation (α = {selection.sim_alpha:g}, {len(selection.sim_samples)} piles)"
    return exp_label, sim_label


def _side_by_side(selection, curve, x, y):
    """Mean curves of the photos and of the piles side by side, with their styles and labels."""
    exp_label, sim_label = _labels(selection)
    pairs = []
    if selection.exp_samples:
        pairs.append((mean_curve(selection.exp_samples, curve, x, y), EXPERIMENT_STYLE, exp_label))
    if selection.sim_samples:
        pairs.append((mean_curve(selection.sim_samples, curve, x, y), SIMULATION_STYLE, sim_label))
    return pairs


def _side_by_side_figure(selection, curve, x, y):
    """A figure of the :func:`_side_by_side` mean curves with error bars: ``(figure, axes, pairs)``, or None
    when neither input has the curve."""
    pairs = _side_by_side(selection, curve, x, y)
    if not pairs:
        return None
    figure, (axes,) = _new_figure()
    for mean, style, label in pairs:
        _errorbar(axes, mean, x, style, label)
    return figure, axes, pairs


def figure_angle_distribution(selection):
    """Paper Fig. 3: P(theta) of experiment and simulation."""
    drawn = _side_by_side_figure(selection, "angle_distribution", "theta_deg", "P_per_rad")
    if drawn is None:
        return None
    figure, axes, _ = drawn
    axes.axhline(1 / np.pi, linestyle=":", label="isotropic, 1/π", **REFERENCE_STYLE)
    axes.set_xlabel("rod angle θ from horizontal (degrees)")
    axes.set_ylabel("P(θ) (per radian)")
    axes.set_xlim(-90, 90)
    axes.set_xticks(np.arange(-90, 91, 30))
    axes.legend(fontsize=8)
    caption = ("Angular distribution P(θ) of rods, normalised to 1 over the half turn, mean over piles (photos) "
               "with standard-error bars. θ = 0 is horizontal. Paper: both peak at θ = 0, the simulation more "
               "strongly.")
    return ReportFigure("fig1_angle_distribution", "Fig. 3", "Angular distribution P(θ)", caption, figure)


def figure_order_vs_height(selection):
    """Paper Fig. 4: Q_h(h) against h / L."""
    drawn = _side_by_side_figure(selection, "order_vs_height", "h_L", "Q_h")
    if drawn is None:
        return None
    figure, axes, _ = drawn
    axes.axhline(0.0, linestyle=":", **REFERENCE_STYLE)
    axes.axvline(1.0, linestyle="--", label="h = L", **REFERENCE_STYLE)
    axes.set_xlabel("height of rod centre h / L")
    axes.set_ylabel("order parameter Q_h(h) = ⟨cos 2θ⟩ at height h")
    axes.set_ylim(-1.05, 1.05)
    axes.legend(fontsize=8)
    caption = ("Orientational order Q_h of rods whose centres lie at height h, against h / L, mean over piles "
               "(photos) with standard-error bars. Paper: Q_h = 1 on the floor in the experiment and settles "
               "to its bulk value within one rod length.")
    return ReportFigure("fig2_order_vs_height", "Fig. 4", "Order parameter against height", caption, figure)


def figure_void_distribution(selection, void_fits):
    """Paper Fig. 5: V(A) against A / L^2, log-log, with the fitted power laws.

    ``void_fits`` maps ``"experiment"`` / ``"simulation"`` to the
    :class:`~rodvision.measures.powerlaw.PowerLawFit` of the pooled voids (or None).
    """
    from rodvision.measures.voids import void_distribution

    groups = [("experiment", selection.exp_samples, EXPERIMENT_STYLE),
              ("simulation", selection.sim_samples, SIMULATION_STYLE)]
    exp_label, sim_label = _labels(selection)
    labels = {"experiment": exp_label, "simulation": sim_label}
    figure, (axes,) = _new_figure()
    drawn = False
    anchor = None  # start of the first fitted line: where the paper's slope is drawn from
    for kind, samples, style in groups:
        areas_L2 = pooled_void_areas_L2(samples)
        if areas_L2.size == 0:
            continue
        distribution = void_distribution(areas_L2)
        shown = distribution[distribution["count"] > 0]
        axes.plot(shown["area_L2"], shown["V_percent_per_L2"], label=f"{labels[kind]}, {areas_L2.size} voids", **style)
        fit = void_fits.get(kind)
        if fit is not None:
            area = np.geomspace(fit.xmin, areas_L2.max(), 50)
            # the fitted density above x_min, as percent of all voids per unit A / L^2
            density = 100.0 * fit.n_tail / fit.n_total * (fit.exponent - 1.0) / fit.xmin * (area / fit.xmin) ** (-fit.exponent)
            axes.plot(area, density, color=style["color"], linewidth=1.0,
                      label=f"power law fit, β = {fit.exponent:.2f} ± {fit.exponent_err:.2f} (A ≥ {fit.xmin:.2g} L²)")
            anchor = anchor or (area, density[0])
        drawn = True
    if not drawn:
        return None
    if anchor is not None:
        area, start = anchor
        axes.plot(area, start * (area / area[0]) ** (-PAPER_VOID_EXPONENT), color="grey", linewidth=1.0,
                  linestyle=":", label=f"slope of the paper's experiment, β = {PAPER_VOID_EXPONENT}")
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("void area A / L²")
    axes.set_ylabel("V(A) (% of voids per unit A / L²)")
    axes.legend(fontsize=7)
    caption = ("Void distribution function V(A): voids of all piles (photos) pooled, in logarithmic bins, as a "
               "percentage of all voids per unit area in L². Lines: maximum-likelihood power-law fits of the "
               "pooled void areas above the fitted lower cut-off (Clauset et al.; ± its asymptotic error), and "
               "the paper's slope for comparison. Paper: the experiment falls "
               "as A^−2.37±0.05; the simulation (α = 20) falls similarly but not as a power law.")
    return ReportFigure("fig3_void_distribution", "Fig. 5", "Void distribution V(A)", caption, figure)


def figure_orientational_correlation(selection):
    """Paper Fig. 6: Q~(r / L) of experiment and simulation with the analytic uniform-angle curve."""
    from rodvision.measures.analytic import analytic_correlation

    drawn = _side_by_side_figure(selection, "orientational_correlation", "r_L", "Q_tilde")
    if drawn is None:
        return None
    figure, axes, pairs = drawn
    alpha_line = selection.exp_alpha if selection.exp_alpha is not None else selection.sim_alpha
    r_L = np.linspace(0.0, float(max(curve["r_L"].max() for curve, _, _ in pairs)), 121)
    axes.plot(r_L, analytic_correlation(r_L, alpha_line), color="tab:blue", linewidth=1.2,
              label=f"all allowed angles equally likely (α = {alpha_line:g})")
    for r_dashed in (0.5, 1.0):
        axes.axvline(r_dashed, linestyle="--", **REFERENCE_STYLE)
    axes.axhline(0.0, linestyle=":", **REFERENCE_STYLE)
    axes.set_xlabel("centre separation r / L")
    axes.set_ylabel("Q̃(r) = ⟨cos 2Δθ⟩")
    axes.legend(fontsize=8)
    caption = ("Orientational correlation Q̃ of rod pairs whose centres are r apart, against r / L, mean over "
               "piles (photos) with standard-error bars. Line: the analytic Q̃ of rods taking every "
               "non-overlapping angle with equal probability. Dashed: r / L = 0.5 and 1, where the paper sees "
               "enhanced alignment. Paper: both settle within two rod lengths, at Q̃∞ = 0.16 (experiment) and "
               "0.53 (simulation).")
    return ReportFigure("fig4_orientational_correlation", "Fig. 6", "Orientational correlation Q̃(r / L)", caption,
                        figure)


def figure_normalised_correlation(selection):
    """Paper Fig. 7: normalised Q~ for every simulated aspect ratio and the experiment."""
    simulation = selection.simulation
    curves = [(alpha, mean_curve(simulation.at_alpha(alpha), "orientational_correlation", "r_L",
                                 "Q_tilde_normalised")) for alpha in simulation.alphas]
    if not curves and not selection.exp_samples:
        return None
    figure, (axes,) = _new_figure()
    colours = _alpha_colours(simulation.alphas)
    for alpha, curve in curves:
        axes.plot(curve["r_L"], curve["mean"], marker="*", markersize=4, linewidth=0.8, color=colours[alpha],
                  label=f"simulation α = {alpha:g} ({len(simulation.at_alpha(alpha))} piles)")
    if selection.exp_samples:
        curve = mean_curve(selection.exp_samples, "orientational_correlation", "r_L", "Q_tilde_normalised")
        _errorbar(axes, curve, "r_L", EXPERIMENT_STYLE, _labels(selection)[0])
    axes.axhline(0.0, linestyle=":", **REFERENCE_STYLE)
    axes.axhline(CORRELATION_THRESHOLD, linestyle="--",
                 label=f"{CORRELATION_THRESHOLD:g}: read-off of the correlation length", **REFERENCE_STYLE)
    axes.set_xlabel("centre separation r / L")
    axes.set_ylabel("(Q̃ − Q̃∞) / (1 − Q̃∞)")
    axes.legend(fontsize=7)
    caption = ("Orientational correlation normalised by its asymptote Q̃∞ (computed from each pile's P(θ)), for "
               "every simulated aspect ratio and the experiment; mean over piles (photos). The correlation length "
               "of the table is where the curve last falls below the dashed line. Paper: all curves lie close "
               "together and reach 0 within two rod lengths.")
    return ReportFigure("fig5_normalised_correlation", "Fig. 7", "Normalised orientational correlation", caption,
                        figure)


def figure_contact_and_order(selection):
    """Paper Fig. 8: contact number (top) and Q (bottom) against alpha; photos at their alphas."""
    experiment, simulation = selection.experiment, selection.simulation
    figure, (top, bottom) = _new_figure(rows=2)
    panels = ((top, "contact_number", "contact number ⟨c⟩", 3.2, "paper: asymptote ⟨c⟩ ≈ 3.2 from α = 50"),
              (bottom, "Q", "order parameter Q", 0.3, "paper: asymptote Q ≈ 0.3"))
    for axes, key, label, paper_value, paper_label in panels:
        for source, style in ((simulation, SIMULATION_STYLE), (experiment, EXPERIMENT_STYLE)):
            _scalar_points(axes, source, key, style)
        axes.axhline(paper_value, linestyle="--", label=paper_label, **REFERENCE_STYLE)
        axes.set_ylabel(label)
        axes.legend(fontsize=8)
    _alpha_axis(bottom, simulation.alphas, experiment.alphas)
    bottom.set_xlabel("aspect ratio α = L / D")
    caption = ("Top: contact number ⟨c⟩ (mean number of rods touching a rod in the bulk) against aspect ratio. "
               "Bottom: order parameter Q = ⟨cos 2θ⟩ against aspect ratio. Points: mean over piles (photos) with "
               "standard-error bars. Dashed: the paper's asymptotes.")
    return ReportFigure("fig6_contact_and_order_vs_alpha", "Fig. 8", "Contact number and order against α", caption,
                        figure)


def figure_number_density(selection, rcm_constant):
    """Paper Fig. 9: N(L) L^2 against L with the random contact model's prediction.

    ``rcm_constant`` is our C = pi <c> (an :class:`~rodvision.report.stats.Estimate`) or None.
    """
    experiment, simulation = selection.experiment, selection.simulation
    if not (experiment.samples or simulation.samples):
        return None
    figure, (axes,) = _new_figure()
    for source, style in ((simulation, SIMULATION_STYLE), (experiment, EXPERIMENT_STYLE)):
        _scalar_points(axes, source, "number_density_L2", style)
    axes.axhline(10.0, color="grey", linewidth=1.0, linestyle="--", label="random contact model, paper: C = 10")
    if rcm_constant is not None and rcm_constant.is_measured:
        axes.axhline(rcm_constant.value, color="tab:blue", linewidth=1.0,
                     label=f"random contact model with our ⟨c⟩ (α ≥ 50): C = π⟨c⟩ = {rcm_constant.value:.1f}")
    _alpha_axis(axes, simulation.alphas, experiment.alphas)
    axes.set_xlabel("rod length L (in rod diameters D, so L = α)")
    axes.set_ylabel("number density × L², N(L) L²")
    axes.legend(fontsize=8)
    caption = ("Number density N (rod centres per unit area in the bulk of the pile) times L², against rod "
               "length L, mean over piles (photos) with standard-error bars. Lines: the random contact model "
               "N = 2⟨c⟩ / A_excl with A_excl = (2/π) L², i.e. N L² = π⟨c⟩. Paper: N L² tends to a constant at "
               "large L, above the model's C = 10.")
    return ReportFigure("fig7_number_density", "Fig. 9", "Number density against rod length", caption, figure)


def figure_study(study, knob):
    """Each measure of a sensitivity study against alpha, one line per setting of ``knob`` and the
    baseline, with the 95 % interval of each cell's mean over its piles as error bars."""
    from rodsim.study import BASELINE
    from rodvision.report.study import MEASURE_LABELS

    measures = [measure for measure in study.measures if not study.cells(knob, measure).empty]
    if not measures:
        return None
    columns = 2 if len(measures) > 1 else 1
    rows = -(-len(measures) // columns)
    figure = Figure(figsize=(FIGURE_SIZE_IN[0] * (1 + 0.6 * (columns - 1)), 2.3 * rows + 0.6), dpi=150,
                    layout="constrained")
    grid = figure.subplots(rows, columns, sharex=True, squeeze=False)
    settings = list(dict.fromkeys(zip(study.summary["knob"], study.summary["value"])))
    settings = [setting for setting in settings if setting[0] in (BASELINE, knob)]
    colours = _alpha_colours(list(range(len(settings))))
    alphas = sorted(study.summary["alpha"].unique())
    for index, measure in enumerate(measures):
        axes = grid[index // columns, index % columns]
        cells = study.cells(knob, measure)
        for number, (setting_knob, value) in enumerate(settings):
            cell = cells[(cells["knob"] == setting_knob) & (cells["value"] == value)]
            if cell.empty:
                continue
            lower = np.nan_to_num(cell["mean"] - cell["ci_lo"])
            upper = np.nan_to_num(cell["ci_hi"] - cell["mean"])
            style = {"color": "black", "marker": "s"} if setting_knob == BASELINE else {"color": colours[number], "marker": "o"}
            label = f"baseline ({value})" if setting_knob == BASELINE else f"{knob} = {value}"
            axes.errorbar(cell["alpha"], cell["mean"], yerr=[lower, upper], capsize=2, markersize=3, linewidth=0.9,
                          elinewidth=0.7, label=label, **style)
        axes.set_ylabel(MEASURE_LABELS.get(measure, measure), fontsize=8)
        _alpha_axis(axes, alphas)
    for axes in grid.ravel()[len(measures):]:
        axes.set_visible(False)
    grid[0, 0].legend(fontsize=7)
    for axes in grid[-1]:
        axes.set_xlabel("aspect ratio α = L / D")
    caption = (f"Each measure against aspect ratio with {knob} varied and every other choice the preset's "
               f"(black squares: the baseline). Points: mean over a cell's piles; bars: its 95 % interval "
               "(Student's t over the piles).")
    return ReportFigure(f"study_{knob}", None, f"Sensitivity study: {knob}", caption, figure)


def _scalar_points(axes, source, key, style):
    """Plot one scalar measure of a source against alpha: mean over samples with standard errors."""
    points = _scalar_by_alpha(source, key)
    if points:
        alpha, mean, error = np.array(points).T
        unit = "piles" if source.kind == "simulation" else "photos"
        axes.errorbar(alpha, mean, yerr=np.nan_to_num(error), capsize=2, label=f"{source.kind} (mean over {unit})",
                      **style)


def _alpha_axis(axes, alphas, extra_alphas=()):
    """A logarithmic alpha axis ticked at the aspect ratios shown, in plain numbers.

    Every one of ``alphas`` (the sweep's) gets a tick; one of ``extra_alphas`` (the photos') only
    where it is at least ``MIN_TICK_RATIO`` from every other tick, so labels never overlap.
    """
    from matplotlib.ticker import FixedLocator, NullLocator

    axes.set_xscale("log")
    ticks = sorted(set(alphas))
    for extra in sorted(set(extra_alphas)):
        if all(max(extra, tick) / min(extra, tick) >= MIN_TICK_RATIO for tick in ticks):
            ticks = sorted(ticks + [extra])
    if ticks:
        axes.xaxis.set_major_locator(FixedLocator(ticks))
        axes.xaxis.set_minor_locator(NullLocator())
        axes.set_xticklabels([f"{tick:.4g}" for tick in ticks])
        shown = ticks + list(extra_alphas)
        axes.set_xlim(min(shown) / 1.3, max(shown) * 1.3)


def _scalar_by_alpha(source, key):
    """``(alpha, mean, standard error)`` of one scalar measure for each alpha of a source."""
    from rodvision.report.stats import mean_estimate

    points = []
    for alpha in source.alphas:
        estimate = mean_estimate([sample.measures.scalars.get(key, np.nan) for sample in source.at_alpha(alpha)])
        if estimate.is_measured:
            points.append((alpha, estimate.value, estimate.error))
    return points


def _alpha_colours(alphas):
    """A colour per aspect ratio, from short (light) to long (dark)."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return {alpha: cmap(0.9 * i / max(len(alphas) - 1, 1)) for i, alpha in enumerate(alphas)}
