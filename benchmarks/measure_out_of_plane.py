"""Measurement: can a single camera beat the out-of-plane floor of Table 3?

    .venv/bin/python benchmarks/measure_out_of_plane.py              # full profile, 11 cases
    .venv/bin/python benchmarks/measure_out_of_plane.py --no-sensitivity --cases undamaged

Reads the existing stage outputs of every case (``ga_refinement.nc``,
``tracking.nc``, ``displacement.nc``; the undamaged case's
``geometry_optimisation.nc`` and ``reference_displacement.nc``) and converts
the tracked pixels to metres by the methods of :mod:`trussnb.method.expansion`:

PC       plane-constrained back-projection (rays ∩ the near truss plane y = 0)
OPTPC    PC × per-axis factors fitted on the undamaged case's measured motion
MX       modal expansion on the first K modes of the NOMINAL FE model
OPTMX    MX × per-axis factors fitted on the undamaged case (frozen for the rest)
OPTMXPC  y from the expansion, x and z from each node's own pixels (× factors)

alongside the six existing Table 3 columns and INV (Eq. 4, recomputed).
K is chosen on the undamaged case's measured displacements only (Eq. 10's
objective, the data the paper's optimisation uses), unless --k is given.

This is EVALUATION code: it reads ``truth.nc`` and the true camera
(``trussnb.evaluate.truth.true_pixel_displacement``) — to score every method
after the fact and to give the exact-pixel floors (the same conversions fed
with the true pixel motion). The conversions themselves see only the
calibration, the tracks, the nominal FE model and the undamaged reference.
The "as-built modes" rows of the sensitivity use the true (as-built,
damaged) FE model: an oracle, for comparison only.

Error measure (Table 3): per sensor the std over time of (estimated − true)
x and z; a case's figure is the mean of the 2 × 16 values, in 1e-4 m.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from trussnb.io.case import case_file
from trussnb.method.conversion import correction_factors
from trussnb.model.prior import nominal_mode_shapes, sensor_mode_shapes
from trussnb.model.structure import DEPTH_BARS
from trussnb.io import conventions as cv
from trussnb.method import expansion as ex
from trussnb.method.calibration import dlt
from trussnb.method.conversion import depth_interpolated_calibration, error_std, inv_displacement
from trussnb.io.params import CASES, load_params
from trussnb.io.paths import case_dir

EXISTING = ("tutorial_HA_TR", "OPTME_TR", "OPTME_INV", "HA_OPTTR", "OPTME_OPTTR", "proposed")
SHORT = {"tutorial_HA_TR": "HA/TR", "OPTME_TR": "ME/TR", "OPTME_INV": "ME/INV",
         "HA_OPTTR": "HA/OTR", "OPTME_OPTTR": "ME/OTR", "proposed": "Prop."}
K_CHOICES = (4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 20)


# ----- inputs (what the pipeline has) --------------------------------------------------
def load_inputs(case: str, profile: str) -> dict:
    """The measurement inputs of a case, read from its stage datasets (no truth)."""
    folder = case_dir(case, profile)
    g = cv.open_dataset(case_file(folder, "ga_refinement"))
    tr = cv.open_dataset(case_file(folder, "tracking"))
    sensor = g.role.values == "sensor"
    by_node = dict(zip(g.node.values[sensor].tolist(), g.nominal_xyz.values[sensor]))
    nodes = tr.node.values
    return {"folder": folder, "nodes": nodes, "points": tr.point.values,
            "xyz0": np.array([by_node[int(n)] for n in nodes]),
            "uv0": tr.reference_uv.values, "d_px": tr.displacement_px.values,
            "cal_uv": g.refined_uv.values, "cal_xyz": g.nominal_xyz.values,
            "cal_nodes": g.node.values,
            "cal": dlt(g.refined_uv.values, g.nominal_xyz.values, check=False)}


def reference(inp: dict) -> np.ndarray:
    """The undamaged case's measured sensor displacements (user data, as in Eq. 10)."""
    ref = cv.open_dataset(case_file(inp["folder"], "reference_displacement"))
    return ref.displacement.sel(sensor_node=inp["nodes"]).values


# ----- evaluation-only inputs ---------------------------------------------------------
def load_truth(case: str, profile: str, inp: dict) -> dict:
    """EVALUATION: true displacements, exact pixel motion, existing Table 3 row."""
    from trussnb.evaluate.truth import table3, true_pixel_displacement

    folder = inp["folder"]
    params = load_params(case, profile)
    truth = cv.open_dataset(case_file(folder, "truth"))
    t3 = table3(cv.open_dataset(case_file(folder, "displacement")), folder)
    return {"params": params, "true": truth.displacement.sel(node=inp["nodes"]).values,
            "exact": true_pixel_displacement(folder, params, inp["nodes"]),
            "table3": dict(zip(t3.conversion.values.tolist(), t3.error_std.values))}


