"""A field-world case written end to end by stage 00 (short), and its static scene points.

The field world's data path had no test that writes a case: a boolean attribute
netCDF cannot hold made every field case fail in stage 00 on main (2ead71a)."""
import csv

import numpy as np
import pytest

from trussnb.io import conventions as cv
from trussnb.io.params import load_params
from trussnb.io.video import VideoReader
from trussnb.synth import field
from trussnb.synth.camera import camera_from_params
from trussnb.synth.pbgm import generate_case
from trussnb.synth.world import case_model

pytestmark = pytest.mark.slow   # a field-world case rendered by stage 00, stage 01 on it


def _short(**extra):
    return load_params("undamaged", "quick", world="field").replace(
        **{"video.duration_s": 0.25, **extra})


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    out = tmp_path_factory.mktemp("field") / "undamaged"
    return generate_case(_short(), out, jobs=1, progress=False)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_a_field_case_is_written_and_reads_back(case):
    truth = cv.open_dataset(case["truth"])
    assert truth.attrs["world"] == "field" and truth.attrs["lateral_forces"] in (0, 1)
    ref = cv.open_dataset(case["reference_displacement"])
    assert "sensor_time" in ref.dims and ref.sizes["sensor"] == 3
    with VideoReader(case["video"]) as v:
        assert v.n_frames == truth.sizes["time"] == 30
    rows = _rows(case["fixed_points"])
    assert [r["label"] for r in rows] == [f"F{k}" for k in range(1, 11)]
    assert set(rows[0]) == {"label", "u", "v"}          # static points have no coordinates


def test_the_clicked_static_points_are_where_the_scene_puts_them(case):
    """Clicks within 4 σ of the click error (2 px of a 1920-wide image) of the static
    corners' image positions at the first frame."""
    p = _short()
    built = case_model(p, as_built=True)
    truth, motion, record = field.field_truth(p, built)
    r = field.field_renderer(p, built.model.truss, camera_from_params(p), motion, record)
    true = r.static_image_points(float(truth.time.values[0]))
    rows = _rows(case["fixed_points"])
    clicked = np.array([[float(x["u"]), float(x["v"])] for x in rows])
    sigma = p["picking.click_sigma_px"] * p["video.width"] / 1920
    err = np.linalg.norm(clicked - true, axis=1)
    assert err.max() < 4 * sigma * np.sqrt(2) and err.mean() > 0.1 * sigma  # clicks, not truth


def test_static_points_move_with_the_rendered_background_under_a_camera_rotation():
    """The image of the static scene, rendered with a large known camera rotation (ego
    jitter 100 × the field's, lens, rolling shutter and noise off), moves as
    static_image_points says: the sign's patch matched between two instants by
    subset matching (IC-GN, an independent measurement of the rendered pixels)
    against the predicted shift, within 0.02 px."""
    from scipy import ndimage

    from trussnb.method.dic import ReferenceSubset, match_subset

    p = _short(**{"site.ego_jitter_rms_rad": 3.0e-3, "site.lens": "none",
                  "site.readout_s": 0.0, "site.exposure_s": 0.0, "site.noise": "gaussian",
                  "site.illumination": False, "video.noise_sigma": 0.0})
    built = case_model(p, as_built=True)
    truth, motion, record = field.field_truth(p, built)
    r = field.field_renderer(p, built.model.truss, camera_from_params(p), motion, record)
    t = truth.time.values
    pts = r.static_image_points(float(t[0]))
    sign = pts[:4].mean(0)                       # the sign's centre: letters, a border
    ref = ReferenceSubset(r.render_float_at(float(t[0]), motion), sign, 29)
    moved = []
    for k in (8, 20, 29):
        b = r.render_float_at(float(t[k]), motion)
        m = match_subset(ref, ndimage.spline_filter(b.astype(float), order=3))
        # a point's shift under the rotation (the sign is small: its centre's shift)
        shift = r.static_image_points(float(t[k]), r.static_points[:4].mean(0)[None])[0] \
            - r.static_image_points(float(t[0]), r.static_points[:4].mean(0)[None])[0]
        got = np.array([m.p[0] + m.p[1] * ref.offset[0] + m.p[2] * ref.offset[1],
                        m.p[3] + m.p[4] * ref.offset[0] + m.p[5] * ref.offset[1]])
        moved.append(np.hypot(*shift))
        assert m.converged and np.hypot(*(got - shift)) < 0.02, (k, got, shift)
    assert max(moved) > 0.5                     # the rotation moved the scene by > 0.5 px


def test_stage_01_calibrates_the_lens_from_the_cases_target_and_says_the_points_cannot(case):
    """The field case's lens_target (a checkerboard through the standard lens, k1 -0.03)
    gives k1 within 20 % at 640 x 360; the 20 clicked control points alone leave k1's
    standard error above a tenth of it (recorded: the reason the target is used); the
    picked points are made ideal (moved by the lens's amount, ~0.1-1 px here)."""
    from trussnb.stages.calibrate import calibrate_case

    p = _short()
    folder = case["manifest"].parent
    ds = calibrate_case(p, folder)
    assert ds.attrs["lens_source"] == "target" and ds.attrs["lens_views"] >= 8
    assert float(ds.lens_coeffs[0]) == pytest.approx(-0.03, rel=0.2)
    assert ds.attrs["points_k1_se"] > 0.1 * abs(ds.attrs["points_k1"])
    moved = np.linalg.norm(ds.picked_uv.values - ds.clicked_uv.values, axis=1)
    assert 0.01 < moved.max() < 3.0
    off = calibrate_case(p.replace(**{"compensation.distortion": "off"}), folder)
    assert off.attrs["lens_source"] == "none" and "lens_K" not in off
    np.testing.assert_array_equal(off.picked_uv.values, off.clicked_uv.values)
