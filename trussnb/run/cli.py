"""The ``python -m trussnb`` commands."""
from __future__ import annotations

import argparse
import sys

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
            raise SystemExit(f"error: -p expects NAME=VALUE, got {item!r}")
        out[name.strip()] = yaml.safe_load(value)
    return out


def _batch(args: argparse.Namespace) -> int:
    """The batch (and the main job): notebooks 00-06 per case, then 07_report.

    A failing case is reported and the others go on; the exit code says
    whether all passed.
    """
    from trussnb.evaluate import report
    from trussnb.run.batch import BatchError, format_summary, run_batch
    from trussnb.io.paths import profile_dir

    scheduler = args.scheduler
    try:
        summaries, rep, _ = run_batch(args.cases or None, args.profile, jobs=args.jobs,
                                      force=args.force, scheduler=scheduler,
                                      overrides=_parse_overrides(args.parameter),
                                      settings=parse_settings(args.set),
                                      report=not args.no_report, progress=not args.quiet)
    except BatchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print()
    print(format_summary(summaries, rep))
    passed = [s.case for s in summaries if s.status in ("passed", "skipped")]
    try:
        t3 = report.table3_table(args.profile, passed)
        print("\nTable 3, error std [1e-4 m] (ours; the paper's in notebook 07):")
        print(t3.xs("ours", axis=1, level=1).round(3).to_string())
    except (FileNotFoundError, KeyError) as exc:
        print(f"(no Table 3: {exc})")
    if rep is not None:
        print(f"\nreport: {profile_dir(args.profile) / '07_report.ipynb'}")
    n_failed = sum(s.status == "failed" for s in summaries)
    ok = n_failed == 0 and (rep is None or rep.ok)
    print(f"{len(summaries) - n_failed} of {len(summaries)} cases passed"
          + ("" if rep is None or rep.ok else "; the report failed"))
    return 0 if ok else 1


def _track(args: argparse.Namespace) -> int:
    from trussnb.io.case import CaseError
    from trussnb.io.video import VideoError, VideoReader
    from trussnb.method.tracking import TrackingError
    from trussnb.stages.track import track_points_file, tracking_settings

    given = {"roi_size": args.roi, "detector": args.detector,
             "max_features": args.max_features, "win_size": args.win, "fb_max_px": args.fb_max}
    given = {k: v for k, v in given.items() if v is not None}
    if args.no_rmse:
        given["rmse_filter"] = False
    if args.no_svd:
        given["svd_filter"] = False
    try:
        with VideoReader(args.video) as v:
            s = tracking_settings(None, v.width, **given)
        ds = track_points_file(args.video, args.points, args.out, settings=s,
                               progress=not args.quiet)
    except (TrackingError, VideoError, CaseError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    kept = ds.kept.values.astype(bool)
    print(f"tracked {ds.sizes['point']} points over {ds.sizes['time']} frames "
          f"({ds.attrs['fps']:g} fps): {int(kept.sum())} of {ds.sizes['feature']} features "
          f"kept; wrote {args.out}")
    for p in ds.point.values:
        d = ds.displacement_px.sel(point=p)
        print(f"  {p}: std u {float(d.sel(axis='u').std()):.3f} px, "
              f"v {float(d.sel(axis='v').std()):.3f} px")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m trussnb`` argument parser (commands modes, track, batch, main)."""
    ap = argparse.ArgumentParser(prog="python -m trussnb",
                                 description="Truss-bridge displacement from video.")
    sub = ap.add_subparsers(dest="command", required=True)
    m = sub.add_parser("modes", help="print the first N modes of a case's FE model")
    m.add_argument("--case", default="undamaged", choices=CASES)
    m.add_argument("--n", type=int, default=10, help="number of modes (default 10)")
    m.add_argument("--nominal", action="store_true",
                   help="nominal geometry instead of the PBGM's as-built one")
    m.set_defaults(func=_modes)
    t = sub.add_parser("track", help="track points through your own video (KLT, §2.2)")
    t.add_argument("video")
    t.add_argument("points", help="CSV with a header and columns label,u,v (pixels)")
    t.add_argument("--out", required=True, help="output netCDF file")
    t_def = schema_defaults("tracking")
    scaled = "px of a 1920-wide image, scaled to the video's width"
    t.add_argument("--roi", type=int, default=None,
                   help=f"ROI size [px of this video] (default: the params' "
                        f"{t_def['roi_size_px']:g} {scaled})")
    t.add_argument("--detector", choices=("ME", "HA"), default=None,
                   help=f"minimum eigenvalue (Shi-Tomasi) or Harris (default "
                        f"{t_def['detector']})")
    t.add_argument("--max-features", type=int, default=None,
                   help=f"features per ROI (default {t_def['max_features']})")
    t.add_argument("--win", type=int, default=None,
                   help=f"Lucas-Kanade window [px of this video] (default: the params' "
                        f"{t_def['win_size_px']:g} {scaled})")
    t.add_argument("--fb-max", type=float, default=None,
                   help=f"largest forward-backward error of a kept track [px] (default "
                        f"{t_def['fb_max_px']:g})")
    t.add_argument("--no-rmse", action="store_true", help="switch off the RMSE-band filter")
    t.add_argument("--no-svd", action="store_true", help="switch off the SVD filter")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_track)
    for name, what in (("batch", "run notebooks 00-06 for every case with papermill, then "
                                 "07_report"),
                       ("main", "the main job: the batch of all cases (same options)")):
        b = sub.add_parser(name, help=what)
        b.add_argument("--profile", default="quick", choices=("quick", "full"))
        b.add_argument("--cases", nargs="*", choices=CASES, help="default: all 11")
        b.add_argument("--jobs", type=int, default=2,
                       help="notebooks run at once on this machine (default 2)")
        b.add_argument("--force", action="store_true",
                       help="rerun cases even if their outputs are up to date")
        b.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on a Dask distributed cluster (e.g. tcp://host:8786); every "
                            "worker must see the same project and output folders")
        b.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                       help="a params value for every case, over the YAML files (e.g. "
                            "--set tracking.detector=HA); checked against the schema")
        b.add_argument("-p", "--parameter", action="append", metavar="NAME=VALUE",
                       help="a notebook's presentation parameter, for every notebook "
                            "declaring it")
        b.add_argument("--no-report", action="store_true", help="skip 07_report")
        b.add_argument("--quiet", action="store_true", help="no progress bar")
        b.set_defaults(func=_batch)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code (2 for bad input, with a message)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
