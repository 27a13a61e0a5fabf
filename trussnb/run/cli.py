"""The ``python -m trussnb`` commands."""
from __future__ import annotations

import argparse
import sys

from trussnb.io.method_params import DETECTORS, MODAL_METHODS
from trussnb.io.params import CASES, ParamsError, load_params, parse_settings, schema_defaults

__all__ = ["main", "build_parser"]


def _modes(args: argparse.Namespace) -> int:
    from trussnb.synth.world import case_model

    p = load_params(args.case, "full")
    cm = case_model(p, as_built=not args.nominal)
    ds = cm.modes(args.n)
    geometry = "nominal" if args.nominal else "as-built"
    dmg = (f"member {p['damage.member']} with E reduced by {p['damage.reduction']:.3f}"
           if p["damage.member"] else "no damage")
    print(f"# {args.case}: {geometry} geometry, {dmg}")
    print(f"{'mode':>4}  {'f [Hz]':>9}  vertical bending")
    for m, f, order in zip(ds.mode.values, ds.frequency.values, ds.vertical_order.values):
        tag = f"yes (V{order})" if order else "no"
        print(f"{m:>4}  {f:9.3f}  {tag}")
    return 0


def _parse_overrides(items: list[str] | None) -> dict:
    """``NAME=VALUE`` pairs; VALUE read as YAML (true, 3, 0.5, HA)."""
    import yaml

    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name:
            from trussnb.run.batch import BatchError

            raise BatchError(f"-p expects NAME=VALUE, got {item!r}")
        out[name.strip()] = yaml.safe_load(value)
    return out


def _batch(args: argparse.Namespace) -> int:
    """The batch (and the main job): notebooks 00-06 per case, then 07_report.

    A failing case is reported and the others go on; the exit code says
    whether all passed.
    """
    from trussnb.evaluate import report
    from trussnb.run.batch import BatchError, BatchInterrupted, format_summary, run_batch

    scheduler = args.scheduler
    settings = parse_settings(args.set)
    if args.world is not None:
        settings["world.name"] = args.world
    if args.seeds is not None:
        settings["seeds.role"] = args.seeds
    if args.dry_run:
        from trussnb.run.batch import plan, world_cases, world_of

        try:
            tasks, fp, up_to_date = plan(args.cases or list(world_cases(world_of(settings))),
                                         args.profile,
                                         force=args.force,
                                         overrides=_parse_overrides(args.parameter),
                                         settings=settings)
        except BatchError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        todo = list(dict.fromkeys(t.case for t in tasks))
        print(f"batch ({args.profile}), dry run: {len(todo)} case(s) would run "
              f"({len(tasks)} notebooks), {len(up_to_date)} up to date")
        for c in todo:
            print(f"  {c}: {fp[c]['reason']}")
        from trussnb.io.paths import profile_dir

        out = profile_dir(args.profile, world_of(settings))
        print(f"outputs: {out}")
        if args.set:
            print(f"  --set {' '.join(args.set)}: its results go to the same folders as a run "
                  f"without it, replacing that run's (which then reruns); set TRUSSNB_OUTPUTS to "
                  f"another folder to keep both")
        print("nothing was run or written")
        return 0
    try:
        summaries, rep, _ = run_batch(args.cases or None, args.profile, jobs=args.jobs,
                                      force=args.force, scheduler=scheduler,
                                      overrides=_parse_overrides(args.parameter),
                                      settings=settings,
                                      report=not args.no_report, progress=not args.quiet)
    except BatchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BatchInterrupted as exc:
        print(exc.line(), file=sys.stderr)
        return INTERRUPTED
    print()
    print(format_summary(summaries, rep))
    passed = [s.case for s in summaries if s.status in ("passed", "skipped")]
    from trussnb.run.batch import world_of

    world = world_of(settings)
    if world == "user":              # no truth: where the measured modes are instead
        from trussnb.io.paths import case_dir
        from trussnb.stages.export import MODES_CSV, MODES_UFF

        for c in passed:
            folder = case_dir(c, args.profile, world)
            print(f"{c}: modes in {folder / MODES_CSV} (and {MODES_UFF}, the modal_id "
                  f"dataset); notebooks in {folder}")
    else:
        try:
            t3 = report.table3_table(args.profile, passed, world=world)
            print("\nTable 3, error std [1e-4 m] (ours; the paper's in notebook 07):")
            print(t3.xs("ours", axis=1, level=1).round(3).to_string())
        except (FileNotFoundError, KeyError) as exc:
            print(f"(no Table 3: {exc})")
    if rep is not None:
        from trussnb.run.batch import executed_notebook

        print(f"\nreport: {executed_notebook(rep.notebook, None, args.profile, world)}")
    n_failed = sum(s.status == "failed" for s in summaries)
    ok = n_failed == 0 and (rep is None or rep.ok)
    print(f"{len(summaries) - n_failed} of {len(summaries)} cases passed"
          + ("" if rep is None or rep.ok else "; the report failed"))
    return 0 if ok else 1


