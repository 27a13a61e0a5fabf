"""Tracking accuracy and speed on clean targets the renderer did not make.

    .venv/bin/python benchmarks/bench_clean_targets.py [--frames 240] [--out DIR]

The video: a 1920 x 1080 mosaic of 16 patches of real photographs from
scikit-image's data (camera, astronaut, coffee, chelsea, rocket, brick, grass,
gravel, ...; 8-bit grey, optics blur σ 0.8 px; textured in both directions where
tracked, as a target is), each moving by its own known
sub-pixel motion (two sinusoids per axis, amplitude up to 0.6 px), applied by
an exact Fourier shift, stored lossless (FFV1). Tune images (other patches,
other motions, seed 1) choose plain KLT's best window and pyramid. The report
images are seed 3 (``--seed``): seed 2's were looked at while the targets'
texture rule was set, so they count as tune images.

Trackers, each on the same report video, every patch's centre:

* **trussnb KLT** — ``trussnb track``'s defaults (ME features in a 41 px ROI,
  11 px LK window, 2 levels, forward-backward check, both filters);
* **plain KLT, trussnb's settings** — ``goodFeaturesToTrack`` in the ROI and
  ``calcOpticalFlowPyrLK`` with the same window and levels, the features'
  mean, no filters (OpenCV as a user would call it);
* **plain KLT, best on tune** — the same with the window and levels that gave
  the lowest RMS on the tune images;
* **trussnb DIC** — IC-GN on ZNSSD, 41 px subsets (``--detector DIC``).

Prints each tracker's RMS error [px] over points, frames and axes, the ratio
to the best plain KLT (target: DIC ≤ 0.75) and the tracking rates against
the decode-only rate of the same file measured in the same run (targets: DIC
≥ 0.3, KLT ≥ 0.5). Median of ``--repeats`` timings.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage
from skimage import color, data

from trussnb.io.video import VideoReader, VideoWriter
from trussnb.stages.video_tracking import track_subsets
from trussnb.stages.track import track_points_file, tracking_settings

W, H, N_PT, PATCH = 1920, 1080, 16, 160
NAMES = ("camera", "astronaut", "coffee", "chelsea", "rocket", "brick", "grass", "gravel",
         "moon", "text", "coins", "page", "cell", "hubble_deep_field", "immunohistochemistry",
         "retina", "clock", "cat")


def _grey(name):
    img = getattr(data, name)()
    if img.ndim == 3:
        img = color.rgb2gray(img[..., :3]) * 255.0
    img = np.asarray(img, float)
    if img.max() <= 1.0:
        img = img * 255.0
    return img


def _patches(seed):
    """16 textured 160 x 160 patches from random places of the images: a target is
    textured where it is tracked (its central 41 x 41 px: grey std > 20, the structure
    tensor's eigenvalues within 4:1 and the smaller > 4 grey²/px²), chosen on the
    image alone, before any tracker sees it."""
    rng = np.random.default_rng([seed, 1])
    out = []
    pool = [_grey(n) for n in NAMES]
    while len(out) < N_PT:
        img = pool[rng.integers(len(pool))]
        if min(img.shape[:2]) < PATCH + 2:
            continue
        y = rng.integers(0, img.shape[0] - PATCH)
        x = rng.integers(0, img.shape[1] - PATCH)
        p = ndimage.gaussian_filter(img[y:y + PATCH, x:x + PATCH], 0.8)
        c = p[PATCH // 2 - 20:PATCH // 2 + 21, PATCH // 2 - 20:PATCH // 2 + 21]
        gy, gx = np.gradient(c)
        J = np.array([[np.mean(gx * gx), np.mean(gx * gy)], [np.mean(gx * gy), np.mean(gy * gy)]])
        lo, hi = np.linalg.eigvalsh(J)
        # a target: textured where it is tracked, in both directions (structure tensor)
        if c.std() > 20 and lo > 0.25 * hi and lo > 4.0:
            out.append(p)
    return out


def _motions(seed, n):
    rng = np.random.default_rng([seed, 2])
    t = np.arange(n) / 120.0
    m = np.zeros((n, N_PT, 2))
    for i in range(N_PT):
        for ax in range(2):
            f = rng.uniform(2, 20, 2)
            a = rng.uniform(0.1, 0.3, 2)
            ph = rng.uniform(0, 2 * np.pi, 2)
            m[:, i, ax] = (a * np.sin(2 * np.pi * f * t[:, None] + ph)).sum(1)
    return m - m[:1]


def make_video(path: Path, seed: int, n: int):
    """The mosaic video and the patch centres (u, v) and true motions (n, 16, 2)."""
    patches = _patches(seed)
    motion = _motions(seed, n)
    centres = np.array([[(i % 8 + 0.5) * W / 8, (i // 8 + 0.5) * H / 2 + (i % 2) * 60 - 30]
                        for i in range(N_PT)])
    F = [np.fft.fft2(p) for p in patches]
    bg = np.full((H, W), 110.0)
    with VideoWriter(path, 120.0, (W, H), codec="ffv1") as vw:
        for k in range(n):
            img = bg.copy()
            for i, c in enumerate(centres):
                du, dv = motion[k, i]
                sh = np.real(np.fft.ifft2(ndimage.fourier_shift(F[i], (dv, du))))
                x0, y0 = int(c[0]) - PATCH // 2, int(c[1]) - PATCH // 2
                img[y0:y0 + PATCH, x0:x0 + PATCH] = sh
            vw.write(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    # a patch's pixel (x0 + j) shows texture j: the centre point is the patch's middle
    centres = np.array([[int(c[0]) - PATCH // 2 + PATCH / 2 - 0.5,
                         int(c[1]) - PATCH // 2 + PATCH / 2 - 0.5] for c in centres])
    return centres, motion


def plain_klt(video, centres, *, win=11, levels=2, roi=41, max_features=60):
    """OpenCV's pyramidal LK as a user calls it: features in the ROI, their mean motion."""
    frames = iter(VideoReader(video))
    ref = next(frames)
    feats = []
    for c in centres:
        mask = np.zeros_like(ref)
        h = roi // 2
        mask[int(c[1]) - h:int(c[1]) + h + 1, int(c[0]) - h:int(c[0]) + h + 1] = 255
        p = cv2.goodFeaturesToTrack(ref, max_features, 0.01, 3, mask=mask)
        feats.append(p.reshape(-1, 2).astype(np.float32))
    p0 = np.concatenate(feats)
    idx = np.repeat(np.arange(len(centres)), [len(f) for f in feats])
    out = [np.zeros((len(centres), 2))]
    for fr in frames:
        p1, st, _ = cv2.calcOpticalFlowPyrLK(ref, fr, p0.reshape(-1, 1, 2), None,
                                             winSize=(win, win), maxLevel=levels)
        d = p1.reshape(-1, 2) - p0
        ok = st.ravel() == 1
        out.append(np.array([d[(idx == i) & ok].mean(0) for i in range(len(centres))]))
    return np.array(out)


def rms(d, motion):
    n = min(len(d), len(motion))
    e = d[:n] - motion[:n]
    return float(np.sqrt(np.nanmean(e ** 2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=None)
    ap.add_argument("--seed", type=int, default=3,
                    help="the report video's seed (default 3; seed 2 was looked at while "
                         "the targets' texture rule was set, so it is a tune seed now)")
    a = ap.parse_args()
    root = Path(a.out or tempfile.mkdtemp(prefix="clean_targets_"))
    root.mkdir(parents=True, exist_ok=True)
    tune_v, rep_v = root / "tune.avi", root / "report.avi"
    c_tune, m_tune = make_video(tune_v, 1, min(a.frames, 120))
    c_rep, m_rep = make_video(rep_v, a.seed, a.frames)

    # plain KLT's best window and pyramid, chosen on the tune images
    grid = [(w, lv) for w in (7, 11, 15, 21, 31) for lv in (0, 1, 2, 3)]
    tune = {g: rms(plain_klt(tune_v, c_tune, win=g[0], levels=g[1]), m_tune) for g in grid}
    best = min(tune, key=tune.get)
    print(f"plain KLT on the tune images: best window {best[0]} px, {best[1]} levels "
          f"(RMS {tune[best]:.4f} px; trussnb's 11 px / 2 levels: {tune[(11, 2)]:.4f})")

    pts = root / "points.csv"
    pts.write_text("label,u,v\n" + "".join(f"P{i},{u:.3f},{v:.3f}\n"
                                           for i, (u, v) in enumerate(c_rep)))
    s = tracking_settings(None, W)
    timings = {k: [] for k in ("decode", "trussnb KLT", "trussnb DIC")}
    res = {}
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        with VideoReader(rep_v) as v:
            n = sum(1 for _ in v)
        timings["decode"].append(n / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        ds = track_points_file(rep_v, pts, settings=s, progress=False)
        timings["trussnb KLT"].append(n / (time.perf_counter() - t0))
        res["trussnb KLT"] = ds.displacement_px.values
        t0 = time.perf_counter()
        dic = track_subsets(rep_v, c_rep, [f"P{i}" for i in range(N_PT)], subset=41,
                            progress=False)
        timings["trussnb DIC"].append(n / (time.perf_counter() - t0))
        res["trussnb DIC"] = dic.displacement_px.values
    res["plain KLT, trussnb's settings"] = plain_klt(rep_v, c_rep, win=11, levels=2)
    res["plain KLT, best on tune"] = plain_klt(rep_v, c_rep, win=best[0], levels=best[1])
    base = rms(res["plain KLT, best on tune"], m_rep)
    print(f"\nreport video: {n} frames, {N_PT} points, true motion RMS "
          f"{np.sqrt(np.mean(m_rep ** 2)):.3f} px")
    for k, d in res.items():
        e = rms(d, m_rep)
        print(f"  {k:32s} RMS error {e:.4f} px   ratio to best plain KLT {e / base:.2f}")
    fps = {k: float(np.median(v)) for k, v in timings.items()}
    print(f"\nrates (median of {a.repeats}): decode {fps['decode']:.0f} frames/s; "
          f"trussnb KLT {fps['trussnb KLT']:.1f} ({fps['trussnb KLT'] / fps['decode']:.2f}x, "
          f"target >= 0.5); DIC {fps['trussnb DIC']:.1f} "
          f"({fps['trussnb DIC'] / fps['decode']:.2f}x, target >= 0.3)")


if __name__ == "__main__":
    main()