def oracle_modes(params, nodes, k: int) -> np.ndarray:
    """EVALUATION/ORACLE: Φ of the as-built, damaged FE model the PBGM was made with."""
    from trussnb.synth.world import case_model

    return sensor_mode_shapes(case_model(params).modes(k), nodes, k)[0]


def wrong_support_modes(nodes, k: int) -> np.ndarray:
    """Φ of the nominal model with the roller end (s = 14) also fixed in x: a
    deliberately wrong support, for the sensitivity to model-form error."""
    from dataclasses import replace

    from trussnb.model.fe import FEModel, modal_analysis
    from trussnb.model.structure import build_truss

    truss = build_truss()
    model = FEModel.from_truss(truss)
    fixed = model.fixed.copy()
    for plane in ("near", "far"):
        fixed[6 * (truss.node("bottom", plane, 14) - 1)] = True
    return sensor_mode_shapes(modal_analysis(replace(model, fixed=fixed), n_modes=k),
                                 nodes, k)[0]


# ----- the methods --------------------------------------------------------------------
def convert(inp: dict, d_px: np.ndarray, method: str, *, phi=None, ridge=0.0,
            factors=(1.0, 1.0, 1.0), cal=None, xyz0=None) -> np.ndarray:
    """One conversion of ``d_px`` (time, node, 2) to (time, node, 3) metres."""
    cal = inp["cal"] if cal is None else cal
    xyz0 = inp["xyz0"] if xyz0 is None else xyz0
    f = np.asarray(factors, float)
    if method == "INV":
        return inv_displacement(cal, inp["uv0"], xyz0, d_px)
    if method == "PC":
        return ex.plane_displacement(cal, inp["uv0"], d_px) * f
    if method == "MX":
        return ex.expansion_displacement(cal, inp["uv0"], xyz0, d_px, phi, ridge=ridge,
                                         in_plane="modal", factors=f)
    if method == "MXPC":
        return ex.expansion_displacement(cal, inp["uv0"], xyz0, d_px, phi, ridge=ridge,
                                         in_plane="pixels", factors=f)
    raise ValueError(method)


def fit_factors(inp, d_px, ref, method, **kw) -> np.ndarray:
    """Per-axis factors of ``method`` on the undamaged case (its measured motion)."""
    if method == "PC":
        return correction_factors(convert(inp, d_px, "PC"), ref, (0, 2))
    return ex.fit_expansion_factors(kw.get("cal") or inp["cal"], inp["uv0"],
                                    inp["xyz0"] if kw.get("xyz0") is None else kw["xyz0"],
                                    d_px, kw["phi"], ref, ridge=kw.get("ridge", 0.0),
                                    in_plane="modal" if method == "MX" else "pixels")


def eq10(est, ref) -> float:
    """Eq. 10's objective (RMS of x, z about the time means) [m] — no truth needed."""
    e = (est - np.nanmean(est, 0)) - (ref - np.nanmean(ref, 0))
    return float(np.sqrt(np.nanmean(e[..., [0, 2]] ** 2)))


def choose_k(und: dict, ref: np.ndarray, phi_all: np.ndarray, ridge: float) -> tuple[int, dict]:
    """K minimising Eq. 10 on the undamaged case (fitted factors; user data only)."""
    score = {}
    for k in K_CHOICES:
        phi = phi_all[:, :, :k]
        c = fit_factors(und, und["d_px"], ref, "MX", phi=phi, ridge=ridge)
        score[k] = eq10(convert(und, und["d_px"], "MX", phi=phi, ridge=ridge, factors=c), ref)
    return min(score, key=score.get), score


