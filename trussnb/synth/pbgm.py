"""Stage 00, the synthetic PBGM data of one case (SPEC §2–3): truth, video, picked points.

:func:`generate_case` writes, in the case folder (keys of
:data:`trussnb.io.case.FILES`):

==========================  ===================================================
video                       the video (codec of ``video.codec``)
``picked_points``           calibration nodes as a user clicks them: ``label,
                            u, v`` (px, with a seeded click error) and their
                            *nominal* ``X, Y, Z`` [m], on y = 0 and y = 0.3937
``sensor_points``           sensors S1–S16 as clicked, with nominal X, Y, Z
``reference_displacement``  undamaged case only: the sensor nodes' measured
                            displacements, the one piece of truth the paper's
                            pipeline had (the reference of Eq. 10)
``truth``                   evaluation only: 3-D displacement and rotation of
                            all 56 nodes at every frame instant, and modes
``truth_camera``            evaluation only: the true camera
``truth_modes``             evaluation only: the modes of the truth's own model
                            (:func:`trussnb.synth.world.truth_modes`)
``manifest``                settings, seed, files (written last: its presence
                            means the case is complete)
==========================  ===================================================

Only the truth holds what a user would not have; the measurement stages
(:mod:`trussnb.stages`) never open it; evaluation code
(:mod:`trussnb.evaluate`) does, after the fact.
"""
from __future__ import annotations

import csv
import json
import multiprocessing as mp
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr
from trussnb.io.progress import bar as progress_bar

from trussnb.io import conventions as cv
from trussnb.io.case import EVALUATION_ONLY, VIDEO_STEM, case_file, case_video
from trussnb.synth.camera import camera_from_params, check_view
from trussnb.synth.world import case_model, truth_modes
from trussnb.io.paths import case_dir
from trussnb.model.structure import build_truss
from trussnb.io.video import VideoWriter, video_suffix
from trussnb.io.worlds import world_of

if TYPE_CHECKING:
    from trussnb.synth.render import Renderer

__all__ = ["CALIBRATION_NODES", "generate_case", "ensure_case", "render_video", "first_frames",
           "DATA_SECTIONS"]

#: What stage 00 writes (keys of :data:`trussnb.io.case.FILES`; the video besides).
_WRITES = ("truth", "truth_modes", "truth_camera", "picked_points", "sensor_points",
           "reference_displacement", "fixed_points", "lens_target", "manifest")

#: Calibration nodes a user would pick: (chord, plane, station). Two depth
#: levels, y = 0 (near) and y = 0.3937 (far), both chords: not coplanar.
CALIBRATION_NODES = (
    ("bottom", "near", 3), ("bottom", "near", 7), ("bottom", "near", 10),
    ("top", "near", 3), ("top", "near", 7), ("top", "near", 10),
    ("bottom", "far", 3), ("bottom", "far", 10), ("top", "far", 3), ("top", "far", 10),
)