def _new_case(args: argparse.Namespace) -> int:
    """Make a user case's input folder from the user's video and point files."""
    from trussnb.io.case import CaseError
    from trussnb.stages.user_case import new_case
    from trussnb.io.video import VideoError

    try:
        out = new_case(args.name, args.video, args.control_points, args.measurement_points,
                       fixed_points=args.fixed_points, lens_target=args.lens_target,
                       structure=args.structure, reference_sensors=args.reference_sensors,
                       rois=args.rois,
                       baseline=args.baseline or "", readout_s=args.readout, force=args.force)
    except (CaseError, VideoError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"user case {args.name!r}: {out}")
    print(f"run it: python -m trussnb batch --world user --cases {args.name} "
          f"[--profile full]")
    return 0


def _track(args: argparse.Namespace) -> int:
    from trussnb.io.case import CaseError
    from trussnb.io.video import VideoError, VideoReader, reader_options
    from trussnb.method.ego_motion import EgoMotionError
    from trussnb.method.tracking import TrackingError
    from trussnb.stages.track import track_points_file, tracking_settings

    given = {"roi_size": args.roi, "detector": args.detector,
             "max_features": args.max_features, "win_size": args.win, "fb_max_px": args.fb_max}
    given = {k: v for k, v in given.items() if v is not None}
    if args.no_rmse:
        given["rmse_filter"] = False
    if args.no_svd:
        given["svd_filter"] = False
    if args.no_redetect:
        given["redetect"] = False
    try:
        reader = reader_options(args.fps, args.frames, args.channel)
        with VideoReader(args.video, **reader) as v:
            s = tracking_settings(None, v.width, **given)
        ds = track_points_file(args.video, args.points, args.out, settings=s,
                               progress=not args.quiet, allow_short=args.allow_short,
                               fixed=args.fixed, camera_model=args.camera_model,
                               readout_s=args.readout, allow_lost=args.allow_lost,
                               search=args.search, **reader)
    except (TrackingError, VideoError, CaseError, EgoMotionError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if "kept" in ds:
        how = (f"{int(ds.kept.values.astype(bool).sum())} of {ds.sizes['feature']} features "
               f"kept")
        edges = [str(p) for p, d in zip(ds.point.values, ds.determined.values)
                 if d.sum() == 1] if "determined" in ds else []
        if edges:
            how += f", {len(edges)} edge point(s) tracked along the edge's normal"
        skipped = ds.attrs.get("frames_skipped_blank", 0) + ds.attrs.get(
            "frames_skipped_repeated", 0)
        if skipped:
            how += (f"; {skipped} frame(s) skipped ({ds.attrs.get('frames_skipped_blank', 0)} "
                    f"blank, {ds.attrs.get('frames_skipped_repeated', 0)} repeated)")
    else:
        how = (f"subset matching, {int(ds.converged.values.sum())} of {ds.converged.size} "
               f"matches converged, smallest ZNCC {float(ds.zncc.min()):.3f}")
    from trussnb.stages.track import lost_points

    lost = lost_points(ds)
    print(f"tracked {ds.sizes['point'] - len(lost)} of {ds.sizes['point']} points over "
          f"{ds.sizes['time']} frames ({ds.attrs['fps']:g} fps): {how}; wrote {args.out}"
          + (f"; no valid frame (NaN, --allow-lost): {', '.join(lost)}" if lost else ""))
    for p in ds.point.values:
        d = ds.displacement_px.sel(point=p)
        std = {a: float(d.sel(axis=a).std()) for a in ("u", "v")}
        axes = ", ".join(f"{a} {v:.3f} px" if v == v else f"{a} —" for a, v in
                         std.items())
        share = (f", measured in {100 * float(ds.valid_fraction.sel(point=p)):.0f} % of the "
                 f"frames" if "valid_fraction" in ds else "")
        print(f"  {p}: std {axes}{share}")
    return 0


def _identify(args: argparse.Namespace) -> int:
    """The modes of records in a CSV (FDD + EFDD), written as a user case's stage 05."""
    from trussnb.io.case import CaseError
    from trussnb.method.modal_basics import ModalIDError
    from trussnb.stages.user_case import identify_records

    try:
        modal, files = identify_records(args.records, args.fs, args.bands, out=args.out,
                                        nperseg=args.nperseg, method=args.method)
    except (CaseError, ModalIDError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    import matplotlib.pyplot as plt

    from trussnb.plots import plot_found_modes

    fig = plot_found_modes(modal)
    files["png"] = files["nc"].with_name("modes.png")
    fig.savefig(files["png"], dpi=120)
    plt.close(fig)
    r = modal.isel(record=0)
    print(f"{args.records}: {modal.sizes['point']} channels, {int(r.n_samples)} samples at "
          f"{modal.attrs['fs']:g} Hz (Welch segments of {int(modal.attrs['nperseg'])}, "
          f"resolution {modal.attrs['fs'] / modal.attrs['nperseg']:.4g} Hz): "
          f"{modal.sizes['mode']} mode(s)")
    ssi = "frequency_ssi" in r
    print(f"{'mode':>4}  {'FDD [Hz]':>9}  {'EFDD [Hz]':>9}  {'damping [%]':>11}"
          + (f"  {'SSI [Hz]':>9}  {'SSI damping [%]':>15}" if ssi else ""))
    for m in r.mode.values:
        e = r.sel(mode=m)
        print(f"{int(m):>4}  {float(e.frequency_fdd):9.3f}  {float(e.frequency_efdd):9.3f}  "
              f"{100 * float(e.damping_efdd):11.2f}"
              + (f"  {float(e.frequency_ssi):9.3f}  {100 * float(e.damping_ssi):15.2f}"
                 if ssi else ""))
    print("wrote " + ", ".join(str(files[k]) for k in ("csv", "uff", "nc", "png")))
    return 0


def _band(text: str) -> tuple[float, float]:
    lo, sep, hi = text.partition(":")
    try:
        band = (float(lo), float(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a band lo:hi [Hz] (e.g. "
                                         f"2.5:4)") from None
    if not sep or not 0 <= band[0] < band[1]:
        raise argparse.ArgumentTypeError(f"a band is lo:hi [Hz] with 0 <= lo < hi, got "
                                         f"{text!r}")
    return band


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def _positive_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not x > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {x}")
    return x


def _nonnegative_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not x >= 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {x}")
    return x


def build_parser(batch_name: str = "batch") -> argparse.ArgumentParser:
    """The ``python -m trussnb`` argument parser (commands modes, track, new-case,
    identify, batch/main).

    Parameters
    ----------
    batch_name : {"batch", "main"}
        The name the batch command's usage line shows (it answers to both).

    Returns
    -------
    argparse.ArgumentParser
        The parser; each command's ``func`` default runs it.
    """
    fmt = argparse.ArgumentDefaultsHelpFormatter
    ap = argparse.ArgumentParser(
        prog="python -m trussnb",
        description="Truss-bridge displacement from video, modal identification and a tuned "
                    "digital twin. Parameters: params/ (or $TRUSSNB_PARAMS); results: "
                    "outputs/ (or $TRUSSNB_OUTPUTS).")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    m = sub.add_parser("modes", formatter_class=fmt,
                       help="print the first N modes of a case's FE model",
                       description="The first N modes of a case's FE model (as built, with "
                                   "the case's Table 1 damage, or the nominal drawing), "
                                   "with which of them are vertical bending modes.")
    m.add_argument("--case", default="undamaged", choices=CASES, help="the Table 1 case")
    m.add_argument("--n", type=_positive_int, default=10, help="number of modes")
    m.add_argument("--nominal", action="store_true",
                   help="nominal geometry instead of the PBGM's as-built one")
    m.set_defaults(func=_modes)
    t = sub.add_parser("track", help="track points through your own video (KLT, §2.2)",
                       description="Track the points of a CSV through a video with the "
                                   "improved KLT of the paper's §2.2 (ROI features, "
                                   "pyramidal Lucas-Kanade against the first frame, the "
                                   "RMSE-band and SVD filters) and write their pixel "
                                   "displacement as netCDF. Defaults are the params' "
                                   "tracking section (params/defaults.yaml).")
    t.add_argument("video", help="the recording: a video file (any format OpenCV reads: AVI, "
                                 "MP4, ...), a Photron .cih/.cihx (+ .mraw), a Phantom "
                                 ".cine, a folder of PNG/TIFF images or a printf pattern "
                                 "(frames/img_%%04d.png)")
    t.add_argument("points", help="CSV with a header and columns label,u,v [px of the first "
                                  "frame; u the column, v the row]; other columns ignored")
    t.add_argument("--out", required=True, help="output netCDF file")
    t_def = schema_defaults("tracking")
    scaled = "px of a 1920-wide image, scaled to the video's width"
    t.add_argument("--roi", type=_positive_int, default=None,
                   help=f"ROI size [px of this video] (default: the params' "
                        f"{t_def['roi_size_px']:g} {scaled})")
    t.add_argument("--detector", choices=DETECTORS, default=None,
                   help=f"minimum eigenvalue (Shi-Tomasi) or Harris features, or DIC subset "
                        f"matching with the ROI as subset (default {t_def['detector']})")
    t.add_argument("--max-features", type=_positive_int, default=None,
                   help=f"features per ROI (default {t_def['max_features']})")
    t.add_argument("--win", type=_positive_int, default=None,
                   help=f"Lucas-Kanade window [px of this video] (default: the params' "
                        f"{t_def['win_size_px']:g} {scaled})")
    t.add_argument("--fb-max", type=_positive_float, default=None,
                   help=f"largest forward-backward error of a kept track [px] (default "
                        f"{t_def['fb_max_px']:g})")
    t.add_argument("--fps", type=_positive_float, default=None,
                   help="frame rate [1/s] over the recording's own (a Photron header's "
                        "record rate / save step, a container's rate); needed for an image "
                        "sequence")
    t.add_argument("--frames", metavar="START:STOP", default=None,
                   help="track only these frames (Python's slice rules, e.g. 100:600 or "
                        "::2; a step divides the rate)")
    t.add_argument("--channel", choices=("grey", "r", "g", "b"), default=None,
                   help="a colour recording's luminance (default) or one channel")
    t.add_argument("--no-rmse", action="store_true", help="switch off the RMSE-band filter")
    t.add_argument("--no-svd", action="store_true", help="switch off the SVD filter")
    t.add_argument("--no-redetect", action="store_true",
                   help="no new features where a point has lost most of its own (KLT)")
    t.add_argument("--search", type=_positive_int, default=None, metavar="PX",
                   help="DIC: reach of the integer-pixel search where a subset's match "
                        "fails or it moves more than a pixel (default: a quarter of the subset, "
                        "at least 3)")
    t.add_argument("--fixed", metavar="FIXED.csv", default=None,
                   help="CSV (label,u,v) of static scene points: the camera's motion is "
                        "estimated from them and removed, so displacement_px is relative to "
                        "the static scene")
    c_def = schema_defaults("compensation")
    t.add_argument("--camera-model", choices=("homography", "similarity", "translation"),
                   default=None, help=f"with --fixed: the static scene's image motion "
                                      f"(default {c_def['camera_model']})")
    t.add_argument("--readout", type=_nonnegative_float, default=0.0, metavar="S",
                   help="the camera's rolling-shutter readout time [s] (data sheet): every "
                        "sample is moved to its frame's stamp (default 0: a global shutter)")
    t.add_argument("--allow-short", action="store_true",
                   help="track the frames that decode when the video has fewer than its "
                        "container declares (a warning; the counts go in the dataset) "
                        "instead of stopping")
    t.add_argument("--allow-lost", action="store_true",
                   help="keep a point with no valid frame (no feature, or every track lost "
                        "or filtered out) as NaN, with a warning, instead of stopping")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_track)
    n = sub.add_parser("new-case", formatter_class=fmt,
                       help="make a case of your own video (then: batch --world user)",
                       description="Make a user case from your video and points: "
                                   "every input is checked before anything is written. The "
                                   "CSV formats: trussnb/stages/user_case.py and the README.")
    n.add_argument("name", help="the case's name (letters, digits, '_' and '-')")
    n.add_argument("--video", required=True, help="the video of the structure")
    n.add_argument("--control-points", required=True, metavar="CSV",
                   help="label,u,v,X,Y,Z: at least 6 points of known 3-D coordinates [m], "
                        "not all on one plane, clicked in the first frame")
    n.add_argument("--measurement-points", required=True, metavar="CSV",
                   help="label,u,v,X,Y,Z: the points whose motion is measured (at least 3)")
    n.add_argument("--fixed-points", metavar="CSV", default=None,
                   help="label,u,v: static scene points (the camera's motion is removed)")
    n.add_argument("--lens-target", metavar="VIDEO", default=None,
                   help="a checkerboard filmed with the same camera (lens distortion)")
    n.add_argument("--structure", metavar="YAML", default=None,
                   help="the structure (structure.yaml: nodes, members, section, material, "
                        "supports); the point files may then name nodes (a node column)")
    n.add_argument("--rois", metavar="CSV", default=None,
                   help="label,u,v,width,height: a measurement point's own tracking ROI "
                        "rectangle [px] (the picking widget's ROI file)")
    n.add_argument("--reference-sensors", metavar="CSV", default=None,
                   help="time,<label>:<x|y|z>,...: contact sensors' displacement records [s, m] "
                        "on their own clock, the reference of Eq. 10 (the proposed method)")
    n.add_argument("--baseline", metavar="CASE", default=None,
                   help="the user case of this structure's first (undamaged) visit: its "
                        "geometry optimum and twin are reused and the modes compared")
    n.add_argument("--readout", type=_nonnegative_float, default=0.0, metavar="S",
                   help="the camera's rolling-shutter readout time [s] (0: a global shutter)")
    n.add_argument("--force", action="store_true", help="replace an existing case")
    n.set_defaults(func=_new_case)
    i = sub.add_parser("identify",
                       help="the modes of records in a CSV or of a tracking (FDD + EFDD)",
                       description="Modal identification of records you have as a CSV, "
                                   "or of the netCDF the track command wrote (each point's "
                                   "measured axes in px, gaps filled) "
                                   "(frequency-domain decomposition, EFDD): a header of "
                                   "channel names, one row per sample, optionally a 'time' "
                                   "column [s] (the rate is then read from it; it must be "
                                   "uniform). Without --bands every mode the records show "
                                   "is found (at least 2 channels); with them, one mode per "
                                   "band. Writes modes.csv, modes.uff (the records as "
                                   "displacements [m]), modes.nc and modes.png (the "
                                   "singular values with the modes marked).")
    i.add_argument("records", metavar="RECORDS.csv",
                   help="the records (comma-separated), or a tracking (.nc)")
    i.add_argument("--fs", type=_positive_float, default=None,
                   help="sampling rate [Hz] (default: from the 'time' column)")
    i.add_argument("--bands", type=_band, nargs="+", default=None, metavar="LO:HI",
                   help="frequency bands [Hz], one mode in each (default: every mode found)")
    i.add_argument("--nperseg", type=_positive_int, default=None,
                   help="Welch segment length [samples] (resolution fs / nperseg; default "
                        "modal.nperseg of params/defaults.yaml; a shorter record is analysed "
                        "in one segment, with a warning)")
    i.add_argument("--method", choices=MODAL_METHODS, default=None,
                   help=f"estimator: FDD/EFDD (robust, classic) or SSI-cov with FDD/EFDD "
                        f"beside it (ssi: close modes as two) (default "
                        f"{schema_defaults('modal')['method']})")
    i.add_argument("--out", metavar="FOLDER", default=None,
                   help="folder written (default: <RECORDS>_modes beside the CSV)")
    i.set_defaults(func=_identify)
    b = sub.add_parser("batch", aliases=["main"], formatter_class=fmt,
                       prog=f"python -m trussnb {batch_name}",
                       help="the batch (also 'main'): notebooks 00-06 of every case under "
                            "papermill, then 07_report",
                       description="Run notebooks 00-06 of each case with papermill (a case "
                                   "whose inputs and code did not change since its last "
                                   "complete run is skipped), then 07_report across the "
                                   "cases. Everything given is checked before anything runs.")
    b.add_argument("--profile", default="quick", choices=("quick", "full"),
                   help="quick: 640x360 px, 2 s, small GAs (a smoke profile, not the "
                        "reproduction); full: 1920x1080 px, 12 s, the paper's settings")
    b.add_argument("--world", choices=("paper", "field", "user"), default=None,
                   help="paper: the paper's PBGM with its exact reference (default); field: "
                        "OpenSeesPy truth, a real site's camera and contact sensors; outputs "
                        "in outputs/field/<profile>/; user: your own cases (new-case), "
                        "outputs in outputs/user/<profile>/ (same as --set world.name=...)")
    b.add_argument("--seeds", choices=("report", "tune"), default=None,
                   help="report seeds (default: every reported number) or tune seeds (for "
                        "choices made by looking at the truth); same as --set seeds.role=...")
    b.add_argument("--cases", nargs="*", metavar="CASE",
                   help="cases to run (default: all 11 of Table 1; with --world user, every "
                        "user case)")
    b.add_argument("--jobs", type=_positive_int, default=2,
                   help="notebooks run at once on this machine")
    b.add_argument("--force", action="store_true",
                   help="rerun cases even if their outputs are up to date")
    b.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask distributed cluster (e.g. tcp://host:8786); every "
                        "worker must see the same project and output folders")
    b.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="a params value for every case, over the YAML files (e.g. "
                        "--set tracking.detector=HA); checked against the schema")
    b.add_argument("-p", "--parameter", action="append", metavar="NAME=VALUE",
                   help="a notebook's run switch, for every notebook declaring it (e.g. "
                        "-p jobs=1)")
    b.add_argument("--dry-run", action="store_true",
                   help="check everything and print what would run, run nothing")
    b.add_argument("--no-report", action="store_true", help="skip 07_report")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=_batch)
    return ap


#: The exit code of an interrupted command (128 + SIGINT, as a shell reports it).
INTERRUPTED = 130


def main(argv: list[str] | None = None) -> int:
    """Run one command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 2 for bad input (with a message), 130 when interrupted
        (Ctrl-C; one line saying so, no traceback).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser("main" if argv[:1] == ["main"] else "batch").parse_args(argv)
    try:
        return args.func(args)
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: {args.command} stopped", file=sys.stderr)
        return INTERRUPTED
