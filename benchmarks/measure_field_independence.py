"""How independent the field world's truth is of the pipeline's nominal model.

    .venv/bin/python benchmarks/measure_field_independence.py [--seeds 3] [--duration 2]

For the undamaged field model (OpenSeesPy, :mod:`trussnb.synth.opensees_truth`) against
the package's nominal FE model of the drawing, prints

* the first three vertical modes: nominal and field frequencies, their ratio, the MAC at
  the 16 sensors (x, y, z) and the field mode each matches;
* each matched field mode's sensor shape outside the span of the expansion basis (the
  nominal modes below the video's Nyquist frequency);
* the out-of-span share of the response (energy of the sensors' motion outside that
  span), over x, y and z together and per axis, per force seed, with the default loads
  (along the members and at the joints, ``member_load_ratio`` 1) and with joint forces
  only (``member_load_ratio`` 0); and the same share of the paper world's truth (its
  modal superposition of the as-built FE model, the undamaged case's tune seed, the
  same record length) for comparison.

These are the numbers ``docs/field_world.md`` quotes. No choice is made here.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from trussnb.synth.opensees_truth import independence_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="force seeds 0 .. N-1")
    ap.add_argument("--duration", type=float, default=2.0, help="record length [s]")
    a = ap.parse_args()
    t0 = time.time()
    rows = []
    for ratio in (1.0, 0.0):
        for seed in range(a.seeds if ratio == 1.0 else 1):
            r = independence_report(seed=seed, duration_s=a.duration, member_load_ratio=ratio)
            rows.append((ratio, seed, r))
            print(f"  member_load_ratio {ratio:g}, seed {seed}: {time.time() - t0:.0f} s",
                  flush=True)
    r = rows[0][2]
    paper = _paper_share(a.duration, r["n_expansion_modes"])
    print("\n== vertical modes: nominal FE vs the field (OpenSeesPy) model ==")
    for k in range(3):
        print(f"  V{k + 1}: nominal {r['frequencies_nominal_hz'][k]:7.3f} Hz, field "
              f"{r['frequencies_field_hz'][k]:7.3f} Hz ({100 * (r['frequency_ratio'][k] - 1):+.1f} %),"
              f" MAC at the sensors {r['mac_sensors'][k]:.3f}, field mode {r['field_modes'][k]}, "
              f"shape outside the basis {r['shape_out_of_span'][k]:.1e}")
    print(f"  field frequencies (first 15) [Hz]: {np.round(r['field_frequencies_hz'], 2)}")
    print(f"\n== out-of-span share of the response ({r['n_expansion_modes']} nominal modes "
          f"below Nyquist, {a.duration:g} s) ==")
    print("  loads                      seed   x, y, z    x only     y only     z only")
    for ratio, seed, q in rows:
        ax = q["out_of_span_share_axis"]
        label = "members and joints (default)" if ratio == 1.0 else "joint forces only"
        print(f"  {label:<28} {seed:3d}   {q['out_of_span_share']:.2e}   {ax['x']:.2e}   "
              f"{ax['y']:.2e}   {ax['z']:.2e}")
    print(f"  {'paper world (its truth)':<28} {'':3}   {paper['all']:.2e}   {paper['x']:.2e}   "
          f"{paper['y']:.2e}   {paper['z']:.2e}")


def _paper_share(duration: float, k: int) -> dict:
    """The paper world's truth against the same nominal basis (tune seed of undamaged)."""
    from trussnb.io.params import load_params
    from trussnb.model.prior import nominal_mode_shapes
    from trussnb.model.structure import build_truss
    from trussnb.synth.opensees_truth import out_of_span_share
    from trussnb.synth.response import ambient_response
    from trussnb.synth.world import case_model

    p = load_params("undamaged", "quick", overrides={"seeds.role": "tune"})
    resp = ambient_response(case_model(p), p, duration_s=duration)
    sensors = build_truss().sensor_nodes
    u = resp.displacement.sel(node=sensors).values.astype(float).reshape(
        resp.sizes["time"], -1)
    basis = nominal_mode_shapes(sensors, k)[0].reshape(-1, k)
    return {"all": out_of_span_share(u, basis),
            **{c: out_of_span_share(u[:, j::3], basis[j::3]) for j, c in enumerate("xyz")}}


if __name__ == "__main__":
    main()
