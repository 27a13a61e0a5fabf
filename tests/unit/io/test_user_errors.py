"""What a new user meets (issue 14): clear errors for bad input, before anything runs."""
import numpy as np
import pytest
from scipy import ndimage

from trussnb.io.case import CaseError, read_points
from trussnb.io.params import ParamsError, check_notebook_parameters, load_params
from trussnb.io.video import VideoError, VideoReader, VideoWriter
from trussnb.stages.video_tracking import track_video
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


# ----- new-case: a truncated video, a NaN beside a node column, numbers in messages ----------
# Nodes of the SPEC structure file on both chords and both planes (not coplanar) and
# three measurement nodes; pixels inside a 160x120 frame.
_CONTROL_NODES = (1, 8, 16, 31, 38, 44)
_MEASURE_NODES = (4, 20, 35)


def _faststart_mp4(tmp_path, n=60):
    """An H.264 MP4 with its index first (faststart), as phones and editors write it."""
    import subprocess

    import imageio_ffmpeg

    plain = _video(tmp_path / "plain.mp4", n=n, codec="h264")
    out = tmp_path / "faststart.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-i",
                    str(plain), "-c", "copy", "-movflags", "+faststart", str(out)], check=True)
    assert b"moov" in out.read_bytes()[:4096]       # the index is at the front
    return out


def _points_files(tmp_path, *, nan_x=None, node_column=True, duplicate=False):
    """Control and measurement CSVs on the SPEC structure's nodes: label,u,v,X,Y,Z[,node]."""
    from trussnb.model.structure_file import read_structure, spec_structure_path

    xyz = read_structure(spec_structure_path()).xyz
    head = "label,u,v,X,Y,Z" + (",node" if node_column else "")

    def rows(prefix, nodes, v):
        out = []
        for k, node in enumerate(nodes):
            lab = f"{prefix}{k + 1}"
            x, y, z = (f"{c:.4f}" for c in xyz[node - 1])
            if lab == nan_x:
                x = "nan"
            out.append(f"{lab},{15 + 20 * k},{v + 7 * (k % 3)},{x},{y},{z}"
                       + (f",{node}" if node_column else ""))
        return out
    control = rows("C", _CONTROL_NODES, 20)
    if duplicate:      # the last control point again, under another label
        control.append("Cbis," + control[-1].split(",", 1)[1])
    c = tmp_path / "control.csv"
    c.write_text("\n".join([head] + control) + "\n")
    m = tmp_path / "measurement.csv"
    m.write_text("\n".join([head] + rows("M", _MEASURE_NODES, 80)) + "\n")
    return c, m


@pytest.fixture()
def user_outputs(tmp_path, monkeypatch):
    out = tmp_path / "outputs"
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(out))
    return out


def _new_case_args(name, video, c, m):
    from trussnb.model.structure_file import spec_structure_path

    return ["new-case", name, "--video", str(video), "--control-points", str(c),
            "--measurement-points", str(m), "--structure", str(spec_structure_path())]


def test_new_case_refuses_a_truncated_faststart_mp4_before_writing(tmp_path, user_outputs,
                                                                   capsys):
    """A faststart MP4 cut in half opens and declares every frame; new-case decodes to its
    end and refuses it, naming the file and both counts; the complete one is accepted."""
    from trussnb.stages.user_case import new_case
    from trussnb.model.structure_file import spec_structure_path

    full = _faststart_mp4(tmp_path)
    half = _truncate(full, tmp_path / "half.mp4", 0.5)
    with VideoReader(half) as v:
        assert v.n_frames == 60                  # the container still says 60
    c, m = _points_files(tmp_path)
    assert main(_new_case_args("cut", half, c, m)) == 2
    err = capsys.readouterr().err
    assert "half.mp4: only" in err and "of the 60 frames its container declares decode" in err
    decoded = int(err.split("only ")[1].split(" ")[0])
    assert 0 < decoded < 50
    assert not user_outputs.exists()            # nothing written, not even the folder
    with pytest.raises(VideoError, match=r"half\.mp4: only \d+ of the 60 frames"):
        new_case("cut", half, c, m, structure=spec_structure_path())
    assert not user_outputs.exists()
    # the same inputs with the complete video make the case
    assert main(_new_case_args("whole", full, c, m)) == 0
    assert (user_outputs / "user" / "cases" / "whole" / "case.yaml").exists()


