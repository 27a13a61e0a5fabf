"""What a new user meets (issue 14): clear errors for bad input, before anything runs."""
import numpy as np
import pytest
from scipy import ndimage

from trussnb.io.case import CaseError, read_points
from trussnb.io.params import ParamsError, check_notebook_parameters, load_params
from trussnb.io.video import VideoError, VideoReader, VideoWriter
from trussnb.method.tracking import track_video
from trussnb.run.cli import main
from trussnb.stages.track import tracking_settings


def _video(path, n=60, size=(160, 120), codec="mjpg"):
    rng = np.random.default_rng(0)
    base = ndimage.gaussian_filter(rng.normal(128, 40, size[::-1]), 1.6)
    with VideoWriter(path, 120.0, size, codec=codec) as vw:
        for k in range(n):
            vw.write(np.clip(ndimage.shift(base, (0, 0.05 * k), order=3), 0, 255)
                     .astype(np.uint8))
    return path


def _truncate(src, dst, fraction):
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * fraction)])
    return dst


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    d = tmp_path_factory.mktemp("videos")
    full = _video(d / "full.avi")
    return {"full": full, "half": _truncate(full, d / "half.avi", 0.5),
            "head": _truncate(full, d / "head.avi", 0.08), "dir": d}


def test_a_truncated_video_is_refused_with_both_counts(videos):
    s = tracking_settings(None, 1920, roi_size=41)
    ok = track_video(videos["full"], np.array([[80.0, 60.0]]), ["P"], settings=s,
                     progress=False)
    assert ok.attrs["frames_declared"] == ok.attrs["frames_decoded"] == 60
    for name in ("half", "head"):
        with VideoReader(videos[name]) as v:
            assert v.n_frames == 60           # the container still says 60
        with pytest.raises(VideoError, match=rf"{name}\.avi: \d+ frames decode but the "
                                             r"container declares 60"):
            track_video(videos[name], np.array([[80.0, 60.0]]), ["P"], settings=s,
                        progress=False)
    with pytest.warns(UserWarning, match="tracking the"):
        short = track_video(videos["half"], np.array([[80.0, 60.0]]), ["P"], settings=s,
                            progress=False, allow_short=True)
    assert 2 <= short.attrs["frames_decoded"] < 60 == short.attrs["frames_declared"]
    assert short.sizes["time"] == short.attrs["frames_decoded"]


def test_track_command_refuses_a_truncated_video_unless_asked(videos, capsys):
    pts = videos["dir"] / "p.csv"
    pts.write_text("label,u,v\nP,80,60\n")
    out = videos["dir"] / "o.nc"
    assert main(["track", str(videos["half"]), str(pts), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "container declares 60" in err and "--allow-short" in err and not out.exists()
    with pytest.warns(UserWarning):
        assert main(["track", str(videos["half"]), str(pts), "--out", str(out), "--quiet",
                     "--allow-short"]) == 0
    assert out.exists()


def test_points_files_with_no_rows_or_repeated_labels(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("label,u,v\n")
    with pytest.raises(CaseError, match="has a header .* but no rows"):
        read_points(f)
    f.write_text("label,u,v\nA,1,2\nB,3,4\nA,5,6\n")
    with pytest.raises(CaseError, match="labels must be unique; repeated: A"):
        read_points(f)
    f.write_text("name,x\nA,1\n")
    with pytest.raises(CaseError, match=r"columns label,u,v \(missing label, u, v\)"):
        read_points(f)
    f.write_text("label,u,v\nA,1,two\n")
    with pytest.raises(CaseError, match="must be numbers"):
        read_points(f)


def test_a_stage_run_out_of_order_names_the_notebook_to_run_first(tmp_path):
    from trussnb.stages.refine import refine_case
    from trussnb.stages.track import track_case

    p = load_params("damage01", "quick")
    with pytest.raises(FileNotFoundError, match=r"calibration.nc is missing: run notebook "
                                                r"01_calibration for the case"):
        refine_case(p, tmp_path / "damage01", progress=False)
    with pytest.raises(FileNotFoundError, match="run notebook 02_ga_refinement"):
        track_case(p, tmp_path / "damage01", progress=False)


def test_a_notebook_refuses_a_parameter_it_does_not_declare():
    ns = {"case": "damage01", "profile": "quick", "In": [], "np": np, "caes": "damage02",
          "_i1": ""}
    with pytest.raises(ParamsError, match=r"03_tracking: unknown parameter 'caes' \(did you "
                                          r"mean 'case'\?\)"):
        check_notebook_parameters(ns, ("case", "profile"), "03_tracking")
    del ns["caes"]
    check_notebook_parameters(ns, ("case", "profile"), "03_tracking")


def test_cli_rejects_bad_numbers_and_explains_itself(capsys):
    with pytest.raises(SystemExit) as e:
        main(["modes", "--n", "0"])
    assert e.value.code == 2 and "must be at least 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["batch", "--jobs", "two"])
    assert "is not a whole number" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    assert "batch (main)" in top and "TRUSSNB_OUTPUTS" in top
    with pytest.raises(SystemExit):
        main(["main", "--help"])
    text = capsys.readouterr().out
    assert "smoke profile" in text and "--dry-run" in text and "(default: 2)" in text
    with pytest.raises(SystemExit):
        main(["track", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default 60)" in text and "px of a 1920-wide image, scaled to the video's width" in text


def test_dry_run_checks_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path / "out"))
    assert main(["batch", "--dry-run", "--cases", "damage01"]) == 0
    out = capsys.readouterr().out
    assert "2 case(s) would run (14 notebooks)" in out and "nothing was run" in out
    assert not (tmp_path / "out").exists()
    assert main(["batch", "--dry-run", "--set", "tracking.detector=XX"]) == 2
    assert "'tracking.detector' is 'XX'" in capsys.readouterr().err
