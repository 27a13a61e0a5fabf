"""Benchmark: DIC and KLT on real photographs moved by known band-limited motions through H.264.

    .venv/bin/python benchmarks/bench_textures.py [--frames 150] [--roles tune,report]
        [--mbps 12] [--out DIR]

Seeds (fixed here, before any result was seen): **tune seeds 1, 2** — every
choice made by looking at errors (DIC's interpolation, subset weighting,
periodic-texture threshold) was made on them only; **report seeds 11, 12** —
the printed headline. A seed draws, per texture, the crop of the photograph,
the motion and the sensor noise.

Textures: eight photographs of scikit-image's ``skimage.data`` that no one here
made (camera, brick, grass, gravel, astronaut, coffee, chelsea, coins; colour
ones to grey by ``rgb2gray``; rocket was left out on its statistics alone: nine
crops in ten hold fewer than 3 textured points, it is mostly sky). Each (texture, seed) is one 320 × 256 video of
``--frames`` frames at 120 fps:

* **motion** — the whole frame moves rigidly by (u(t), v(t)), each axis a sum
  of three sinusoids (2–14 Hz, amplitude 0.15–0.6 px each: up to ~1.8 px,
  every sub-pixel phase visited), known exactly;
* **shift** — an exact Fourier (sinc) shift of a window of the photograph
  32 px larger on every side, mirror-extended so its periodic extension is
  continuous, then cropped (the wrap-around and mirror seams stay outside);
* **camera** — the optics' blur, a Gaussian of σ = 0.8 px (applied with the
  shift, in the Fourier domain), sensor noise σ = 1.5 grey levels (the
  renderer's default), rounding to 8 bits;
* **codec** — H.264 through the repository's :class:`trussnb.io.video.VideoWriter`
  (libx264, its default preset, GOP and rate control) at ``--mbps`` (default
  12 Mbit/s, 1.22 bit per pixel: the lowest of 8, 12, 16, 24 Mbit/s at which the
  codec's own error, decoded minus encoded frames, stays within the sensor
  noise, RMS ≤ 1.5 grey levels, for every texture: 1.35–1.49 on tune seed 1,
  chosen on image quality alone), read back by
  :class:`~trussnb.io.video.VideoReader`. ``--mbps 0`` is the writer's default
  rate, :func:`trussnb.io.video.h264_bitrate` (1.66 Mbit/s here, 0.17 bit per
  pixel, a phone's 1080p slow-motion profile): its codec error is 2.3–3.7 grey
  levels, and at 0.17 bit per pixel most blocks are copied from the previous
  frame by quarter-pixel motion vectors, so the video itself no longer holds
  the motion to 0.02 px (tracking errors of 0.1–0.3 px for both trackers).

Points: on a 5 × 4 grid of candidates, those whose 41 px reference patch is
textured both ways (grey std > 15, the structure tensor's eigenvalues within
5:1, the smaller > 2 grey²/px²), up to 6, chosen on the first frame alone
before any tracker sees it (a crop with fewer than 3 is drawn again).

Trackers, the repository's defaults for a 1920-wide video (the camera the
schema's pixel sizes are for, :func:`trussnb.stages.track.tracking_settings`
of 1920: 41 px ROI and subset, 11 px LK window, 2 levels), on these small
frames:

* **DIC affine** — :func:`trussnb.stages.video_tracking.track_subsets` with
  ``shape="affine"`` (41 px subsets, the first-order warp: the stage's tracker
  before ``tracking.dic_shape``, whose default is now the translation);
* **DIC** — :func:`trussnb.method.dic.match_subsets` with
  ``shape=TRACK_SHAPE`` ("translation", recommended for the stage) on the same
  frames read the way ``track_subsets`` reads them (``VideoReader(...,
  dtype="float32")``), everything else its defaults;
* **KLT** — :func:`trussnb.stages.video_tracking.track_video` (ME features,
  forward-backward check, both filters).

Printed per role, per texture and overall: RMS error [px] (over seeds, points,
frames after the first and both axes); bias [px], a texture's systematic error:
the mean error over its seeds, points and frames, the larger of the two axes'
(the overall row: the worst texture's); for DIC also ``pt`` [px], the largest
single point's mean error over frames (it holds the reference frame's own
noise, common to every frame of that point: expected about 0.7 x the point's
RMS without any systematic error); the ratio DIC / KLT of the RMS; DIC subsets
flagged periodic (:attr:`trussnb.method.dic.SubsetTracks.periodic`) and values
lost. Targets (issue 30): DIC ≤ 0.02 px RMS overall, no texture with a bias
above 0.01 px.
"""
from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

