"""The ``python -m trussnb`` commands."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from .params import CASES, ParamsError, load_params

__all__ = ["main"]


def _modes(args: argparse.Namespace) -> int:
    from .fe import case_model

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


def _main(args: argparse.Namespace) -> int:
    """The main job: every stage that exists (00-06), for every case.

    A failing case is reported and the others go on; the exit code says
    whether all passed. Ends with Table 3 and the figures in
    ``outputs/[quick/]figures``.
    """
    import traceback

    import matplotlib

    matplotlib.use("Agg")
    from . import conventions as cv
    from . import evaluation, pbgm, pipeline
    from .fe import case_model
    from .paths import case_dir, outputs_dir
    from .plots import contact_sheet, plot_truss, plot_vertical_modes

    profile = args.profile
    out = (outputs_dir() if profile == "full" else outputs_dir() / profile) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    cases = args.cases or list(CASES)
    failed: dict[str, str] = {}

    def stage(case, what, fn):
        if case in failed:
            return None
        try:
            return fn()
        except Exception as exc:  # one case failing must not stop the others
            failed[case] = f"{what}: {type(exc).__name__}: {exc}"
            traceback.print_exc(file=sys.stderr)
            return None

    print(f"{'case':<10} {'member':>6} {'reduction':>9}  {'V1 [Hz]':>8} {'V2 [Hz]':>8} "
          f"{'V3 [Hz]':>8}   (as-built FE model)")
    for case in cases:
        p = load_params(case, profile)
        ds = case_model(p).modes(p["fe.n_modes"])
        v = ds.frequency.values[ds.vertical_order.values > 0][:3]
        print(f"{case:<10} {p['damage.member']:>6} {p['damage.reduction']:>9.3f}  "
              + " ".join(f"{f:8.3f}" for f in v), flush=True)
        stage(case, "00 PBGM data", lambda: pbgm.ensure_case(p, progress=not args.quiet))
        stage(case, "01 calibration", lambda: pipeline.calibrate_case(p))
        stage(case, "02 GA refinement", lambda: pipeline.refine_case(p, progress=False))
        stage(case, "03 tracking", lambda: pipeline.track_case(p, progress=False))
        stage(case, "03 tracking (HA, picked)", lambda: pipeline.track_case(
            p, progress=False, points="picked", detector="HA", rmse_filter=False,
            svd_filter=False, name="tracking_ha_picked.nc"))
        if case == "undamaged":
            cm = case_model(p)
            plot_truss(cm.model.truss).savefig(out / "truss.png", dpi=110, bbox_inches="tight")
            plot_vertical_modes(cm.model.truss, ds).savefig(out / "vertical_modes.png",
                                                            dpi=100, bbox_inches="tight")
    if "undamaged" not in cases:
        print("the undamaged case is not in --cases: stages 04-06 need it (its geometry "
              "optimum and twin are reused); stopping after stage 03", file=sys.stderr)
    elif "undamaged" in failed:
        print("the undamaged case failed: no geometry optimisation, no Table 3", file=sys.stderr)
    else:
        p0 = load_params("undamaged", profile)
        opt = stage("undamaged", "04 geometry optimisation",
                    lambda: pipeline.geometry_optimisation(p0, progress=False))
        for case in cases:
            if opt is not None:
                stage(case, "04 conversion",
                      lambda: pipeline.convert_case(load_params(case, profile), opt))
            else:
                failed.setdefault(case, "04 conversion: no geometry optimum (undamaged failed)")
        ok = [c for c in cases if c not in failed]
        if opt is not None and ok:
            print(f"\nTable 2 (undamaged): scale factors {np.round(opt.scale_factor.values, 4)}, "
                  f"N_int {int(opt.n_int)}, error {float(opt.error_initial):.3e} m -> "
                  f"{float(opt.error_optimised):.3e} m")
            t3 = evaluation.table3_all(profile, ok)
            table = (1e4 * t3.error_std).to_pandas()
            table.loc["mean"] = table.mean()
            print("\nTable 3: error std [1e-4 m] (mean over 16 sensors of the std of x and z)")
            print(table.round(3).to_string())
        # stage 05: modal identification; stage 06: the twin
        nper = 512 if profile == "full" else 128
        recs = (1200, None) if profile == "full" else (None,)
        print("\nTable 4 (whole record, EFDD): camera / truth [Hz], MAC; FE exact")
        for case in [c for c in cases if c not in failed]:
            pc = load_params(case, profile)
            m = stage(case, "05 modal identification",
                      lambda: pipeline.identify_case(pc, n_samples=recs, nperseg=nper))
            if m is None:
                continue
            t4 = stage(case, "05 Table 4", lambda: evaluation.table4(pc, case_dir(case, profile),
                                                                      m))
            if t4 is not None:
                cv.write_dataset(t4, case_dir(case, profile) / "table4.nc")
                w = t4.isel(record=-1)
                print(f"  {case:<10} " + "  ".join(
                    f"{c:7.3f}/{t:7.3f} {q:.3f}" for c, t, q in zip(
                        w.camera_frequency_efdd.values, w.truth_frequency_efdd.values,
                        w.mac.values)) + "   FE " + " ".join(
                    f"{f:.3f}" for f in w.fe_frequency.values))
        tw = (stage("undamaged", "06 twin tuning", lambda: pipeline.tune_twin(p0))
              if "undamaged" not in failed else None)
        if tw is not None:
            print(f"\nTable 5: tuned twin E/rho factor {tw.attrs['E_over_rho_factor']:.4f}, "
                  f"G/E factor {tw.attrs['G_over_E_factor']:.4f} ({tw.attrs['n_ties']} tied "
                  f"points); frequencies initial {np.round(tw.initial_frequency.values, 3)} -> "
                  f"tuned {np.round(tw.tuned_frequency.values, 3)} Hz, experiment "
                  f"{np.round(tw.experiment_frequency.values, 3)} Hz")
    contact_sheet(pbgm.first_frames(profile, cases)).savefig(out / "first_frames.png", dpi=90,
                                                            bbox_inches="tight")
    print(f"\nfigures: {out}")
    n_failed = len([c for c in cases if c in failed])
    print(f"\n{len(cases) - n_failed} of {len(cases)} cases passed")
    for case, why in failed.items():
        print(f"  FAILED {case}: {why}")
    return 1 if failed else 0


def _track(args: argparse.Namespace) -> int:
    from .tracking import TrackingError, TrackingSettings, track_points_file
    from .video import VideoError

    try:
        s = TrackingSettings(roi_size=args.roi, detector=args.detector,
                             max_features=args.max_features, win_size=args.win,
                             rmse_filter=not args.no_rmse, svd_filter=not args.no_svd,
                             fb_max_px=args.fb_max)
        ds = track_points_file(args.video, args.points, args.out, settings=s,
                               progress=not args.quiet)
    except (TrackingError, VideoError) as exc:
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
    t.add_argument("--roi", type=int, default=41, help="ROI size [px] (default 41)")
    t.add_argument("--detector", choices=("ME", "HA"), default="ME",
                   help="minimum eigenvalue (Shi-Tomasi) or Harris")
    t.add_argument("--max-features", type=int, default=60, help="features per ROI")
    t.add_argument("--win", type=int, default=11, help="Lucas-Kanade window [px] (default 11)")
    t.add_argument("--fb-max", type=float, default=0.3,
                   help="largest forward-backward error of a kept track [px]")
    t.add_argument("--no-rmse", action="store_true", help="switch off the RMSE-band filter")
    t.add_argument("--no-svd", action="store_true", help="switch off the SVD filter")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_track)
    mj = sub.add_parser("main", help="the main job: all stages that exist, all cases")
    mj.add_argument("--profile", default="quick", choices=("quick", "full"))
    mj.add_argument("--cases", nargs="*", choices=CASES, help="default: all 11")
    mj.add_argument("--quiet", action="store_true", help="no progress bars")
    mj.set_defaults(func=_main)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
