"""The command line: ``modes`` prints the case's frequencies and vertical flags;
``identify`` finds the modes of records in a CSV; a dry run names its folder."""
import re

import numpy as np
import pytest

from trussnb.run.cli import main
from trussnb.synth.world import case_model
from trussnb.io.params import load_params


def test_modes_command_prints_case_frequencies(capsys):
    assert main(["modes", "--case", "damage01", "--n", "8"]) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"^\s+(\d+)\s+([\d.]+)\s+(yes \(V\d\)|no)$", out, re.M)
    assert len(rows) == 8
    expect = case_model(load_params("damage01", "full")).modes(8)
    for (m, f, tag), fe, order in zip(rows, expect.frequency.values,
                                      expect.vertical_order.values):
        assert abs(float(f) - fe) < 1e-3
        assert (tag != "no") == bool(order)
    assert "member 3" in out


# ----- identify: modes of records in a CSV -------------------------------------------------
FS, NPERSEG = 100.0, 512
TWO_MODES = (3.1, 8.7)


def _two_mode_record(n=12_000, seed=3):
    """Bending 1 and 2 of a deck on 8 channels, at 3.1 and 8.7 Hz, 1.5 % damping."""
    from trussnb.synth.oma_records import ModalCase, deck_shapes, modal_record

    f = np.array(TWO_MODES)
    case = ModalCase(f, np.full(2, 0.015), deck_shapes([1, 2], []),
                     np.array([1.0, 0.5 * (f[1] / f[0]) ** 2]), 0.05)
    return modal_record(case, FS, n, seed=seed, burn_in=2000), case.shapes


def _write_records(path, y, *, time=True, names=None, encoding="utf-8"):
    names = names or [f"ch{k}" for k in range(y.shape[1])]
    lines = [",".join((["time"] if time else []) + names)]
    for k, row in enumerate(y):
        lines.append(",".join(([f"{k / FS:.4f}"] if time else []) + [f"{v:.6e}" for v in row]))
    path.write_bytes(("\n".join(lines) + "\n").encode(encoding))
    return path


@pytest.fixture(scope="module")
def record():
    return _two_mode_record()


@pytest.mark.slow
def test_identify_command_finds_two_known_modes_and_writes_the_files(record, tmp_path, capsys):
    import pyuff

    from trussnb.io import conventions as cv
    from trussnb.method.modal_id import mac

    y, shapes = record
    csv_path = _write_records(tmp_path / "rec.csv", y)
    out = tmp_path / "out"
    assert main(["identify", str(csv_path), "--out", str(out)]) == 0   # fs from 'time'
    text = capsys.readouterr().out
    assert "8 channels, 12000 samples at 100 Hz" in text and "2 mode(s)" in text
    with open(out / "modes.csv") as fh:
        rows = [line.strip().split(",") for line in fh][1:]
    df = FS / NPERSEG
    assert len(rows) == 2
    for row, f, phi in zip(rows, TWO_MODES, shapes):
        assert abs(float(row[2]) - f) <= df and abs(float(row[3]) - f) <= df, (row, f)
        assert mac(np.array(row[5:], float), phi) > 0.99
    uff = pyuff.UFF(str(out / "modes.uff"))
    types = list(uff.get_set_types())
    assert types[0] == 15 and types.count(55) == 2 and types.count(58) == 8
    assert abs(uff.read_sets(1)["freq"] - float(rows[0][3])) < 1e-3
    nc = cv.open_dataset(out / "modes.nc")
    assert list(nc.point.values) == [f"ch{k}" for k in range(8)] and nc.attrs["fs"] == FS
    np.testing.assert_allclose(nc.frequency_efdd.values[0], [float(r[3]) for r in rows],
                               atol=1e-6)
    assert (out / "modes.png").stat().st_size > 10_000
    # --fs without a time column, and bands: the same two modes
    plain = _write_records(tmp_path / "plain.csv", y, time=False)
    out2 = tmp_path / "out2"
    assert main(["identify", str(plain), "--fs", "100", "--bands", "2:5", "7:10",
                 "--out", str(out2)]) == 0
    with open(out2 / "modes.csv") as fh:
        rows2 = [line.strip().split(",") for line in fh][1:]
    assert [abs(float(r[3]) - f) <= df for r, f in zip(rows2, TWO_MODES)] == [True, True]
    # default folder: beside the CSV
    assert main(["identify", str(plain), "--fs", "100"]) == 0
    assert (tmp_path / "plain_modes" / "modes.nc").exists()


