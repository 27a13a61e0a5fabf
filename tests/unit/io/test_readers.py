"""The one VideoReader on real cameras' formats: every reader bit-exact against its
library's own arrays (pyMRAW, cine-handler, OpenCV/tifffile/PIL, PyAV), deeper data
kept at full depth (float32) or mapped linearly from its bit depth (uint8), the
header's frame rate with the Photron save step, and a one-line error for every bad
input. The camera files are tests/data/ (README.md there: where from, licence)."""
import shutil
import struct
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import numpy as np
import pytest

from trussnb.io.video import VideoError, VideoReader, VideoWriter, check_decodes

DATA = Path(__file__).resolve().parents[2] / "data"


def _all(v):
    return np.stack(list(v))


def _f32(raw, full):
    """The expected full-depth frames: raw * 255 / full, in float64, as float32."""
    return (np.asarray(raw, np.float64) * 255 / full).astype(np.float32)


def _u8(raw, full):
    """The expected uint8 frames: round(raw * 255 / full)."""
    return np.rint(np.asarray(raw, np.float64) * 255 / full).astype(np.uint8)


def _one_line(excinfo, *words):
    msg = str(excinfo.value)
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


def _pymraw(header):
    import pyMRAW

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # pyMRAW: "Not 12bit image!" on 8-bit files
        images, cih = pyMRAW.load_video(str(header))
    return np.array(images), cih


def _cihx_xml(path):
    text = Path(path).read_text(encoding="utf-8", errors="ignore")
    return ET.fromstring(text[text.find("<cih>"):text.rfind("</cih>") + 6])


# ----- Photron .cih/.cihx + .mraw (pyMRAW) -------------------------------------------------
def test_photron_8bit_is_pymraws_frames_at_record_rate_over_save_step():
    raw, cih = _pymraw(DATA / "data_showcase.cih")
    assert raw.dtype == np.uint8 and raw.shape == (75, 40, 640)
    assert (cih["Record Rate(fps)"], cih["Save Step"]) == (15000, 100)
    for given in ("data_showcase.cih", "data_showcase.mraw"):      # either file finds the other
        with VideoReader(DATA / given) as v:
            assert (v.kind, v.width, v.height, v.n_frames, v.bit_depth) == \
                ("photron", 640, 40, 75, 8)
            assert v.fps == 150.0 and v.fps_source == "header (record rate / save step)"
            got = _all(v)
            assert got.dtype == np.uint8
            np.testing.assert_array_equal(got, raw)
            np.testing.assert_array_equal(v.read(7), raw[7])
    with VideoReader(DATA / "data_showcase.cih", dtype="float32") as v:
        f = _all(v)
        assert f.dtype == np.float32
        np.testing.assert_array_equal(f, raw.astype(np.float32))   # 8-bit: its values exactly