def test_new_case_refuses_a_truncated_avi_and_lens_target(videos, tmp_path, user_outputs):
    from trussnb.stages.user_case import new_case
    from trussnb.model.structure_file import spec_structure_path

    c, m = _points_files(tmp_path)
    with pytest.raises(VideoError, match=r"half\.avi: only \d+ of the 60 frames"):
        new_case("cut", videos["half"], c, m, structure=spec_structure_path())
    with pytest.raises(VideoError, match=r"head\.avi: only \d+ of the 60 frames"):
        new_case("cut", videos["full"], c, m, structure=spec_structure_path(),
                 lens_target=videos["head"])
    assert not user_outputs.exists()


def test_new_case_refuses_a_nan_beside_a_node_column(videos, tmp_path, user_outputs, capsys):
    """With a node column, X, Y, Z are compared with the node: a NaN compared False and
    passed; now it is named (file, label, column) and nothing is written."""
    c, m = _points_files(tmp_path, nan_x="C3")
    assert main(_new_case_args("nan", videos["full"], c, m)) == 2
    err = capsys.readouterr().err
    assert f"{c}: not a finite number (NaN or inf) in column X for C3" in err
    assert not user_outputs.exists()
    # the measurement file too, and without a node column
    c, m = _points_files(tmp_path, nan_x="M2", node_column=False)
    assert main(_new_case_args("nan", videos["full"], c, m)) == 2
    assert f"{m}: not a finite number (NaN or inf) in column X for M2" in capsys.readouterr().err
    assert not user_outputs.exists()
    # the same files without the NaN make the case
    c, m = _points_files(tmp_path)
    assert main(_new_case_args("nan", videos["full"], c, m)) == 0


def test_messages_carry_plain_numbers_not_numpy_reprs(videos, tmp_path, user_outputs, capsys):
    c, m = _points_files(tmp_path, duplicate=True)
    assert main(_new_case_args("dup", videos["full"], c, m)) == 2
    err = capsys.readouterr().err
    assert "'C6' and 'Cbis' are the same point (" in err and "np." not in err, err
    from trussnb.method.modal_id import ModalIDError, pick_mode

    f = np.linspace(0, 60, 257)
    with pytest.raises(ModalIDError) as e:
        pick_mode(f, np.ones_like(f), np.ones_like(f), (np.float64(9.5), np.float64(4.25)))
    assert str(e.value) == "empty band 9.5-4.25 Hz"
    with pytest.raises(ModalIDError) as e:
        pick_mode(f, np.ones_like(f), np.ones_like(f), (np.float64(70.0), np.float64(80.0)))
    assert "70-80 Hz" in str(e.value) and "np." not in str(e.value)


def test_a_short_video_names_the_batch_setting(videos):
    """The batch takes no --allow-short: the message names the setting it does take."""
    s = tracking_settings(None, 1920, roi_size=41)
    with pytest.raises(VideoError) as e:
        track_video(videos["half"], np.array([[80.0, 60.0]]), ["P"], settings=s,
                    progress=False)
    msg = str(e.value)
    assert "video.allow_short" in msg and "--set video.allow_short=true" in msg


# ----- the points CSV reader: a byte-order mark, ';' separators ---------------------------
def test_points_csv_with_a_byte_order_mark_reads(tmp_path):
    f = tmp_path / "bom.csv"
    f.write_bytes("label,u,v,X,Y,Z\nA,1,2,0.1,0.2,0.3\n".encode("utf-8-sig"))
    assert f.read_bytes()[:3] == b"\xef\xbb\xbf"
    t = read_points(f, require=("label", "u", "v", "X", "Y", "Z"))
    assert t.labels == ["A"] and t.xyz.tolist() == [[0.1, 0.2, 0.3]]


