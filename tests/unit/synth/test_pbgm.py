"""Per-case PBGM data: files, picked points, determinism, nominal coordinates."""
import json

import numpy as np
import pytest

from trussnb.io import conventions as cv
from trussnb.synth.camera import Camera
from trussnb.io.params import load_params
from trussnb.io.case import read_points
from trussnb.synth.pbgm import generate_case
from trussnb.model.structure import build_truss
from trussnb.io.video import VideoError, VideoReader


def _short(case):
    return load_params(case, "quick").replace(**{"video.duration_s": 0.25})


@pytest.fixture(scope="module")
def undamaged(tmp_path_factory):
    out = tmp_path_factory.mktemp("pbgm") / "undamaged"
    return generate_case(_short("undamaged"), out, jobs=1, progress=False)


def test_files_and_video(undamaged):
    m = json.loads(undamaged["manifest"].read_text())
    assert m["frames"] == 30
    with VideoReader(undamaged["video"]) as v:
        assert (v.width, v.height, v.fps) == (640, 360, 120.0)
        frames = list(v)
    assert len(frames) == 30
    truth = cv.open_dataset(undamaged["truth"])
    assert truth.displacement.dims == ("time", "node", "component")
    assert truth.sizes["node"] == 56
    ref = cv.open_dataset(undamaged["reference_displacement"])
    np.testing.assert_array_equal(ref.displacement.values,
                                  truth.displacement.sel(node=build_truss().sensor_nodes).values)


def test_picked_points_are_clicks_near_truth_with_nominal_coordinates(undamaged):
    cam = Camera.from_json(undamaged["truth_camera"].read_text())
    truth = cv.open_dataset(undamaged["truth"])
    built = build_truss((0.998, 0.96, 1.03))
    nominal = build_truss()
    picked = read_points(undamaged["picked_points"])
    labels, uv, xyz = picked.labels, picked.uv, picked.xyz
    nodes = [built.labels.index(lab) + 1 for lab in labels]
    assert {round(y, 4) for y in xyz[:, 1]} == {0.0, 0.3937}       # two depth levels
    np.testing.assert_allclose(xyz, nominal.xyz[np.array(nodes) - 1], atol=1e-5)
    true_uv, _ = cam.project(built.xyz[np.array(nodes) - 1]
                             + truth.displacement.values[0, np.array(nodes) - 1])
    err = np.linalg.norm(uv - true_uv, axis=1)
    sigma = 2.0 * 640 / 1920                                          # click σ, scaled
    assert 0.2 * sigma < np.sqrt(np.mean(err**2)) < 3 * sigma
    sensors = read_points(undamaged["sensor_points"])
    s_labels, s_uv = sensors.labels, sensors.uv
    assert s_labels == [f"S{k}" for k in range(1, 17)]
    assert np.all((s_uv > 0) & (s_uv < [640, 360]))


def test_deterministic_and_cases_differ(undamaged, tmp_path):
    again = generate_case(_short("undamaged"), tmp_path / "u2", jobs=2, progress=False)
    a = cv.open_dataset(undamaged["truth"]).displacement.values
    b = cv.open_dataset(again["truth"]).displacement.values
    assert np.array_equal(a, b)
    assert undamaged["picked_points"].read_text() == again["picked_points"].read_text()
    with VideoReader(undamaged["video"]) as v1, VideoReader(again["video"]) as v2:
        assert all(np.array_equal(x, y) for x, y in zip(v1, v2))  # 1 or 2 workers alike
    other = generate_case(_short("damage04"), tmp_path / "d4", jobs=1, progress=False)
    assert "reference" not in other
    assert other["truth_camera"].read_text() != undamaged["truth_camera"].read_text()
    c = cv.open_dataset(other["truth"]).displacement.values
    assert not np.allclose(a, c)


def test_missing_video_is_a_clear_error(tmp_path):
    with pytest.raises(VideoError, match="not found"):
        VideoReader(tmp_path / "none.avi")
    (tmp_path / "bad.avi").write_bytes(b"not a video")
    with pytest.raises(VideoError):
        VideoReader(tmp_path / "bad.avi")