def test_photron_16bit_container_keeps_its_12_bits():
    raw, cih = _pymraw(DATA / "beam.cihx")
    assert raw.dtype == np.uint16 and raw.shape == (4, 80, 1024) and raw.max() <= 4095
    assert (cih["Color Bit"], cih["EffectiveBit Depth"]) == (16, 12)
    with VideoReader(DATA / "beam.cihx", dtype="float32") as v:
        assert (v.bit_depth, v.n_frames) == (12, 4)
        f = _all(v)
    np.testing.assert_array_equal(f, _f32(raw, 4095))
    assert len(np.unique(f)) > 256                           # more than 8 bits' worth
    with VideoReader(DATA / "beam.mraw") as v:
        u = _all(v)
    np.testing.assert_array_equal(u, _u8(raw, 4095))
    assert not np.array_equal(u, (raw // 256).astype(np.uint8))   # never value / 256
    # the header: 50000 fps recorded, every 2500th saved
    x = _cihx_xml(DATA / "beam.cihx")
    rate, step = int(x.find("recordInfo/recordRate").text), int(x.find("frameInfo/skipFrame").text)
    assert (rate, step) == (50000, 2500)
    with VideoReader(DATA / "beam.cihx") as v:
        assert v.fps == rate / step == 20.0


def test_photron_packed_12bit_matches_pymraw():
    raw, cih = _pymraw(DATA / "ball_12bit.cihx")
    assert cih["Color Bit"] == 12 and raw.shape == (3, 384, 384) and raw.max() > 255
    with VideoReader(DATA / "ball_12bit.cihx", dtype="float32") as v:
        assert (v.bit_depth, v.fps, v.n_frames) == (12, 30000.0, 3)   # save step 1
        f = _all(v)
        one = v.read(2)
    expect = _f32(raw, 4095)
    np.testing.assert_array_equal(f, expect)
    np.testing.assert_array_equal(one, expect[2])
    assert len(np.unique(f)) > 256


def test_an_edited_cihx_record_rate_15000_step_100_gives_150_fps(tmp_path):
    """The save step: a copy of a real .cihx whose header says 15000 fps, every 100th."""
    src = (DATA / "beam.cihx").read_bytes()
    edited = src.replace(b"<recordRate>50000</recordRate>", b"<recordRate>15000</recordRate>")
    edited = edited.replace(b"<skipFrame>2500</skipFrame>", b"<skipFrame>100</skipFrame>")
    assert edited.count(b"15000") == src.count(b"15000") + 1 and edited != src
    (tmp_path / "rec.cihx").write_bytes(edited)
    shutil.copy(DATA / "beam.mraw", tmp_path / "rec.mraw")
    x = _cihx_xml(tmp_path / "rec.cihx")
    assert (x.find("recordInfo/recordRate").text, x.find("frameInfo/skipFrame").text) == \
        ("15000", "100")
    with VideoReader(tmp_path / "rec.mraw") as v:
        assert v.fps == 150.0 and v.fps_source == "header (record rate / save step)"
        assert v.info["record_rate"] == 15000 and v.info["save_step"] == 100
    with VideoReader(tmp_path / "rec.cihx", fps=1000) as v:      # the override wins
        assert (v.fps, v.fps_source) == (1000.0, "given")


def test_photron_16bit_with_high_side_bits_and_a_cih_save_step(tmp_path):
    """pyMRAW's own writer: 12-bit values in the high bits of 16 (EffectiveBit Side
    Higher) come back as the 12-bit values; the .cih's Save Step divides the rate."""
    import pyMRAW

    rng = np.random.default_rng(3)
    vals = rng.integers(0, 4096, (5, 6, 8)).astype(np.uint16)
    _, cih_path = pyMRAW.save_mraw(vals << 4, str(tmp_path / "hi.cih"), bit_depth=16,
                                   info_dict={"EffectiveBit Side": "Higher",
                                              "Record Rate(fps)": 1000, "Save Step": 4})
    with VideoReader(cih_path, dtype="float32") as v:
        assert (v.bit_depth, v.fps, v.n_frames) == (12, 250.0, 5)
        np.testing.assert_array_equal(_all(v), _f32(vals, 4095))


def test_photron_bad_inputs(tmp_path):
    shutil.copy(DATA / "beam.cihx", tmp_path / "alone.cihx")
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "alone.cihx")
    _one_line(e, "alone.cihx", "no partner", "alone.mraw")
    shutil.copy(DATA / "beam.mraw", tmp_path / "frames.mraw")
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "frames.mraw")
    _one_line(e, "frames.mraw", "no header", "frames.cihx")
    shutil.copy(DATA / "beam.cihx", tmp_path / "cut.cihx")
    (tmp_path / "cut.mraw").write_bytes((DATA / "beam.mraw").read_bytes()[:300000])
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "cut.cihx")
    _one_line(e, "cut.mraw", "holds 1 of the 4 frames", "truncated")


# ----- Phantom .cine (cine-handler) ----------------------------------------------------------
def _cine_frames(path):
    from cine_reader import Cine

    c = Cine(str(path), keep_annotations=False)
    try:
        return c, c.load_frames_batch(c.first_frame_number, c.total_frames).transpose(2, 0, 1)
    finally:
        c.close_file()