def _write_points(path: Path, labels, uv, xyz, extra: dict[str, list] | None = None) -> None:
    """A points CSV: label, u, v [, X, Y, Z (None: static scene points, no coordinates)]."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        cols = ["label", "u", "v"] + (["X", "Y", "Z"] if xyz is not None else []) + list(extra or {})
        w.writerow(cols)
        for k, lab in enumerate(labels):
            row = [lab, f"{uv[k, 0]:.3f}", f"{uv[k, 1]:.3f}"]
            row += [] if xyz is None else [f"{c:.5f}" for c in xyz[k]]
            row += [str(v[k]) for v in (extra or {}).values()]
            w.writerow(row)
    os.replace(tmp, path)


# --- parallel rendering (fork: workers share the renderer set up once) -------
_RENDER: dict = {}


def _render_chunk(args):
    start, stop = args
    r, u, rot, sigma, seed = (_RENDER[k] for k in ("renderer", "u", "rot", "sigma", "seed"))
    if "motion" in _RENDER:   # the field world: each frame at its own capture instant
        times, motion = _RENDER["times"], _RENDER["motion"]
        return start, [r.render_at(times[i], motion, noise_sigma=sigma,
                                   rng=np.random.default_rng([seed, 7, i]))
                       for i in range(start, stop)]
    return start, [r.render(u[i], rot[i], noise_sigma=sigma,
                            rng=np.random.default_rng([seed, 7, i])) for i in range(start, stop)]


def render_video(renderer: "Renderer", u: np.ndarray | None, rot: np.ndarray | None,
                 path: Path, *, fps: float, codec: str, noise_sigma: float, seed: int,
                 jobs: int = 2, progress: bool = True, chunk: int = 8,
                 times: np.ndarray | None = None, motion=None, bitrate_mbps: float = 0.0
                 ) -> float:
    """Render every frame and stream it to ``path``; returns frames per second.

    Frames are rendered by ``jobs`` processes and written in order as they
    arrive, so memory holds a few chunks, never the video.

    Parameters
    ----------
    renderer : Renderer or SiteRenderer
        The renderer.
    u, rot : ndarray, shape (n_frames, n_nodes, 3), or None
        Node translations [m] and rotations [rad] of each frame (a
        :class:`~trussnb.synth.render.Renderer`; None with ``motion``).
    path : Path
        The video file written.
    fps : float
        Its frame rate [Hz].
    codec : str
        The :class:`~trussnb.io.video.VideoWriter` codec.
    noise_sigma : float
        Sensor noise std [grey levels] (a renderer without its own sensor model).
    seed : int
        Seeds each frame's noise.
    jobs : int, optional
        Rendering processes (forked; 1: in this process).
    progress : bool, optional
        Show a progress bar.
    chunk : int, optional
        Frames per task.
    times : ndarray, shape (n_frames,), optional
        A :class:`~trussnb.synth.field_render.SiteRenderer`'s capture instants [s]
        (also the h264 video's own stamps).
    motion : SampledMotion, optional
        A site renderer's motion.
    bitrate_mbps : float, optional
        h264's bit rate [Mbit/s] (0: the writer's default).

    Returns
    -------
    float
        Frames rendered and written per second of wall time.
    """
    n = len(u) if motion is None else len(times)
    cam = renderer.camera
    _RENDER.update(renderer=renderer, u=u, rot=rot, sigma=noise_sigma, seed=seed)
    if motion is not None:
        _RENDER.update(times=times, motion=motion)
    tasks = [(a, min(a + chunk, n)) for a in range(0, n, chunk)]
    t0 = time.perf_counter()
    bar = progress_bar(total=n, desc=f"render {path.parent.name}", unit="frame",
                       progress=progress)
    try:
        extra = {"bitrate_mbps": bitrate_mbps} if codec == "h264" else {}
        if codec == "h264" and times is not None:   # a phone's VFR video: its own stamps
            extra["timestamps"] = np.asarray(times, float)
        with VideoWriter(path, fps, (cam.width, cam.height), codec=codec, **extra) as vw:
            if jobs > 1 and "fork" in mp.get_all_start_methods():
                with mp.get_context("fork").Pool(jobs) as pool:
                    for _, frames in pool.imap(_render_chunk, tasks):
                        for f in frames:
                            vw.write(f)
                        bar.update(len(frames))
            else:
                for t in tasks:
                    for f in _render_chunk(t)[1]:
                        vw.write(f)
                    bar.update(t[1] - t[0])
    finally:
        bar.close()
        _RENDER.clear()
    return n / (time.perf_counter() - t0)


def _click(uv: np.ndarray, sigma_px: float, rng) -> np.ndarray:
    """A user's clicks on the true image positions ``uv`` (n, 2): a Gaussian error."""
    return uv + rng.normal(0.0, sigma_px, uv.shape)