import numpy as np
from skimage import color, data

from trussnb.io.video import VideoReader, VideoWriter, h264_bitrate
from trussnb.method.dic import TRACK_SHAPE, match_subsets
from trussnb.stages.track import tracking_settings
from trussnb.stages.video_tracking import track_subsets, track_video

#: Seeds every choice was made on / the seeds of the printed headline.
TUNE_SEEDS = (1, 2)
REPORT_SEEDS = (11, 12)
TEXTURES = ("camera", "brick", "grass", "gravel", "astronaut", "coffee", "chelsea", "coins")
W, H, FPS = 320, 256, 120.0
MARGIN = 32                   # px of photograph beyond the frame on every side
BLUR = 0.8                    # optics, σ [px]
NOISE = 1.5                   # sensor noise, σ [grey levels]
ROI = 41                      # px: the schema's ROI / subset at 1920 wide (checked in main)


def grey(name: str) -> np.ndarray:
    """The photograph ``name`` of ``skimage.data`` as grey levels 0–255 (float)."""
    img = getattr(data, name)()
    if img.ndim == 3:
        img = color.rgb2gray(img[..., :3]) * 255.0
    img = np.asarray(img, float)
    return img * 255.0 if img.max() <= 1.0 else img


def motion(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 2) [px] rigid motion (u, v) at 120 fps: three sinusoids per axis."""
    t = np.arange(n) / FPS
    m = np.zeros((n, 2))
    for ax in range(2):
        f = rng.uniform(2.0, 14.0, 3)
        a = rng.uniform(0.15, 0.6, 3)
        ph = rng.uniform(0.0, 2 * np.pi, 3)
        m[:, ax] = (a * np.sin(2 * np.pi * f * t[:, None] + ph)).sum(1)
    return m


def _textured(patch: np.ndarray) -> bool:
    gy, gx = np.gradient(patch)
    J = np.array([[np.mean(gx * gx), np.mean(gx * gy)], [np.mean(gx * gy), np.mean(gy * gy)]])
    lo, hi = np.linalg.eigvalsh(J)
    return bool(patch.std() > 15 and lo > 0.2 * hi and lo > 2.0)


def points(frame0: np.ndarray) -> np.ndarray:
    """Up to 6 textured points (u, v) on a 5 × 4 grid of candidates of the first frame."""
    h = ROI // 2
    cand = [(u, v) for v in np.linspace(50, H - 51, 4) for u in np.linspace(50, W - 51, 5)]
    ok = [(u, v) for u, v in cand
          if _textured(frame0[int(v) - h:int(v) + h + 1, int(u) - h:int(u) + h + 1])]
    return np.array(ok[:6], float).reshape(-1, 2)


def make_video(path: Path, name: str, seed: int, n: int, mbps: float = 12.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """Write the video of texture ``name`` and ``seed``; (points (k, 2), truth (n, 2)) [px]."""
    rng = np.random.default_rng([seed, TEXTURES.index(name)])
    img = grey(name)
    hh, ww = H + 2 * MARGIN, W + 2 * MARGIN
    if img.shape[0] < hh or img.shape[1] < ww:
        img = np.pad(img, ((0, max(hh - img.shape[0], 0)), (0, max(ww - img.shape[1], 0))),
                     mode="symmetric")
    fy, fx = np.fft.fftfreq(2 * hh)[:, None], np.fft.rfftfreq(2 * ww)[None, :]
    blur = np.exp(-2 * (np.pi * BLUR) ** 2 * (fx ** 2 + fy ** 2))
    for _ in range(50):                       # a crop with at least 3 textured points
        y0 = int(rng.integers(0, img.shape[0] - hh + 1))
        x0 = int(rng.integers(0, img.shape[1] - ww + 1))
        win = img[y0:y0 + hh, x0:x0 + ww]
        F = np.fft.rfft2(np.block([[win, win[:, ::-1]], [win[::-1], win[::-1, ::-1]]])) * blur
        first = np.fft.irfft2(F, s=(2 * hh, 2 * ww))[MARGIN:MARGIN + H, MARGIN:MARGIN + W]
        pts = points(first)
        if len(pts) >= 3:
            break
    else:
        raise RuntimeError(f"{name}: no crop with 3 textured points")
    m = motion(rng, n)
    with VideoWriter(path, FPS, (W, H), codec="h264", bitrate_mbps=mbps) as vw:
        for u, v in m:
            sh = np.fft.irfft2(F * np.exp(-2j * np.pi * (fx * u + fy * v)), s=(2 * hh, 2 * ww))
            fr = sh[MARGIN:MARGIN + H, MARGIN:MARGIN + W] + rng.normal(0.0, NOISE, (H, W))
            vw.write(np.clip(np.rint(fr), 0, 255).astype(np.uint8))
    return pts, m - m[0]


def run_role(root: Path, seeds, n: int, s, mbps: float) -> dict:
    """Track every texture of every seed: per texture, the errors of DIC and KLT."""
    out = {}
    for name in TEXTURES:
        rec = {"DIC affine": [], "DIC": [], "KLT": [], "periodic": 0, "subsets": 0}
        for seed in seeds:
            path = root / f"{name}_{seed}.mp4"
            pts, truth = make_video(path, name, seed, n, mbps)
            labels = [f"{name}{seed}_{k}" for k in range(len(pts))]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                dd = track_subsets(path, pts, labels, subset=s.roi_size, progress=False,
                                   shape="affine")
                with VideoReader(path, dtype="float32") as r:
                    dm = match_subsets(iter(r), pts, labels, subset=s.roi_size,
                                       shape=TRACK_SHAPE)
                dk = track_video(path, pts, labels, settings=s, progress=False)
            k = min(len(truth), dd.sizes["time"], len(dm.displacement), dk.sizes["time"])
            rec["DIC affine"].append(dd.displacement_px.values[:k] - truth[:k, None])
            rec["DIC"].append(dm.displacement[:k] - truth[:k, None])
            rec["KLT"].append(dk.displacement_px.values[:k] - truth[:k, None])
            rec["periodic"] += int(dm.periodic.sum())
            rec["subsets"] += len(pts)
        out[name] = rec
    return out


def _stats(errs: list[np.ndarray]) -> tuple[float, float, float, int]:
    """(RMS, bias, worst point's mean [px], lost values) of (time, point, axis) errors."""
    e = np.concatenate([x[1:].reshape(-1, 2) for x in errs])   # frame 0 is 0 by definition
    point = max(float(np.nanmax(np.abs(np.nanmean(x[1:], axis=0)))) for x in errs)
    return (float(np.sqrt(np.nanmean(e ** 2))), float(np.nanmax(np.abs(np.nanmean(e, 0)))),
            point, int(np.isnan(e).sum()))


KINDS = ("DIC affine", "DIC", "KLT")


def report(role: str, seeds, res: dict) -> dict:
    """Print one role's table; return its overall numbers."""
    print(f"\n{role} seeds {', '.join(map(str, seeds))} (RMS, bias, pt [px]; DIC: "
          f"shape={TRACK_SHAPE!r}; DIC affine: track_subsets, shape='affine'):")
    print(f"  {'texture':10s} {'DIC affine':>9s} {'bias':>7s} {'pt':>7s} | {'DIC':>7s} "
          f"{'bias':>7s} {'pt':>7s} | {'KLT':>7s} {'bias':>7s} | DIC/KLT  periodic  lost")
    allv = {k: [] for k in KINDS}
    worst = {k: 0.0 for k in KINDS}
    worst_pt = {k: 0.0 for k in KINDS}
    for name, r in res.items():
        st = {k: _stats(r[k]) for k in KINDS}
        for k in KINDS:
            allv[k] += r[k]
            worst[k] = max(worst[k], st[k][1])
            worst_pt[k] = max(worst_pt[k], st[k][2])
        (sr, sb, sp, _), (dr, db, dp, dl), (kr, kb, _, kl) = (st[k] for k in KINDS)
        flag = "  <- DIC bias > 0.01" if db > 0.01 else ""
        print(f"  {name:10s} {sr:9.4f} {sb:7.4f} {sp:7.4f} | {dr:7.4f} {db:7.4f} {dp:7.4f} | "
              f"{kr:7.4f} {kb:7.4f} | {dr / kr:7.2f}  {r['periodic']:2d} of {r['subsets']:2d}  "
              f"{dl}/{kl}{flag}")
    (sr, *_), (dr, *_), (kr, *_) = (_stats(allv[k]) for k in KINDS)
    print(f"  {'overall':10s} {sr:9.4f} {worst['DIC affine']:7.4f} {worst_pt['DIC affine']:7.4f} | "
          f"{dr:7.4f} {worst['DIC']:7.4f} {worst_pt['DIC']:7.4f} | {kr:7.4f} "
          f"{worst['KLT']:7.4f} | {dr / kr:7.2f}  (bias, pt: the worst texture's)")
    return {"stage": sr, "dic": dr, "klt": kr, "stage_bias": worst["DIC affine"],
            "dic_bias": worst["DIC"], "klt_bias": worst["KLT"], "dic_pt": worst_pt["DIC"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--roles", default="tune,report",
                    help="comma-separated: tune (seeds 1, 2), report (seeds 11, 12)")
    ap.add_argument("--mbps", type=float, default=12.0,
                    help="H.264 bit rate [Mbit/s] (default 12; 0: the writer's default)")
    ap.add_argument("--out", default=None, help="folder for the videos (default: a temporary one)")
    a = ap.parse_args()
    s = tracking_settings(None, 1920)
    assert s.roi_size == ROI, s.roi_size
    roles = [r.strip() for r in a.roles.split(",") if r.strip()]
    seeds = {"tune": TUNE_SEEDS, "report": REPORT_SEEDS}
    print(f"{len(TEXTURES)} photographs of skimage.data, {W}x{H}, {a.frames} frames at "
          f"{FPS:g} fps, H.264 at {a.mbps or h264_bitrate(W, H, FPS):.2f} Mbit/s; DIC {s.roi_size} px subsets, KLT "
          f"{s.detector} in a {s.roi_size} px ROI, {s.win_size} px window, {s.levels} levels")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(a.out) if a.out else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        total = {}
        for role in roles:
            res = run_role(root, seeds[role], a.frames, s, a.mbps)
            total[role] = report(role, seeds[role], res)
    if "report" in total:
        t = total["report"]
        print(f"\nheadline (report seeds {', '.join(map(str, REPORT_SEEDS))}): DIC "
              f"(shape={TRACK_SHAPE!r}) {t['dic']:.4f} px RMS (target <= 0.02: "
              f"{'met' if t['dic'] <= 0.02 else 'missed'}), worst texture bias "
              f"{t['dic_bias']:.4f} px (target <= 0.01: "
              f"{'met' if t['dic_bias'] <= 0.01 else 'missed'}; worst single point "
              f"{t['dic_pt']:.4f}); KLT {t['klt']:.4f} px RMS, worst bias {t['klt_bias']:.4f}; "
              f"DIC / KLT {t['dic'] / t['klt']:.2f}; DIC affine {t['stage']:.4f} px "
              f"RMS, worst bias {t['stage_bias']:.4f}")


if __name__ == "__main__":
    main()