def test_cine_keeps_12_bit_linear_data_at_the_header_rate():
    c, raw = _cine_frames(DATA / "data_small_cine.cine")
    assert raw.shape == (40, 32, 256) and raw.dtype == np.uint16 and raw.max() > 255
    assert c.camera_setup.FrameRate == 100
    assert c.frame_rate > 1e100          # the library prefers a float field this file lacks
    with VideoReader(DATA / "data_small_cine.cine", dtype="float32") as v:
        assert (v.kind, v.width, v.height, v.n_frames, v.bit_depth) == \
            ("phantom", 256, 32, 40, 12)
        assert (v.fps, v.fps_source) == (100.0, "header")
        assert v.info["stamp_fps"] == pytest.approx(100, rel=1e-4)   # the frames' stamps agree
        f = _all(v)
    np.testing.assert_array_equal(f, _f32(raw, 4095))
    assert len(np.unique(f)) > 256
    with VideoReader(DATA / "data_small_cine.cine", frames="10:20") as v:
        u = _all(v)
        assert v.n_frames == 10
        np.testing.assert_array_equal(v.read(0), u[0])
    np.testing.assert_array_equal(u, _u8(raw[10:20], 4095))
    # not FFmpeg's decode (OpenCV's): the packed 10-bit codes as stored, companded
    cap = cv2.VideoCapture(str(DATA / "data_small_cine.cine"), cv2.CAP_FFMPEG)
    ok, ff = cap.read()
    cap.release()
    if ok:
        assert not np.array_equal(cv2.cvtColor(ff, cv2.COLOR_BGR2GRAY), _u8(raw[0], 4095))


def _uncompressed_cine(src: Path, dst: Path, frames: np.ndarray, n: int) -> None:
    """``src`` rewritten with its first ``n`` frames as plain 16-bit, 12 significant
    bits (no packing), rows bottom-up as a DIB stores them."""
    b = bytearray(src.read_bytes())
    off_ih, off_setup, off_io = struct.unpack_from("<III", b, 24)
    h, w = frames.shape[1:]
    struct.pack_into("<I", b, 12, n)                     # ImageCount
    struct.pack_into("<I", b, 20, n)                     # TotalImageCount
    struct.pack_into("<I", b, off_ih + 16, 0)            # biCompression: none
    struct.pack_into("<I", b, off_ih + 20, h * w * 2)    # biSizeImage
    struct.pack_into("<I", b, off_setup + 896, 12)       # RealBPP
    first = struct.unpack_from("<Q", b, off_io)[0]
    ann = struct.unpack_from("<I", b, first)[0]
    annotation = bytearray(b[first:first + ann])
    struct.pack_into("<I", annotation, ann - 4, h * w * 2)
    head = b[:off_io + 8 * n]
    pos, body = off_io + 8 * n, bytearray()
    for k in range(n):
        struct.pack_into("<Q", head, off_io + 8 * k, pos + len(body))
        body += annotation + np.ascontiguousarray(frames[k][::-1]).astype("<u2").tobytes()
    dst.write_bytes(bytes(head) + bytes(body))


def test_an_uncompressed_cine_is_read_top_down(tmp_path):
    """Plain 16-bit frames are stored bottom-up (Vision Research's reader and pycine
    flip them); the reader returns the packed file's orientation."""
    _, raw = _cine_frames(DATA / "data_small_cine.cine")
    _uncompressed_cine(DATA / "data_small_cine.cine", tmp_path / "plain.cine", raw, 5)
    _, lib = _cine_frames(tmp_path / "plain.cine")
    np.testing.assert_array_equal(lib, raw[:5, ::-1])           # the library leaves rows as stored
    with VideoReader(tmp_path / "plain.cine", dtype="float32") as v:
        assert (v.bit_depth, v.n_frames, v.info["compression"]) == (12, 5, 0)
        np.testing.assert_array_equal(_all(v), _f32(raw[:5], 4095))


def test_a_cine_that_is_not_one(tmp_path):
    (tmp_path / "junk.cine").write_bytes(b"CI" + bytes(100))
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "junk.cine")
    _one_line(e, "junk.cine", "not a Phantom .cine")


# ----- image sequences ------------------------------------------------------------------
def test_a_folder_of_8bit_pngs_in_natural_order(tmp_path):
    rng = np.random.default_rng(0)
    imgs = {k: rng.integers(0, 256, (12, 16), dtype=np.uint8) for k in (1, 2, 9, 10, 11)}
    for k, a in imgs.items():
        cv2.imwrite(str(tmp_path / f"img_{k}.png"), a)
    (tmp_path / "notes.txt").write_text("not an image")
    with VideoReader(tmp_path, fps=50) as v:
        assert (v.kind, v.n_frames, v.fps, v.fps_source, v.bit_depth) == \
            ("image sequence", 5, 50.0, "given", 8)
        assert [p.name for p in v.files] == [f"img_{k}.png" for k in (1, 2, 9, 10, 11)]
        got = _all(v)
    expect = np.stack([cv2.imread(str(tmp_path / f"img_{k}.png"), cv2.IMREAD_UNCHANGED)
                       for k in (1, 2, 9, 10, 11)])
    np.testing.assert_array_equal(got, expect)
    np.testing.assert_array_equal(got, np.stack(list(imgs.values())))
    with VideoReader(tmp_path, fps=50, frames=slice(1, 4), dtype="float32") as v:
        np.testing.assert_array_equal(_all(v), expect[1:4].astype(np.float32))
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path)
    _one_line(e, str(tmp_path), "fps")