def generate_case(params, out: str | os.PathLike | None = None, *, jobs: int = 2,
                  progress: bool = True) -> dict[str, Path]:
    """Make all data of one case (see the module docstring). Deterministic.

    Parameters
    ----------
    params : Params
        From :func:`trussnb.io.params.load_params`.
    out : path, optional
        Output folder (default :func:`trussnb.io.paths.case_dir`).
    jobs : int
        Rendering processes.
    progress : bool, optional
        Show the rendering's progress bar.

    Returns
    -------
    dict of str to Path
        Dataset key (:data:`trussnb.io.case.FILES`) -> the file written (the video
        and the manifest included).

    Raises
    ------
    trussnb.synth.camera.ViewError
        If the case's camera does not see the captured region with its margin.
    """
    case = params.case
    out = Path(out) if out is not None else case_dir(case, params.profile, params.world)
    out.mkdir(parents=True, exist_ok=True)
    files = {k: case_file(out, k) for k in _WRITES}
    files["manifest"].unlink(missing_ok=True)  # incomplete until rewritten
    seed = params.seed
    built = case_model(params, as_built=True)
    truss = built.model.truss
    nominal = build_truss()
    camera = camera_from_params(params)
    check_view(camera, truss, margin=params["camera.margin"], case=case)

    settings = params.to_dict()
    field = params["truth.engine"] == "opensees"
    # ground truth (as-built structure), at the instants the frames were captured
    if field:
        from trussnb.synth import field

        truth, motion, record = field.field_truth(params, built)
        renderer = field.field_renderer(params, truss, camera, motion, record)
        project = renderer.image_points
    else:
        from trussnb.synth.response import ambient_response

        truth = ambient_response(built, params)
        project = lambda X, t: camera.project(X)[0]  # noqa: E731
    u = truth["displacement"].values
    truth.attrs["case"] = case
    cv.write_dataset(truth, files["truth"], settings=settings)
    files["truth_camera"].write_text(camera.to_json())
    cv.write_dataset(truth_modes(params, built), files["truth_modes"], settings=settings)

    # picked points: clicked on the first frame (where the lens and the camera's
    # pose at that instant put them), nominal coordinates
    rng = np.random.default_rng([seed, 3])
    sigma = params["picking.click_sigma_px"] * camera.width / 1920.0
    t0 = float(truth.time.values[0])
    cal_nodes = np.array([truss.node(*c) for c in CALIBRATION_NODES])
    labels = [truss.labels[n - 1] for n in cal_nodes]
    uv = _click(project(truss.xyz[cal_nodes - 1] + u[0, cal_nodes - 1], t0), sigma, rng)
    _write_points(files["picked_points"], labels, uv, nominal.xyz[cal_nodes - 1],
                  {"node": list(cal_nodes)})
    sens = truss.sensor_nodes
    uv_s = _click(project(truss.xyz[sens - 1] + u[0, sens - 1], t0), sigma, rng)
    _write_points(files["sensor_points"], [f"S{k}" for k in range(1, 17)], uv_s,
                  nominal.xyz[sens - 1], {"node": list(sens)})
    if field and getattr(renderer, "static_points", None) is not None:
        # the user's static scene points (abutments, a sign), clicked on the first
        # frame: what stage 03 removes the camera's motion with
        uv_f = _click(renderer.static_image_points(t0), sigma, np.random.default_rng([seed, 5]))
        _write_points(files["fixed_points"], [f"F{k}" for k in range(1, len(uv_f) + 1)],
                      uv_f, None)
    else:  # the paper world's cases leave a user's own static points alone
        if field:
            files["fixed_points"].unlink(missing_ok=True)
        del files["fixed_points"]
    if field and params["site.lens"] != "none":
        # the user filmed a checkerboard with the same camera once (the lens's calibration)
        from trussnb.synth.site import checkerboard_views, lens_distortion_presets

        views = checkerboard_views(camera.K, lens_distortion_presets()[params["site.lens"]]["k"],
                                   (camera.width, camera.height), seed=seed,
                                   noise_sigma=params["video.noise_sigma"])
        with VideoWriter(files["lens_target"], 2.0, (camera.width, camera.height),
                         codec="ffv1") as vw:
            for im in views:
                vw.write(im)
    else:
        if field:
            files["lens_target"].unlink(missing_ok=True)
        del files["lens_target"]
    if params["damage.member"] == 0:
        if field:
            ref_ds = field.field_reference(params, record)
        else:
            ref = truth["displacement"].sel(node=sens).rename(node="sensor_node")
            ref_ds = xr.Dataset({"displacement": ref},
                                attrs={"case": case, "kind": "exact",
                                       "note": "exact sensor displacements of the undamaged "
                                       "case, as in the paper (the reference of Eq. 10)"})
            ref_ds["sensor_node"].attrs = cv.attrs("1", "node number of the sensor")
            ref_ds["sensor"] = ("sensor_node", np.arange(1, 17),
                                cv.attrs("1", "sensor number"))
        cv.write_dataset(ref_ds, files["reference_displacement"], settings=settings)
    else:
        files["reference_displacement"].unlink(missing_ok=True)
        del files["reference_displacement"]

    # video
    video = out / f"{VIDEO_STEM}{video_suffix(params['video.codec'])}"
    common = dict(fps=params["video.fps"], codec=params["video.codec"],
                  noise_sigma=params["video.noise_sigma"], seed=seed, jobs=jobs,
                  progress=progress, bitrate_mbps=params["video.bitrate_mbps"])
    if field:
        fps = render_video(renderer, None, None, video, times=truth.time.values,
                           motion=motion, **common)
    else:
        rot = truth["rotation_angle"].values
        max_motion = float(np.abs(u).max()) * 1.5 + 1e-3
        from trussnb.synth.render import Renderer

        renderer = Renderer(truss, camera, seed=seed, max_motion=max_motion)
        fps = render_video(renderer, u, rot, video, **common)
    files["video"] = video
    manifest = {"case": case, "profile": params.profile, "seed": seed,
                "frames": int(len(u)), "render_fps": round(fps, 2),
                "files": {k: p.name for k, p in files.items()},
                "evaluation_only": [files[k].name for k in EVALUATION_ONLY],
                "settings": settings}
    tmp = files["manifest"].with_suffix(".tmp")
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, files["manifest"])
    return files