def test_points_csv_with_semicolons_gets_a_hint(tmp_path):
    f = tmp_path / "semi.csv"
    f.write_text("label;u;v\nA;1,5;2\n")
    with pytest.raises(CaseError, match=r"semi\.csv: needs a header with columns label,u,v "
                                        r"\(missing label, u, v\); the file looks like "
                                        r"';'-separated"):
        read_points(f)
    f.write_bytes("label\tu\tv\nA\t1\t2\n".encode("utf-16"))
    with pytest.raises(CaseError, match="UTF-16"):
        read_points(f)


def test_reference_sensors_with_a_byte_order_mark_or_semicolons(tmp_path):
    from trussnb.stages.user_case import read_reference_sensors

    rows = "\n".join(f"{k / 100:.2f},{0.001 * k:.4f}" for k in range(12))
    f = tmp_path / "ref.csv"
    f.write_bytes(("time,M1:z\n" + rows + "\n").encode("utf-8-sig"))
    ref = read_reference_sensors(f, ["M1"])
    assert ref.labels == ["M1"] and len(ref.time) == 12
    f.write_text("time;M1:z\n" + rows.replace(",", ";") + "\n")
    with pytest.raises(CaseError, match="looks like ';'-separated"):
        read_reference_sensors(f, ["M1"])


# ----- track: a point with no valid frame ------------------------------------------------
def _half_flat_video(path, n=20, size=(160, 120)):
    """Texture on the right half, flat grey on the left (no feature to track there)."""
    rng = np.random.default_rng(1)
    base = ndimage.gaussian_filter(rng.normal(128, 40, size[::-1]), 1.6)
    base[:, : size[0] // 2] = 128.0
    with VideoWriter(path, 120.0, size, codec="mjpg") as vw:
        for k in range(n):
            frame = np.clip(ndimage.shift(base, (0, 0.05 * k), order=3), 0, 255)
            frame[:, : size[0] // 2 - 8] = 128
            vw.write(frame.astype(np.uint8))
    return path


def test_track_refuses_a_point_with_no_valid_frame_unless_asked(tmp_path, capsys):
    from trussnb.method.tracking import TrackingError
    from trussnb.stages.track import track_points_file

    video = _half_flat_video(tmp_path / "flat.avi")
    pts = tmp_path / "p.csv"
    pts.write_text("label,u,v\nFLAT,30,60\nTEX,120,60\n")
    out = tmp_path / "o.nc"
    with pytest.warns(UserWarning, match="FLAT"):
        rc = main(["track", str(video), str(pts), "--out", str(out), "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "1 of 2 points have no valid frame" in err and ": FLAT;" in err
    assert "--allow-lost" in err and not out.exists()
    with pytest.warns(UserWarning), pytest.raises(TrackingError, match="allow_lost=True"):
        track_points_file(video, pts, out, progress=False)
    assert not out.exists()
    with pytest.warns(UserWarning, match="FLAT"):
        rc = main(["track", str(video), str(pts), "--out", str(out), "--quiet",
                   "--allow-lost"])
    assert rc == 0 and out.exists()
    text = capsys.readouterr().out
    assert "tracked 1 of 2 points" in text and "no valid frame (NaN, --allow-lost): FLAT" in text
    with pytest.warns(UserWarning):
        ds = track_points_file(video, pts, progress=False, allow_lost=True)
    assert np.isnan(ds.displacement_px.sel(point="FLAT")).all()
    assert np.isfinite(ds.displacement_px.sel(point="TEX")).all()


def test_new_case_reads_a_byte_order_mark_and_names_semicolons(videos, tmp_path, user_outputs,
                                                              capsys):
    c, m = _points_files(tmp_path)
    text = c.read_text()
    c.write_text(text.replace(",", ";"))
    assert main(_new_case_args("semi", videos["full"], c, m)) == 2
    err = capsys.readouterr().err
    assert f"{c}: needs a header with columns label,u,v" in err
    assert "the file looks like ';'-separated" in err
    assert not user_outputs.exists()
    c.write_bytes(text.encode("utf-8-sig"))     # as a spreadsheet saves "CSV UTF-8"
    assert main(_new_case_args("bom", videos["full"], c, m)) == 0
    assert (user_outputs / "user" / "cases" / "bom" / "control_points.csv").exists()