def test_a_printf_pattern_of_16bit_tiffs(tmp_path):
    import tifffile

    rng = np.random.default_rng(1)
    for k in range(4):
        tifffile.imwrite(tmp_path / f"f_{k:04d}.tif",
                         rng.integers(0, 65536, (10, 14), dtype=np.uint16))
    tifffile.imwrite(tmp_path / "f_12.tif", np.zeros((10, 14), np.uint16))   # not %04d
    raw = np.stack([tifffile.imread(tmp_path / f"f_{k:04d}.tif") for k in range(4)])
    pattern = tmp_path / "f_%04d.tif"
    with VideoReader(pattern, fps=25.0) as v:
        assert (v.n_frames, v.bit_depth) == (4, 16)
        np.testing.assert_array_equal(_all(v), _u8(raw, 65535))
    with VideoReader(str(pattern), fps=25.0, dtype="float32", frames="1:3") as v:
        np.testing.assert_array_equal(_all(v), _f32(raw[1:3], 65535))


def test_12bit_data_in_16bit_pngs_warns_and_takes_bit_depth(tmp_path):
    from PIL import Image

    rng = np.random.default_rng(2)
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"p{k}.png"), rng.integers(0, 4096, (8, 8), dtype=np.uint16))
    raw = np.stack([np.array(Image.open(tmp_path / f"p{k}.png")) for k in range(3)])
    assert raw.max() > 255
    with pytest.warns(UserWarning, match="bit_depth=12"):
        VideoReader(tmp_path, fps=10).close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with VideoReader(tmp_path, fps=10, bit_depth=12, dtype="float32") as v:
            assert v.bit_depth == 12
            np.testing.assert_array_equal(_all(v), _f32(raw, 4095))


def test_a_colour_png_sequence_by_channel(tmp_path):
    rng = np.random.default_rng(4)
    bgr = rng.integers(0, 256, (3, 9, 11, 3), dtype=np.uint8)
    for k, a in enumerate(bgr):
        cv2.imwrite(str(tmp_path / f"c{k}.png"), a)
    with VideoReader(tmp_path, fps=5) as v:
        np.testing.assert_array_equal(_all(v), [cv2.cvtColor(a, cv2.COLOR_BGR2GRAY) for a in bgr])
    for ch, i in (("r", 2), ("g", 1), ("b", 0)):
        with VideoReader(tmp_path, fps=5, channel=ch) as v:
            np.testing.assert_array_equal(_all(v), bgr[..., i])


def test_image_sequence_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "empty", fps=10)
    _one_line(e, "empty", "empty folder")
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "empty" / "img_%04d.png", fps=10)
    _one_line(e, "img_%04d.png", "matches no file")
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    cv2.imwrite(str(mixed / "a.png"), np.zeros((4, 4), np.uint8))
    cv2.imwrite(str(mixed / "b.tif"), np.zeros((4, 4), np.uint8))
    with pytest.raises(VideoError) as e:
        VideoReader(mixed, fps=10)
    _one_line(e, "mixes png and tiff")
    with pytest.raises(VideoError) as e:
        VideoReader(mixed / "a.png", fps=10)
    _one_line(e, "a.png", "one image")
    sizes = tmp_path / "sizes"
    sizes.mkdir()
    cv2.imwrite(str(sizes / "s1.png"), np.zeros((4, 4), np.uint8))
    cv2.imwrite(str(sizes / "s2.png"), np.zeros((4, 5), np.uint8))
    with VideoReader(sizes, fps=10) as v, pytest.raises(VideoError) as e:
        _all(v)
    _one_line(e, "s2.png", "s1.png")
    gaps = tmp_path / "gaps"
    gaps.mkdir()
    for k in (0, 1, 3):
        cv2.imwrite(str(gaps / f"g{k}.png"), np.zeros((4, 4), np.uint8))
    with pytest.warns(UserWarning, match="1 number"):
        VideoReader(gaps / "g%d.png", fps=10).close()