@pytest.mark.filterwarnings("ignore::trussnb.method.mode_detection.MergedModesWarning")
def test_identify_reads_a_byte_order_mark(record, tmp_path):
    y, _ = record
    f = _write_records(tmp_path / "bom.csv", y[:2048], encoding="utf-8-sig")
    assert f.read_bytes()[:3] == b"\xef\xbb\xbf"
    from trussnb.stages.user_case import identify_records, read_records

    rec = read_records(f)
    assert rec.channels == [f"ch{k}" for k in range(8)] and rec.time is not None
    modal, files = identify_records(f, write=False)
    assert modal.attrs["fs"] == pytest.approx(FS) and files == {}


def _bad(tmp_path, y):
    """name → (file contents or None for no file, extra arguments, expected message)."""
    head = "time," + ",".join(f"ch{k}" for k in range(y.shape[1]))
    body = [f"{k / FS:.4f}," + ",".join(f"{v:.6e}" for v in row) for k, row in enumerate(y)]

    def with_line(k, line):
        b = list(body)
        b[k] = line
        return "\n".join([head] + b) + "\n"
    n_ch = y.shape[1]
    return {
        "missing": (None, [], "records file not found: {path}"),
        "not numeric": (with_line(5, f"{5 / FS:.4f},abc" + ",0" * (n_ch - 1)), [],
                        "{path}: column 'ch0' is not numeric: line 7 holds 'abc'"),
        "nan": (with_line(9, f"{9 / FS:.4f},nan" + ",0" * (n_ch - 1)), [],
                "{path}: column 'ch0' has 1 NaN or infinite value(s), at line(s) 11"),
        "semicolons": ("\n".join([head.replace(",", ";")] + [r.replace(",", ";")
                                                             for r in body]) + "\n", [],
                       "{path}: one column only; the file looks like ';'-separated"),
        "decimal commas": ("\n".join([head] + [r.replace(",", ";").replace(".", ",")
                                               for r in body]) + "\n", [],
                           "{path}: line 2 has 10 values, the header 9; the file looks "
                           "like ';'-separated"),
        "short": ("\n".join([head] + body[:40]) + "\n", [],
                  "{path}: the record has 40 samples; modal identification needs at least 64"),
        "no rate": ("\n".join([head[5:]] + [r.split(",", 1)[1] for r in body]) + "\n", [],
                    "{path}: no sampling rate: give it (fs, --fs F [Hz]) or add a 'time' "
                    "column"),
        "gap": ("\n".join([head] + body[:1000] + body[1001:]) + "\n", [],
                "{path}: the time column is not uniformly spaced: sample"),
        "rate disagrees": ("\n".join([head] + body) + "\n", ["--fs", "120"],
                           "{path}: fs 120 Hz, but the time column's spacing 0.01 s gives "
                           "100 Hz"),
        "one channel": ("time,ch0\n" + "\n".join(r.split(",")[0] + "," + r.split(",")[1]
                                                 for r in body) + "\n", [],
                        "automatic mode picking (no bands) needs at least 2 channels"),
        "empty": ("", [], "{path}: empty"),
    }


@pytest.mark.parametrize("what", ["missing", "not numeric", "nan", "semicolons",
                                  "decimal commas", "short", "no rate", "gap", "rate disagrees",
                                  "one channel", "empty"])