#: The parameter sections the generated data depend on (others: later stages).
DATA_SECTIONS = ("case", "world", "seeds", "truth", "site", "reference", "damage", "structure",
                 "material", "fe", "excitation", "video",
                 "camera", "picking", "profile")


def _data_settings(settings: dict) -> dict:
    out = {k: dict(v) for k, v in settings.items() if k in DATA_SECTIONS}
    for key in ("file", "allow_short"):  # which video is tracked and how, not how it is rendered
        out.get("video", {}).pop(key, None)
    return out


def ensure_case(params, folder: str | os.PathLike | None = None, *, force: bool = False,
                jobs: int = 2, progress: bool = True) -> dict[str, Path]:
    """Generate the case unless a complete one exists with the same data settings
    (those of :data:`DATA_SECTIONS`; changing, say, the tracking parameters
    does not re-render the video). A user case (world ``user``) is not
    generated: stage 00 imports its inputs (:func:`trussnb.stages.user_case.import_case`).

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default :func:`trussnb.io.paths.case_dir`).
    force : bool, optional
        Generate even if a complete case exists.
    jobs : int, optional
        Rendering processes.
    progress : bool, optional
        Show the rendering's progress bar.

    Returns
    -------
    dict of str to Path
        Dataset key -> file, from the existing manifest or :func:`generate_case`.

    Raises
    ------
    ValueError
        A user case.
    trussnb.io.video.VideoError
        The params' ``video.file`` does not exist.
    """
    out = (Path(folder) if folder is not None
           else case_dir(params.case, params.profile, params.world))
    if world_of(params).user:
        raise ValueError(f"{params.case}: a user case is not rendered; stage 00 imports its "
                         f"inputs (trussnb.stages.user_case.import_case)")
    if params["video.file"]:  # fail before rendering anything if the named video is missing
        case_video(out, params["video.file"], case=params.case)
    files = {k: case_file(out, k) for k in _WRITES}
    if not force and files["manifest"].exists():
        manifest = json.loads(files["manifest"].read_text())
        if _data_settings(manifest.get("settings", {})) == _data_settings(
                json.loads(json.dumps(params.to_dict()))):
            if "truth_modes" not in manifest["files"]:   # a case made before stage 00 wrote it
                cv.write_dataset(truth_modes(params), files["truth_modes"],
                                 settings=params.to_dict())
                manifest["files"]["truth_modes"] = files["truth_modes"].name
                manifest["evaluation_only"] = [files[k].name for k in EVALUATION_ONLY]
                tmp = files["manifest"].with_suffix(".tmp")
                tmp.write_text(json.dumps(manifest, indent=1))
                os.replace(tmp, files["manifest"])
            return {k: out / v for k, v in manifest["files"].items()}
    return generate_case(params, out, jobs=jobs, progress=progress)


def first_frames(profile: str = "quick", cases=None, *, world: str = "paper"
                 ) -> dict[str, np.ndarray]:
    """Frame 0 of every case's camera, undeformed, with sensor noise (Fig. 4).

    Parameters
    ----------
    profile : str, optional
        The profile (the image size).
    cases : sequence of str, optional
        The cases (default: Table 1's).
    world : str, optional
        The world whose parameters are read (the paper world's renderer draws).

    Returns
    -------
    dict of str to ndarray
        Case -> its frame (uint8, (H, W)), rendered now (nothing is read from disk).
    """
    from trussnb.io.params import CASES, load_params

    frames = {}
    for case in cases or CASES:
        p = load_params(case, profile, world=world)
        truss = case_model(p).model.truss
        from trussnb.synth.render import Renderer as _Renderer

        r = _Renderer(truss, camera_from_params(p), seed=p.seed, max_motion=1e-3)
        frames[case] = r.render(noise_sigma=p["video.noise_sigma"],
                                rng=np.random.default_rng([p.seed, 7, 0]))
    return frames
