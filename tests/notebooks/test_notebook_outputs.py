"""What the executed notebooks wrote, against independent expectations.

These replace the outputs nbval used to compare verbatim (issue 13): the
notebooks run under nbval first (their datasets land in the test run's
output folder, undamaged case, quick profile), then these tests read the
datasets and check them against the parameters' targets, the click-error
model, the record's frequency resolution and the truth — never against
numbers the code recorded about itself. Run alone, they run the undamaged
quick case through the batch first.
"""
import numpy as np
import pytest

from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.io.paths import case_dir
from trussnb.model.structure import node_number

pytestmark = [pytest.mark.after_notebooks,
              pytest.mark.slow]   # alone, they run the undamaged quick case first
CASE, PROFILE = "undamaged", "quick"


@pytest.fixture(scope="module")
def run():
    folder = case_dir(CASE, PROFILE)
    if not all(case_file(folder, k).exists() for k in ("table4", "twin", "table3")):
        from trussnb.run.batch import run_batch

        summaries, _, _ = run_batch([CASE], PROFILE, report=False, progress=False,
                                    log=lambda *a: None)
        assert summaries[0].status == "passed", summaries
    return {"folder": folder, "params": load_params(CASE, PROFILE),
            "open": lambda key: cv.open_dataset(case_file(folder, key))}


def test_00_the_ambient_response_meets_its_targets(run):
    """SPEC §2: forces scaled to 1 mm RMS vertical at mid-span and a top-chord
    lateral/vertical RMS ratio of 0.4, whatever the record length."""
    p, d = run["params"], run["open"]("truth").displacement
    rms_z = float(d.sel(node=node_number("bottom", "near", 7), component="z").std())
    rms_y = float(d.sel(node=node_number("top", "near", 7), component="y").std())
    assert rms_z == pytest.approx(p["excitation.rms_vertical_m"], rel=0.01)
    assert rms_y / rms_z == pytest.approx(p["excitation.lateral_ratio"], rel=0.01)


def test_01_reprojection_error_is_the_click_error(run):
    """An axis-wise scaled (as-built) truss is still a projective image of the
    nominal one, so the DLT's residual is the clicks' error: σ (2 px of a
    1920-wide image, scaled) times √(1 − 11 / 2n) for n points, within the
    scatter of n clicks."""
    p, cal = run["params"], run["open"]("calibration")
    sigma = p["picking.click_sigma_px"] * cal.attrs["image_width"] / 1920
    n = cal.sizes["point"]
    rms = float(np.sqrt(np.mean(cal.reprojection_error.values ** 2)))
    assert 0.5 * sigma * np.sqrt(1 - 11 / (2 * n)) < rms < 1.6 * sigma


def test_02_ga_lowers_eq5_within_its_bounds(run):
    p, g = run["params"], run["open"]("ga_refinement")
    bound = p["calibration.ga_bound_px"] * g.attrs["image_width"] / 1920
    assert g.attrs["eq5_final_m"] < g.attrs["eq5_initial_m"]
    assert float(np.abs(g.refined_uv - g.picked_uv).max()) <= bound + 1e-9
    assert np.all(np.diff(g.eq5_best.values) <= 1e-15)   # elitist: never worse


def test_04_conversions_measure_the_motion(run):
    """Against the truth: every conversion's error is well below the motion it
    measures; the modal expansion (which sees the out-of-plane motion) beats plain
    INV on the undamaged reference. The quick GA (8 × 4) may keep the nominal
    geometry, so the proposed method is asked for no worse than INV (``<=``), and
    for what holds whatever the GA's luck: its Eq. 10 objective never rises
    (elitist), and a one-point conversion stays above the tracking-noise floor."""
    t3, opt = run["open"]("table3"), run["open"]("geometry_optimisation")
    disp, truth = run["open"]("displacement"), run["open"]("truth")
    true = truth.displacement.sel(node=disp.node.values).values[..., [0, 2]]
    motion = float(np.std(true, axis=0).mean())
    err = dict(zip(t3.conversion.values, t3.error_std.values))
    assert all(e < 0.5 * motion for e in err.values()), (err, motion)
    assert err["OPTME_MX"] < err["OPTME_INV"] and err["proposed"] <= err["OPTME_INV"]
    assert float(opt.error_optimised) <= float(opt.error_initial)
    assert opt.attrs["eq10_final_m"] <= opt.attrs["eq10_initial_m"]
    assert np.all(np.diff(opt.eq10_best.values) <= 1e-15)
    # INV maps each point's own pixels: the tracking noise through its metres per pixel
    # is a floor it cannot beat by much (its geometry error only adds)
    assert err["OPTME_INV"] >= 0.85 * float(t3.floor), (err["OPTME_INV"], float(t3.floor))
    # the error std Table 3 stores is the per-node std of (estimate − truth), x and z
    e = disp.displacement.sel(conversion="OPTME_INV").values[..., [0, 2]] - true
    assert err["OPTME_INV"] == pytest.approx(float(np.nanmean(np.nanstd(e, axis=0))))