# ----- arrays ------------------------------------------------------------------------
def test_frames_from_an_array():
    rng = np.random.default_rng(5)
    grey = rng.integers(0, 256, (6, 7, 8), dtype=np.uint8)
    with VideoReader.from_array(grey, fps=30) as v:
        assert (v.kind, v.path, v.n_frames, v.fps, v.fps_source) == ("array", None, 6, 30.0, "given")
        got = _all(v)
        np.testing.assert_array_equal(got, grey)
        got[0, 0, 0] ^= 1
    np.testing.assert_array_equal(VideoReader(grey, fps=30).read(0), grey[0])  # a copy: untouched
    rgb = rng.integers(0, 256, (4, 5, 6, 3), dtype=np.uint8)
    with VideoReader(rgb, fps=30) as v:
        np.testing.assert_array_equal(_all(v), [cv2.cvtColor(a, cv2.COLOR_RGB2GRAY) for a in rgb])
    with VideoReader.from_array(rgb, fps=30, channel="r", frames_range="1:3") as v:
        np.testing.assert_array_equal(_all(v), rgb[1:3, ..., 0])
    deep = rng.integers(0, 4096, (3, 4, 5), dtype=np.uint16)
    with VideoReader.from_array(deep, fps=30, bit_depth=12) as v:
        np.testing.assert_array_equal(_all(v), _u8(deep, 4095))
    with pytest.raises(VideoError) as e:
        VideoReader(grey)
    _one_line(e, "array", "fps")
    with pytest.raises(VideoError) as e:
        VideoReader(grey.astype(np.float32), fps=3)
    _one_line(e, "uint8 or uint16")
    with pytest.raises(VideoError) as e:
        VideoReader(grey, fps=3, channel="g")
    _one_line(e, "monochrome")


# ----- OpenCV containers ---------------------------------------------------------------
def _speckle(n, h=48, w=64, seed=6):
    rng = np.random.default_rng(seed)
    base = cv2.GaussianBlur(rng.normal(128, 60, (h, w + n)).astype(np.float32), (0, 0), 1.2)
    return [np.clip(base[:, k:k + w], 0, 255).astype(np.uint8) for k in range(n)]


def _cv_frames(path):
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(f)
    cap.release()
    return out


def test_an_8bit_video_reads_as_before(tmp_path):
    path = tmp_path / "v.avi"
    with VideoWriter(path, 30.0, (64, 48), codec="mjpg") as vw:
        for f in _speckle(12):
            vw.write(f)
    expect = np.stack([cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in _cv_frames(path)])
    with VideoReader(path) as v:
        assert (v.kind, v.fps, v.fps_source, v.bit_depth, v.n_frames) == \
            ("opencv", 30.0, "container", 8, 12)
        got = _all(v)
        assert got.dtype == np.uint8
        np.testing.assert_array_equal(got, expect)
        np.testing.assert_array_equal(v.read(5), expect[5])
        np.testing.assert_array_equal(_all(v), expect)              # iterating again
    with VideoReader(path, dtype="float32") as v:
        np.testing.assert_array_equal(_all(v), expect.astype(np.float32))
    with VideoReader(path, frames="3:9", fps=120) as v:
        assert (v.n_frames, v.fps, v.fps_source) == (6, 120.0, "given")
        np.testing.assert_array_equal(_all(v), expect[3:9])
        np.testing.assert_array_equal(v.read(0), expect[3])
    with VideoReader(path, frames=slice(-4, None, 2)) as v:
        assert (v.n_frames, v.fps, v.fps_source) == (2, 15.0, "container / step 2")
        np.testing.assert_array_equal(_all(v), expect[8::2])
    assert check_decodes(path) == 12
    with pytest.raises(VideoError) as e:
        VideoReader(path, frames="5:13")
    _one_line(e, "v.avi", "out of bounds", "12 frames")
    with pytest.raises(VideoError) as e:
        VideoReader(path).read(12)
    _one_line(e, "no frame 12")


