"""Camera-motion compensation from static points (issue 16, item 1), on a video made here.

The scene: a static textured background and a textured "structure" patch
that moves by a known sub-pixel sinusoid; the camera rotates and shifts by a
known small homography every frame. Tracked without compensation the patch
carries the camera's motion; with the static points it must come back to
its own.
"""
import numpy as np
import pytest
from scipy import ndimage

import cv2
from trussnb.io import conventions as cv
from trussnb.io.video import VideoWriter
from trussnb.method.ego_motion import EgoMotionError, _apply, estimate_camera_motion
from trussnb.run.cli import main
from trussnb.stages.track import track_points_file, tracking_settings

H_, W_, N = 160, 240, 40
T = np.arange(N) / 120.0
PATCH = (slice(56, 104), slice(84, 156))               # rows, cols of the moving part
MOTION = np.c_[0.6 * np.sin(2 * np.pi * 5 * T), 0.4 * np.sin(2 * np.pi * 7 * T + 0.3)]
FIXED = [(30, 28), (210, 28), (30, 132), (210, 132), (120, 22), (120, 138)]


def _camera(t):
    """G_t: frame-0 (scene) pixels -> frame-t pixels: rotation about the centre and a shift."""
    th = 0.004 * np.sin(2 * np.pi * 3 * t)
    c, s = np.cos(th), np.sin(th)
    cx, cy = W_ / 2, H_ / 2
    R = np.array([[c, -s, cx - c * cx + s * cy], [s, c, cy - s * cx - c * cy], [0, 0, 1]])
    R[0, 2] += 0.9 * np.sin(2 * np.pi * 2 * t)
    R[1, 2] += 0.6 * np.cos(2 * np.pi * 4 * t) - 0.6
    return R


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("ego")
    rng = np.random.default_rng(3)
    back = ndimage.gaussian_filter(rng.normal(128, 45, (H_, W_)), 2.0)
    part = ndimage.gaussian_filter(rng.normal(128, 45, (H_, W_)), 2.0)
    with VideoWriter(d / "shake.avi", 120.0, (W_, H_), codec="ffv1") as vw:
        for k, t in enumerate(T):
            img = back.copy()
            moved = ndimage.shift(part, MOTION[k, ::-1], order=3, mode="wrap")
            img[PATCH] = moved[PATCH]
            frame = cv2.warpPerspective(img, _camera(t), (W_, H_), flags=cv2.INTER_CUBIC,
                                        borderMode=cv2.BORDER_REFLECT)
            vw.write(np.clip(np.rint(frame), 0, 255).astype(np.uint8))
    (d / "points.csv").write_text("label,u,v\nP,120,80\n")
    (d / "fixed.csv").write_text("label,u,v\n" + "".join(f"F{i},{u},{v}\n"
                                                         for i, (u, v) in enumerate(FIXED)))
    (d / "fixed_bad.csv").write_text((d / "fixed.csv").read_text() + "bad,100,70\n")
    return d


SET = tracking_settings(None, 1920, roi_size=31, win_size=15, rmse_filter=False,
                        svd_filter=False)


def _err(ds):
    d = ds.displacement_px.sel(point="P").values
    return float(np.sqrt(np.mean((d - (MOTION - MOTION[0])) ** 2)))


def test_the_static_points_remove_a_known_camera_motion(scene):
    raw = track_points_file(scene / "shake.avi", scene / "points.csv", settings=SET,
                            progress=False)
    # the scene's camera rolls by 4 mrad (more than a tripod): a similarity, not the shift
    comp = track_points_file(scene / "shake.avi", scene / "points.csv",
                             scene / "out.nc", settings=SET, progress=False,
                             fixed=scene / "fixed.csv", camera_model="similarity")
    assert _err(raw) > 0.5                       # the camera's motion is in the raw track
    assert _err(comp) < 0.05, _err(comp)         # ... and gone: the patch's own motion
    # the recovered homography undoes the camera's: points inside the static points' hull
    # come back to where they were, to the static points' own tracking error (a few
    # hundredths of a px: 8-bit frames, bicubic warps), at most 0.1 px in any frame
    corners = np.array([[40.0, 30.0], [200.0, 30.0], [40.0, 130.0], [200.0, 130.0],
                        [120.0, 80.0]])
    miss = np.stack([_apply(comp.camera_homography.values[k], _apply(_camera(t), corners))
                     - corners for k, t in enumerate(T)])
    assert np.abs(miss).max() < 0.1 and np.sqrt(np.mean(miss ** 2)) < 0.03, miss
    saved = cv.open_dataset(scene / "out.nc")
    np.testing.assert_allclose(saved.displacement_px_camera.values,
                               raw.displacement_px.values)
    assert saved.attrs["fixed_moving"] == ""