def test_04_the_stored_floor_is_the_tracking_error_through_the_true_metres_per_pixel(run):
    """Table 3's floor against an independent one: the measured tracking error per
    sensor and axis times the *true* camera's metres per pixel at the sensor's true
    position (depth along the optical axis over the focal length, a pinhole's), within
    2 % (the floor itself uses the DLT of the clicked points). The DLT is fitted to the
    nominal coordinates, so it measures nominal metres: a true metre over the as-built
    factor of its axis (x: longitudinal, z: vertical)."""
    from trussnb.evaluate.truth import true_camera
    from trussnb.synth.world import as_built_scale
    from trussnb.model.structure import build_truss

    t3 = run["open"]("table3")
    cam = true_camera(run["folder"])
    nodes = run["open"]("tracking").node.values
    X = build_truss(as_built_scale(run["params"])).xyz[nodes - 1]
    _, depth = cam.project(X)
    f = float(np.mean([cam.K[0, 0], cam.K[1, 1]]))
    scale = np.array(as_built_scale(run["params"]))[[0, 2]]
    expected = t3.tracking_error_px.values * (depth / f)[:, None] / scale   # x: u, z: v
    assert float(t3.floor) == pytest.approx(float(np.nanmean(expected)), rel=0.02)
    ratio = t3.floor_ratio.values
    np.testing.assert_allclose(ratio, t3.error_std.values / float(t3.floor))


def test_05_fdd_finds_each_vertical_mode_within_one_line_of_the_fe_value(run):
    """The camera's FDD peaks lie within one spectral line (fs / nperseg) of the
    as-built FE model's exact frequencies, on the truth's lines, and its V1
    shape matches the truth's."""
    t4, modal = run["open"]("table4"), run["open"]("modal_id")
    line = modal.attrs["fs"] / modal.attrs["nperseg"]
    f = t4.camera_frequency_fdd.isel(record=-1).values
    assert np.all(np.abs(f - t4.fe_frequency.values) <= line), (f, t4.fe_frequency.values)
    np.testing.assert_array_equal(f, t4.truth_frequency_fdd.isel(record=-1).values)
    assert float(t4.mac.isel(record=-1, mode=0)) > 0.95
    assert np.nanmin(t4.correlation.values) > 0.9            # Eq. 12 at every sensor


def test_06_the_tuned_twin_matches_the_camera(run):
    """Eq. 13's optimum reproduces the identified frequencies within 2 %
    (the grid spans E, G, ρ factors of 0.95–1.2) and is no worse than the
    untuned twin in frequency."""
    tw = run["open"]("twin")
    rel = np.abs(tw.tuned_frequency.values / tw.experiment_frequency.values - 1)
    rel0 = np.abs(tw.initial_frequency.values / tw.experiment_frequency.values - 1)
    assert np.all(rel < 0.02), rel
    assert rel.mean() < rel0.mean()


def test_07_the_report_gathers_the_saved_rows(run):
    from trussnb.evaluate import report

    t3 = report.table3_table(PROFILE, [CASE])
    saved = run["open"]("table3")
    ours = t3.xs("ours", axis=1, level=1).loc[CASE]
    np.testing.assert_allclose(ours["proposed"],
                               1e4 * float(saved.error_std.sel(conversion="proposed")))