def test_a_colour_video_by_channel(tmp_path):
    rng = np.random.default_rng(7)
    bgr = [rng.integers(0, 256, (32, 48, 3), dtype=np.uint8) for _ in range(4)]
    path = tmp_path / "c.avi"
    w = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"FFV1"), 10.0,
                        (48, 32), True)
    for f in bgr:
        w.write(f)
    w.release()
    dec = _cv_frames(path)
    for ch, i in (("r", 2), ("g", 1), ("b", 0)):
        with VideoReader(path, channel=ch) as v:
            np.testing.assert_array_equal(_all(v), [f[..., i] for f in dec])
    with VideoReader(path, channel="grey") as v:
        np.testing.assert_array_equal(_all(v), [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in dec])


def _ffv1(path, frames, pix, rate=25):
    import av

    with av.open(str(path), "w") as c:
        s = c.add_stream("ffv1", rate=rate)
        s.width, s.height, s.pix_fmt = frames.shape[2], frames.shape[1], pix
        for a in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(a, format=pix)):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


@pytest.mark.parametrize("pix, bits", [("gray16le", 16), ("gray12le", 12)])
def test_a_deep_ffv1_video_is_read_at_full_depth(tmp_path, pix, bits):
    rng = np.random.default_rng(8)
    raw = rng.integers(0, 1 << bits, (30, 24, 32), dtype=np.uint16)
    path = tmp_path / "deep.mkv"
    _ffv1(path, raw, pix)
    assert _cv_frames(path)[0].dtype == np.uint8               # what OpenCV alone makes of it
    full = (1 << bits) - 1
    expect = _f32(raw, full)
    with VideoReader(path, dtype="float32") as v:
        assert (v.bit_depth, v.n_frames, v.fps) == (bits, 30, 25.0)
        np.testing.assert_array_equal(_all(v), expect)
        for k in (17, 3, 29, 0):                                  # seeks both ways
            np.testing.assert_array_equal(v.read(k), expect[k])
    with VideoReader(path, frames="20:26") as v:
        np.testing.assert_array_equal(_all(v), _u8(raw[20:26], full))


def test_a_container_whose_rate_and_stamps_disagree_warns(tmp_path):
    frames = _speckle(30, 48, 64)
    stamps = np.arange(30) / 60.0
    stamps[10:] += 2 / 60.0                                   # two frames dropped
    for name, t in (("cfr.mp4", None), ("vfr.mp4", stamps)):
        with VideoWriter(tmp_path / name, 60.0, (64, 48), codec="h264", timestamps=t) as vw:
            for f in frames:
                vw.write(f)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        VideoReader(tmp_path / "cfr.mp4").close()
    with pytest.warns(UserWarning, match=r"vfr\.mp4: the container's frame rate .* disagree"):
        with VideoReader(tmp_path / "vfr.mp4") as v:
            assert v.fps < 59.5 and v.n_frames == 30


# ----- the common arguments and errors -----------------------------------------------------
def test_bad_arguments_are_one_line_errors(tmp_path):
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "none.avi")
    _one_line(e, "not found", "none.avi")
    (tmp_path / "x.foo").write_bytes(b"not a video at all")
    with pytest.raises(VideoError) as e:
        VideoReader(tmp_path / "x.foo")
    _one_line(e, "x.foo", "unknown suffix '.foo'")
    cine = DATA / "data_small_cine.cine"
    for kw, words in (({"frames": "30:41"}, ("out of bounds", "40 frames")),
                      ({"frames": "10"}, ("not a range",)),
                      ({"frames": "a:b"}, ("not a range",)),
                      ({"frames": "::0"}, ("step",)),
                      ({"frames": [1, 2]}, ("slice",)),
                      ({"channel": "r"}, ("monochrome",)),
                      ({"channel": "alpha"}, ("channel",)),
                      ({"dtype": "uint16"}, ("dtype",)),
                      ({"fps": -3}, ("fps",)),
                      ({"bit_depth": 17}, ("bit_depth",))):
        with pytest.raises(VideoError) as e:
            VideoReader(cine, **kw)
        _one_line(e, "data_small_cine.cine", *words)
    with VideoReader(cine, frames="-5:", fps=250) as v:
        assert (v.n_frames, v.fps, v.fps_source) == (5, 250.0, "given")
        with pytest.raises(VideoError) as e:
            v.read(5)
        _one_line(e, "no frame 5")
    assert check_decodes(cine) == 40
