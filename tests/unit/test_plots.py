"""The figures (trussnb.plots): what each draws holds the numbers it was given, in the
units its labels say (the localisation figure and the empty-slice case are in
tests/unit/evaluate/test_report.py)."""
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
import xarray as xr
from matplotlib.collections import LineCollection
from matplotlib.patches import Rectangle

from trussnb import plots


@pytest.fixture(autouse=True)
def _agg():
    """Agg here whatever an earlier test left (the picking widget's test uses ipympl)."""
    old = plt.get_backend()
    plt.switch_backend("Agg")
    yield
    plt.close("all")
    plt.switch_backend(old)


def _bars(ax):
    return [p for p in ax.patches if isinstance(p, Rectangle) and p.get_width() > 0]


def test_the_convergence_line_is_the_history_per_generation_in_mm():
    history = np.array([4e-3, 2.5e-3, 2e-3, 1.9e-3])
    fig = plots.plot_convergence(history)
    (line,) = fig.axes[0].get_lines()
    np.testing.assert_array_equal(line.get_xdata(), [1, 2, 3, 4])
    np.testing.assert_allclose(line.get_ydata(), [4.0, 2.5, 2.0, 1.9])
    assert fig.axes[0].get_ylabel() == "RMS back-projection error [mm]"


def test_node_error_bars_are_the_mean_of_x_and_z_in_mm():
    before = np.array([[1e-4, 3e-4], [2e-4, np.nan], [np.nan, np.nan]])
    after = np.array([[1e-5, 1e-5], [4e-5, 2e-5], [np.nan, np.nan]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no empty-slice warning either
        fig = plots.plot_node_errors(before, after, ["S1", "S2", "S3"])
    heights = [b.get_height() for b in _bars(fig.axes[0])]
    np.testing.assert_allclose(heights, [0.2, 0.2, np.nan, 0.01, 0.03, np.nan])
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["S1", "S2", "S3"]


def test_the_psd_figure_puts_a_sinusoids_power_at_its_frequency():
    fs, f0, a = 120.0, 12.5, 2e-3
    t = np.arange(4096) / fs
    truth = a * np.sin(2 * np.pi * f0 * t)
    est = truth + 1e-5 * np.random.default_rng(0).standard_normal(t.size)
    fig = plots.plot_psd_compare(t, truth, est, nperseg=512, fe_frequencies=[8.0, 27.0],
                                 intervals=[(12.0, 13.0), (np.nan, np.nan)])
    ax = fig.axes[0]
    psd_truth, psd_est, *vlines = ax.get_lines()
    f, p = psd_truth.get_xdata(), psd_truth.get_ydata()
    assert f[np.argmax(p)] == pytest.approx(f0, abs=fs / 512)
    assert np.sum(p) * (f[1] - f[0]) == pytest.approx(a ** 2 / 2, rel=0.01)    # Parseval
    assert [ln.get_xdata()[0] for ln in vlines] == [8.0, 27.0]
    spans = [p for p in ax.patches]
    assert len(spans) == 1                              # the NaN interval is not drawn
    lo, hi = np.sort(spans[0].get_path().transformed(spans[0].get_patch_transform())
                     .vertices[:, 0])[[0, -1]]
    assert (lo, hi) == (12.0, 13.0)


def test_the_twin_comparison_plots_each_modes_frequencies_per_case():
    cases = ["undamaged", "damage01"]
    truth = np.array([[8.3, 27.2, 57.4], [8.1, 27.0, 57.0]])
    camera, twin = truth + 0.05, truth - 0.02
    ci = np.stack([camera - 0.1, camera + 0.1], axis=-1)
    fig = plots.plot_twin_comparison(cases, truth, camera, twin, camera_ci=ci)
    assert len(fig.axes) == 3
    for k, ax in enumerate(fig.axes):
        got = {ln.get_label(): ln.get_ydata() for ln in ax.get_lines()}
        np.testing.assert_allclose(got["truth (same estimator)"], truth[:, k])
        np.testing.assert_allclose(got["camera"], camera[:, k])
        np.testing.assert_allclose(got["tuned twin, damaged"], twin[:, k])
        (bars,) = [c for c in ax.collections if isinstance(c, LineCollection)]
        segs = np.array(bars.get_segments())                  # (case, 2 ends, x/y)
        np.testing.assert_allclose(segs[:, :, 1], ci[:, k])


def test_the_heatmap_shows_one_minus_rho_and_marks_a_missing_sensor():
    rho = xr.DataArray(np.array([[0.999, 0.95], [np.nan, 0.9]]), dims=("case", "point"),
                       coords={"case": ["undamaged", "damage01"], "point": ["S1", "S2"]})
    fig = plots.plot_correlation_heatmap(rho)
    ax = fig.axes[0]
    np.testing.assert_allclose(ax.get_images()[0].get_array(), 1 - rho.values)
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == ["0.900", "0.950", "0.999", "n/a"]
    assert "n/a: no measurement" in ax.get_title()


def test_table3_bars_are_the_mean_of_our_cases_and_the_papers_printed_ones():
    methods = ["OPTME_INV", "proposed"]
    cols = pd.MultiIndex.from_product([methods, ["ours", "paper"]])
    body = pd.DataFrame([[2.0, 1.8, 1.0, 0.9], [3.0, np.nan, 2.0, np.nan]],
                        index=["undamaged", "damage01"], columns=cols)
    table = pd.concat([body, body.mean().to_frame("mean").T])
    fig = plots.plot_table3(table, floor=0.4)
    ax = fig.axes[0]
    heights = [b.get_height() for b in _bars(ax)]
    np.testing.assert_allclose(heights, [2.5, 1.5, 1.8, 0.9])  # ours (2 cases), paper (1)
    (floor,) = [ln for ln in ax.get_lines() if "floor" in ln.get_label()]
    np.testing.assert_allclose(floor.get_ydata(), [0.4, 0.4])


def test_mode_shapes_are_drawn_with_the_second_sources_sign_aligned():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(2, 16))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    fig = plots.plot_mode_shapes(a, -a, [f"S{k}" for k in range(1, 17)], macs=[1.0, 1.0])
    for k, ax in enumerate(fig.axes):
        lines = ax.get_lines()[:4]              # bottom: a, b; top: a, b
        np.testing.assert_allclose(lines[0].get_ydata(), a[k, :8])
        np.testing.assert_allclose(lines[1].get_ydata(), a[k, :8])     # -a flipped back
        np.testing.assert_allclose(lines[3].get_ydata(), a[k, 8:])
        np.testing.assert_array_equal(lines[0].get_xdata(), np.arange(3, 11))
        assert ax.get_title() == f"mode {k + 1}, MAC 1.000"


def test_the_stabilisation_diagram_draws_each_pole_at_its_frequency_and_order():
    """Black: the poles of the modes; blue rings: stable ones in none; grey crosses: the
    rest; a dashed line at each mode; s1 of the CSD on the second axis as given."""
    from types import SimpleNamespace

    poles = SimpleNamespace(frequency=np.array([1.0, 2.0, 1.01, 3.0, 1.0]),
                            order=np.array([2, 2, 4, 4, 6]),
                            stable=np.array([False, False, True, True, True]),
                            physical=np.array([True, True, True, True, True]),
                            orders=np.array([2, 4, 6]), fs=10.0, block_rows=4)
    modes = [SimpleNamespace(frequency=1.005, damping=0.02)]
    res = SimpleNamespace(poles=poles, modes=modes, labels=np.array([-1, -1, 0, -1, 0]))
    f = np.linspace(0, 5, 11)
    S = np.column_stack([np.linspace(1, 2, 11), np.linspace(0.1, 0.2, 11)])
    fig = plots.plot_stabilisation(res, f, S)
    ax, ax2 = fig.axes
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    grey, blue, black = (lines["unstable or not physical"], lines["stable"],
                         lines["stable, in a mode"])
    np.testing.assert_array_equal(np.c_[grey.get_xdata(), grey.get_ydata()], [[1, 2], [2, 2]])
    np.testing.assert_array_equal(np.c_[blue.get_xdata(), blue.get_ydata()], [[3, 4]])
    np.testing.assert_array_equal(np.c_[black.get_xdata(), black.get_ydata()],
                                  [[1.01, 4], [1.0, 6]])
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert [ln.get_xdata()[0] for ln in dashed] == [1.005]
    assert "1.005 Hz, 2.00 %" in ax.texts[0].get_text()
    np.testing.assert_array_equal(ax2.get_lines()[0].get_ydata(), S[:, 0])
    assert ax.get_xlim() == (0.0, 5.0) and ax.get_ylabel() == "model order"