# ----- printing ------------------------------------------------------------------------
def table(title, rows, cols, fmt="{:7.3f}"):
    print(f"\n{title}")
    w = max(len(r) for r in rows) + 1
    print(" " * w + " ".join(f"{c:>7s}" for c in cols))
    for name, vals in rows.items():
        print(f"{name:<{w}}" + " ".join(fmt.format(v) for v in vals))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="full")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--k", type=int, default=None, help="modes (default: chosen on undamaged)")
    ap.add_argument("--ridge", type=float, default=0.0)
    ap.add_argument("--no-sensitivity", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    cases = args.cases
    und = load_inputs("undamaged", args.profile)
    ref = reference(und)
    und_truth = load_truth("undamaged", args.profile, und)
    phi_nom_all = nominal_mode_shapes(und["nodes"], max(K_CHOICES))[0]
    if args.k is None:
        K, kscore = choose_k(und, ref, phi_nom_all, args.ridge)
        print("K chosen on the undamaged case's measured displacements (Eq. 10 objective, "
              "1e-4 m): " + ", ".join(f"K={k}: {v * 1e4:.3f}" for k, v in kscore.items())
              + f"  -> K = {K}")
    else:
        K = args.k
    phi = phi_nom_all[:, :, :K]

    # factors, fitted on the undamaged case (tracked pixels; for the exact-pixel
    # floors, refitted on the exact pixel motion: with perfect tracking there
    # is no tracker gain to absorb)
    fac = {}
    for src, d in (("tracked", und["d_px"]), ("exact", und_truth["exact"])):
        fac[src, "PC"] = fit_factors(und, d, ref, "PC")
        fac[src, "MX"] = fit_factors(und, d, ref, "MX", phi=phi, ridge=args.ridge)
        fac[src, "MXPC"] = fit_factors(und, d, ref, "MXPC", phi=phi, ridge=args.ridge)
    print("per-axis factors (x, y, z) fitted on undamaged, tracked pixels: "
          + "; ".join(f"{m} {np.round(fac['tracked', m], 4).tolist()}"
                      for m in ("PC", "MX", "MXPC")))

    data = {}
    for case in cases:
        inp = und if case == "undamaged" else load_inputs(case, args.profile)
        tru = und_truth if case == "undamaged" else load_truth(case, args.profile, inp)
        data[case] = (inp, tru)

    def score(case, d_key, method, **kw):
        inp, tru = data[case]
        d = inp["d_px"] if d_key == "tracked" else tru["exact"]
        return error_std(convert(inp, d, method, **kw), tru["true"])[0] * 1e4

    main_cols = [SHORT[m] for m in EXISTING] + ["INV", "PC", "OPTPC", "MX", "OPTMX", "OPTMXPC"]
    rows, floors = {}, {}
    for case in cases:
        tru = data[case][1]

        def new_columns(d_key):
            return [score(case, d_key, "INV"), score(case, d_key, "PC"),
                    score(case, d_key, "PC", factors=fac[d_key, "PC"]),
                    *[score(case, d_key, m, phi=phi, ridge=args.ridge, **kw)
                      for m, kw in (("MX", {}), ("MX", {"factors": fac[d_key, "MX"]}),
                                    ("MXPC", {"factors": fac[d_key, "MXPC"]}))]]

        rows[case] = [tru["table3"][m] * 1e4 for m in EXISTING] + new_columns("tracked")
        floors[case] = new_columns("exact")
    rows["mean"] = list(np.mean([rows[c] for c in cases], 0))
    floors["mean"] = list(np.mean([floors[c] for c in cases], 0))
    table(f"Table 3 with the new conversions, tracked pixels [1e-4 m]  (K = {K}, "
          f"ridge = {args.ridge})", rows, main_cols)
    table("Exact-pixel floors: the same conversions fed the true pixel motion [1e-4 m]",
          floors, ["INV", "PC", "OPTPC", "MX", "OPTMX", "OPTMXPC"])
    m = rows["mean"]
    inv, prop = m[main_cols.index("ME/INV")], m[main_cols.index("Prop.")]
    print("\ncut of the mean error vs un-optimised INV (ME/INV), target >= 70 %:")
    for c in ("Prop.", "PC", "OPTPC", "MX", "OPTMX", "OPTMXPC"):
        v = m[main_cols.index(c)]
        print(f"  {c:8s} {v:6.3f}  cut {100 * (1 - v / inv):5.1f} %   vs proposed "
              f"{100 * (1 - v / prop):+6.1f} %")

    # where the error sits (Fig. 6c): bottom (S1-8) vs top (S9-16) nodes, and how
    # well the lateral motion itself is recovered
    print("\nper-node split, mean over cases [1e-4 m]: bottom S1-8 | top S9-16;  "
          "y recovery (top nodes): RMS y error / RMS true y")
    split = {k: [] for k in ("ME/INV", "Prop.", "OPTMX")}
    yrec = []
    for case in cases:
        inp, tru = data[case]
        disp = cv.open_dataset(case_file(inp["folder"], "displacement")).displacement
        ests = {"ME/INV": convert(inp, inp["d_px"], "INV"),
                "Prop.": disp.sel(conversion="proposed").values,
                "OPTMX": convert(inp, inp["d_px"], "MX", phi=phi, ridge=args.ridge,
                                 factors=fac["tracked", "MX"])}
        for k, e in ests.items():
            per = error_std(e, tru["true"])[1]
            split[k].append((per[:8].mean(), per[8:].mean()))
        ey = ests["OPTMX"][:, 8:, 1] - (tru["true"][:, 8:, 1] - tru["true"][:1, 8:, 1])
        yrec.append(np.std(ey, 0).mean() / np.std(tru["true"][:, 8:, 1], 0).mean())
    for k, v in split.items():
        b, t = np.mean(v, 0) * 1e4
        print(f"  {k:7s} bottom {b:.3f} | top {t:.3f}")
    print(f"  OPTMX lateral (y) of the top chord: error / signal = {np.mean(yrec):.2f} "
          f"(min {np.min(yrec):.2f}, max {np.max(yrec):.2f}); 0 perfect, 1 = no information")

    if not args.no_sensitivity:
        sensitivity(data, cases, und, ref, und_truth, phi_nom_all, K, args)
    print(f"\n({time.perf_counter() - t0:.0f} s)")


def sensitivity(data, cases, und, ref, und_truth, phi_nom_all, K, args) -> None:
    """Mean over cases of OPTMX / OPTMXPC (tracked | exact pixels) under variations."""
    def mean_err(phis, ridge=0.0, cal_fn=None, fitted=True, methods=("MX", "MXPC")):
        out = []
        for src in ("tracked", "exact"):
            d_und = und["d_px"] if src == "tracked" else und_truth["exact"]
            kw_und = cal_fn(und) if cal_fn else {}
            for meth in methods:
                c = (fit_factors(und, d_und, ref, meth, phi=phis["undamaged"], ridge=ridge,
                                 **kw_und) if fitted else np.ones(3))
                errs = []
                for case in cases:
                    inp, tru = data[case]
                    d = inp["d_px"] if src == "tracked" else tru["exact"]
                    kw = cal_fn(inp) if cal_fn else {}
                    e = convert(inp, d, meth, phi=phis[case], ridge=ridge, factors=c, **kw)
                    errs.append(error_std(e, tru["true"])[0])
                out.append(np.mean(errs) * 1e4)
        return out  # tracked MX, tracked MXPC, exact MX, exact MXPC

    cols = ["MX", "MXPC", "MX*", "MXPC*"]
    print("\nSensitivity: mean over the cases [1e-4 m]; OPTMX, OPTMXPC with tracked "
          "pixels | the same with exact pixels (*); factors refitted on undamaged each time")
    rows = {}
    for k in K_CHOICES:
        rows[f"K = {k:2d}" + ("  (chosen)" if k == K else "")] = mean_err(
            {c: phi_nom_all[:, :, :k] for c in cases}, args.ridge)
    table("number of nominal modes K", rows, cols)

    rows = {}
    for r in (0.0, 0.003, 0.01, 0.03, 0.1):
        rows[f"ridge {r:g}"] = mean_err({c: phi_nom_all[:, :, :K] for c in cases}, r)
    table(f"ridge (lambda = ridge * sigma_max(J Phi)), K = {K}", rows, cols)

    rows = {}
    nominal = {c: phi_nom_all[:, :, :K] for c in cases}
    rows["nominal model, factors fitted"] = mean_err(nominal, args.ridge)
    rows["nominal model, no factors"] = mean_err(nominal, args.ridge, fitted=False)
    go = cv.open_dataset(case_file(und["folder"], "geometry_optimisation"))
    scale = go.scale_factor.values
    scaled = nominal_mode_shapes(und["nodes"], K, scale=tuple(scale))[0]
    rows["Table-2-scaled geometry model"] = mean_err({c: scaled for c in cases}, args.ridge)
    s_ab = [data[c][1]["params"] for c in cases]
    from trussnb.synth.world import as_built_scale
    ab = nominal_mode_shapes(und["nodes"], K, scale=as_built_scale(s_ab[0]))[0]
    rows["as-built geometry, undamaged (oracle)"] = mean_err({c: ab for c in cases}, args.ridge)
    orc = {c: oracle_modes(data[c][1]["params"], data[c][0]["nodes"], K) for c in cases}
    rows["as-built + damage modes (oracle)"] = mean_err(orc, args.ridge)
    # deliberately wrong models (model-form error the PBGM does not have)
    from trussnb.model.structure import YOUNGS_MODULUS
    g_iso = nominal_mode_shapes(und["nodes"], K, G=YOUNGS_MODULUS / 2.6)[0]
    rows["wrong model: G = E/2.6 (not 4.3 E)"] = mean_err({c: g_iso for c in cases},
                                                          args.ridge)
    pinned = wrong_support_modes(und["nodes"], K)
    rows["wrong model: both ends fixed in x"] = mean_err({c: pinned for c in cases},
                                                         args.ridge)

    def opt_cal(inp):
        cal = depth_interpolated_calibration(inp["cal_uv"], inp["cal_xyz"], inp["cal_nodes"],
                                             scale=scale, n_int=int(go.n_int),
                                             bars=DEPTH_BARS)
        return {"cal": cal, "xyz0": inp["xyz0"] * scale}
    rows["Eq. 10-optimised calibration"] = mean_err(nominal, args.ridge, cal_fn=opt_cal)
    table(f"model and calibration (K = {K}; Table 2 scale {np.round(scale, 3).tolist()}, "
          f"N_int = {int(go.n_int)})", rows, cols)


if __name__ == "__main__":
    main()