def test_identify_command_errors_name_the_problem_and_write_nothing(record, tmp_path, capsys,
                                                                    what):
    y, _ = record
    content, extra, message = _bad(tmp_path, y[:2000])[what]
    path = tmp_path / "records.csv"
    if content is not None:
        path.write_text(content)
    out = tmp_path / "out"
    assert main(["identify", str(path), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert message.format(path=path) in err, err
    assert not out.exists() and not (tmp_path / "records_modes").exists()


def test_identify_command_refuses_bad_arguments(tmp_path, capsys):
    for args, msg in ((["--fs", "0"], "must be positive"), (["--bands", "5"], "lo:hi"),
                      (["--bands", "5:4"], "lo < hi"), (["--nperseg", "0"], "at least 1")):
        with pytest.raises(SystemExit) as e:
            main(["identify", str(tmp_path / "r.csv"), *args])
        assert e.value.code == 2 and msg in capsys.readouterr().err


def test_a_dry_run_names_the_output_folder_and_says_a_set_run_shares_it(tmp_outputs, capsys):
    assert main(["batch", "--dry-run", "--cases", "undamaged",
                 "--set", "tracking.detector=HA"]) == 0
    out = capsys.readouterr().out
    assert f"outputs: {tmp_outputs / 'quick'}" in out
    assert "--set tracking.detector=HA: its results go to the same folders" in out
    assert "nothing was run or written" in out and not (tmp_outputs / "quick").exists()
    assert main(["batch", "--dry-run", "--cases", "undamaged"]) == 0
    assert "same folders" not in capsys.readouterr().out
    # main's own help names it as main, not as batch
    with pytest.raises(SystemExit):
        main(["main", "--help"])
    assert capsys.readouterr().out.startswith("usage: python -m trussnb main")


def test_track_search_reaches_a_jump_the_default_search_does_not(tmp_path, capsys):
    """`trussnb track --detector DIC --search PX`: jumps of 8-9 px to and fro on a fine
    speckle are beyond the default search of a 21 px subset (5 px): matches fail;
    with ``--search 10`` every frame is matched, on the known motion to 0.02 px. The
    option is refused, with one line, for a KLT detector."""
    import xarray as xr
    from scipy import ndimage

    from trussnb.io.video import VideoWriter

    rng = np.random.default_rng(2)
    F = np.fft.fft2(ndimage.gaussian_filter(rng.standard_normal((200, 260)), 1.2))
    steps = np.array([0.0, 8.0, 0.0, 9.0, 1.0, 9.0])
    frames = [np.real(np.fft.ifft2(ndimage.fourier_shift(F, (0.0, s))))[40:160, 20:200]
              for s in steps]
    lo, hi = min(f.min() for f in frames), max(f.max() for f in frames)
    video = tmp_path / "jump.avi"
    with VideoWriter(video, 50.0, (180, 120), codec="ffv1") as vw:
        for f in frames:
            vw.write(np.rint(255 * (f - lo) / (hi - lo)).astype(np.uint8))
    pts = tmp_path / "p.csv"
    pts.write_text("label,u,v\nA,60,60\n")

    def run(*extra):
        out = tmp_path / f"o{len(extra)}.nc"
        rc = main(["track", str(video), str(pts), "--out", str(out), "--detector", "DIC",
                   "--roi", "21", "--quiet", "--allow-lost", *extra])
        return rc, out
    rc, out = run()
    d0 = xr.open_dataset(out).displacement_px.sel(point="A", axis="u").values if rc == 0 \
        else None
    assert rc != 0 or not np.allclose(d0, steps, atol=0.02)       # the default falls short
    rc, out = run("--search", "10")
    assert rc == 0
    d = xr.open_dataset(out).displacement_px.sel(point="A").values
    np.testing.assert_allclose(d[:, 0], steps, atol=0.02)
    np.testing.assert_allclose(d[:, 1], 0.0, atol=0.02)
    capsys.readouterr()
    rc = main(["track", str(video), str(pts), "--out", str(tmp_path / "klt.nc"), "--search",
               "10", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and "search is the DIC tracker's" in err and err.count("\n") == 1
    assert not (tmp_path / "klt.nc").exists()


@pytest.mark.filterwarnings("ignore::trussnb.method.mode_detection.MergedModesWarning")
def test_identify_method_ssi_reports_a_close_pair_as_two_modes(tmp_path, capsys):
    """`identify --method ssi` on a deck's record with two modes 1.5 spectral lines
    apart (2.000 and 2.146 Hz at fs 100 Hz, Welch 1024; 130 s) reports both, each
    within 0.5 % of the truth, with SSI's columns printed and stored beside the
    EFDD cross-check."""
    from trussnb.synth.oma_records import close_pair_deck, modal_record

    fs, nperseg = 100.0, 1024
    df = fs / nperseg
    y = modal_record(close_pair_deck(fs, nperseg), fs, 13_000, seed=501)
    path = tmp_path / "deck.csv"
    lines = [",".join(f"ch{k}" for k in range(y.shape[1]))]
    lines += [",".join(f"{v:.6e}" for v in row) for row in y]
    path.write_text("\n".join(lines) + "\n")
    assert main(["identify", str(path), "--fs", "100", "--nperseg", "1024", "--method", "ssi",
                 "--out", str(tmp_path / "ssi")]) == 0
    text = capsys.readouterr().out
    assert "SSI [Hz]" in text
    from trussnb.io import conventions as cv
    ssi = cv.open_dataset(tmp_path / "ssi" / "modes.nc")
    assert ssi.attrs["method"] == "ssi"
    got = ssi.frequency_ssi.values[0]
    for truth in (2.0, 2.0 + 1.5 * df):
        assert np.min(np.abs(got - truth)) / truth < 0.005, (truth, got)
    efdd = ssi.frequency_efdd.values[0]
    ok = np.isfinite(efdd)
    assert np.all(np.abs(efdd[ok] - got[ok]) / got[ok] < 0.01)      # the cross-check agrees