def test_a_static_point_that_moves_is_named_and_outvoted(scene):
    with pytest.warns(UserWarning, match=r"static point\(s\) bad move"):
        comp = track_points_file(scene / "shake.avi", scene / "points.csv", settings=SET,
                                 progress=False, fixed=scene / "fixed_bad.csv",
                                 camera_model="similarity")
    assert comp.attrs["fixed_moving"] == "bad"
    assert _err(comp) < 0.05
    assert not comp.fixed_inlier.sel(fixed_point="bad").values[1:].any() or \
        comp.fixed_inlier.sel(fixed_point="bad").values[1:].mean() < 0.2


def test_too_few_static_points_is_a_clear_error(scene, capsys):
    few = scene / "few.csv"
    few.write_text("label,u,v\nF0,30,28\nF1,210,28\nF2,30,132\n")
    with pytest.raises(EgoMotionError, match="at least 4 static points, got 3"):
        estimate_camera_motion(np.zeros((5, 3, 2)), ["a", "b", "c"], model="homography")
    with pytest.raises(EgoMotionError, match=r"\(similarity\) needs at least 2 static points"):
        estimate_camera_motion(np.zeros((5, 1, 2)), ["a"], model="similarity")
    assert main(["track", str(scene / "shake.avi"), str(scene / "points.csv"), "--out",
                 str(scene / "o2.nc"), "--fixed", str(few), "--camera-model", "homography",
                 "--quiet"]) == 2
    assert "at least 4 static points" in capsys.readouterr().err
    assert not (scene / "o2.nc").exists()


@pytest.mark.parametrize("model", ["homography", "similarity"])
def test_each_model_recovers_the_known_camera_motion(scene, model):
    """The camera of the scene rotates about the image centre and shifts (a similarity):
    both models that contain it bring the patch back to its own motion."""
    comp = track_points_file(scene / "shake.avi", scene / "points.csv", settings=SET,
                             progress=False, fixed=scene / "fixed.csv", camera_model=model)
    assert comp.attrs["camera_model"] == model
    assert _err(comp) < 0.05, _err(comp)


def test_a_shift_alone_leaves_the_roll_in():
    """A pure shift cannot undo a roll: with a known roll of 4 mrad, a point 100 px from
    the centre keeps ~0.4 px of it (the model is what the user chose, not silently more)."""
    ref = np.array([[20.0, 20.0], [220.0, 20.0], [20.0, 140.0], [220.0, 140.0]])
    th = 0.004
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    c = np.array([120.0, 80.0])
    moved = (ref - c) @ R.T + c
    uv = np.stack([ref, moved])
    for model, bound in (("similarity", 1e-6), ("translation", None)):
        m = estimate_camera_motion(uv, list("abcd"), model=model, threshold_px=1.0)
        p = np.array([[220.0, 80.0]])                   # 100 px right of the centre
        back = _apply(m.homography[1], (p - c) @ R.T + c) - p
        if bound:
            assert np.abs(back).max() < bound
        else:
            assert 0.3 < np.linalg.norm(back) < 0.5, back


def test_stage_03_uses_a_fixed_points_file_in_the_case_folder(scene, tmp_path):
    import shutil

    from tests.helpers.case_folder import minimal_case
    from trussnb.io.case import case_file
    from trussnb.io.params import load_params
    from trussnb.stages.track import track_case

    folder = tmp_path / "undamaged"
    folder.mkdir()
    shutil.copy(scene / "shake.avi", folder / "video.avi")
    minimal_case(folder, {"P": (120.0, 80.0)}, W_)
    p = load_params("undamaged", "quick")
    kw = dict(roi_size=31, win_size=15, rmse_filter=False, svd_filter=False, progress=False)
    raw = track_case(p, folder, **kw)
    shutil.copy(scene / "fixed.csv", case_file(folder, "fixed_points"))
    comp = track_case(p, folder, **kw)
    assert "camera_homography" not in raw and "camera_homography" in comp
    assert _err(raw) > 0.5 and _err(comp) < 0.05
