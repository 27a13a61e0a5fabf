"""The field world's OpenSees truth (trussnb.synth.opensees_truth): verified against
closed forms, Newmark's known error, its Rayleigh damping and the nominal model."""
import subprocess
import sys

import numpy as np
import pytest

from trussnb.model.structure import build_truss
from trussnb.synth import opensees_truth as ot
from trussnb.synth._opensees import ops

E, G = 18.5e9, 79.3e9


@pytest.fixture(scope="module")
def field_model():
    return ot.build_field_model()


def _static_midspan(L: float, r: float, n_el: int, P: float = 10.0) -> tuple[float, float]:
    """Mid-span deflection of a simply supported tube of span L with rigid end arms r."""
    sec = build_truss().section
    o = ops()
    o.wipe()
    o.model("basic", "-ndm", 3, "-ndf", 6)
    o.node(1, 0.0, 0.0, 0.0)
    o.node(2, L, 0.0, 0.0)
    inner = list(range(3, 3 + n_el - 1))
    for k, tag in enumerate(inner, 1):               # internal nodes on the flexible part
        o.node(tag, r + (L - 2 * r) * k / n_el, 0.0, 0.0)
    o.fix(1, 1, 1, 1, 1, 0, 0)                       # pin (and torsion held)
    o.fix(2, 0, 1, 1, 0, 0, 0)                       # roller
    ot.add_member_chain(o, [1, *inner, 2], [[r, 0, 0], [-r, 0, 0]], area=sec.area, E=E, G=G,
                        J=sec.torsion_constant, I=sec.second_moment)
    mid = inner[len(inner) // 2]
    assert abs(o.nodeCoord(mid)[0] - L / 2) < 1e-12
    o.timeSeries("Linear", 1)
    o.pattern("Plain", 1, 1)
    o.load(mid, 0.0, 0.0, -P, 0.0, 0.0, 0.0)
    o.constraints("Plain")
    o.numberer("RCM")
    o.system("BandGeneral")
    o.algorithm("Linear")
    o.integrator("LoadControl", 1.0)
    o.analysis("Static")
    assert o.analyze(1) == 0
    w = -o.nodeDisp(mid, 3)
    o.wipe()
    return w, E * sec.second_moment


@pytest.mark.parametrize("r", [0.0, 0.015, 0.05])
def test_static_point_load_matches_the_closed_form(r):
    """One member split into 6 elasticBeamColumns (the field model's chain, with and without
    its rigid end arms): w = P (L³/8 − r³) / (6 E I), i.e. P L³ / (48 E I) for r = 0."""
    L, P = 0.5612, 10.0
    w, EI = _static_midspan(L, r, 6, P)
    exact = P * (L**3 / 8 - r**3) / (6 * EI)
    assert w == pytest.approx(exact, rel=1e-6)
    if r:       # the arms change w by 8 r³/L³ ≥ 1.5e-4, far beyond the tolerance
        assert abs(w - P * L**3 / (48 * EI)) / exact > 1e-4


def test_newmark_sdof_matches_the_exact_response_within_the_period_error():
    """Free vibration of a mass on a spring from an initial velocity (u0 = 0, so a0 = 0 is
    consistent): average-acceleration Newmark keeps the amplitude and shifts the phase by
    the period error; so u_n = (v0/ω) sin(ω̄ t_n), ω̄ = (2/Δt) atan(ω Δt / 2), and
    |u_n − (v0/ω) sin(ω t_n)| ≤ (v0/ω) ω t_n (ω Δt)² / 12."""
    m, k, v0 = 2.0, 2.0 * (2 * np.pi * 5.0) ** 2, 0.3
    w = np.sqrt(k / m)
    dt = 0.1 / w                                     # ω Δt = 0.1
    n = 600                                          # ≈ 9.5 periods
    o = ops()
    o.wipe()
    o.model("basic", "-ndm", 1, "-ndf", 1)
    o.node(1, 0.0)
    o.node(2, 0.0)
    o.fix(1, 1)
    o.mass(2, m)
    o.uniaxialMaterial("Elastic", 1, k)
    o.element("zeroLength", 1, 1, 2, "-mat", 1, "-dir", 1)
    o.setNodeVel(2, 1, v0, "-commit")
    ot.newmark_analysis(o, dt)
    u = np.empty(n)
    for i in range(n):
        assert o.analyze(1, dt) == 0
        u[i] = o.nodeDisp(2, 1)
    o.wipe()
    t = dt * np.arange(1, n + 1)
    w_bar = 2 / dt * np.arctan(w * dt / 2)
    amp = v0 / w
    np.testing.assert_allclose(u, amp * np.sin(w_bar * t), rtol=0, atol=1e-9 * amp)
    err = np.abs(u - amp * np.sin(w * t))
    bound = amp * w * t * (w * dt) ** 2 / 12
    assert np.all(err <= bound * 1.001 + 1e-12 * amp)
    assert err.max() > 0.5 * bound[-1]               # the period error is really there


def _free_decay_rate(model, mode_order: int, duration_s: float) -> tuple[float, float, float]:
    """(measured ζ, Rayleigh ζ, ω) of the free decay of the field model from a vertical mode."""
    o = ops()
    model.build(o)
    lam = np.asarray(o.eigen(16))
    joints = np.array([[o.nodeEigenvector(n, r + 1) for n in range(1, model.n_joints + 1)]
                       for r in range(len(lam))])
    vert = ot._classify_vertical(joints, model.truss)
    r = int(np.flatnonzero(vert)[mode_order - 1])
    w = float(np.sqrt(lam[r]))
    scale = 1e-3 / np.abs(joints[r, :, :3]).max()
    for n in range(1, model.n_nodes + 1):
        for dof, val in enumerate(o.nodeEigenvector(n, r + 1), 1):
            o.setNodeDisp(n, dof, scale * val, "-commit")
    alpha, beta = model.rayleigh
    o.rayleigh(alpha, beta, 0.0, 0.0)
    dt = 1 / 960
    ot.newmark_analysis(o, dt)
    node = ot.MIDSPAN_NODE if mode_order % 2 else model.truss.node("bottom", "near", 4)
    z = np.empty(int(duration_s / dt))
    for i in range(len(z)):
        o.analyze(1, dt)
        z[i] = o.nodeDisp(node, 3)
    o.wipe()
    pk = np.flatnonzero((np.abs(z[1:-1]) > np.abs(z[:-2])) & (np.abs(z[1:-1]) >= np.abs(z[2:]))) + 1
    # parabolic refinement of each |peak| through its neighbours
    y0, y1, y2 = np.abs(z[pk - 1]), np.abs(z[pk]), np.abs(z[pk + 1])
    peak = y1 - 0.125 * (y2 - y0) ** 2 / (y2 - 2 * y1 + y0)
    tpk = (pk + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) * dt
    slope = np.polyfit(tpk, np.log(peak), 1)[0]
    return -slope / w, alpha / (2 * w) + beta * w / 2, w


@pytest.mark.slow
@pytest.mark.parametrize("order, duration", [(1, 1.0), (3, 0.4)])
def test_free_decay_matches_the_rayleigh_damping(field_model, order, duration):
    """Released from a vertical mode's shape, the field model decays at its Rayleigh
    damping ζ = α/(2ω) + βω/2 (the first vertical mode damped mostly by α, the third
    mostly by β), as Newmark's discrete pole z = (1 + sΔt/2)/(1 − sΔt/2) of
    s = −ζω + iω√(1 − ζ²) says: the decay rate −ln|z|/Δt lags ζω by ≈ (ωΔt)²/4
    (0.07 % for the first mode, 3 % for the third at 960 Hz)."""
    zeta, expected, w = _free_decay_rate(field_model, order, duration)
    dt = 1 / 960
    s = complex(-expected * w, w * np.sqrt(1 - expected**2))
    discrete = -np.log(abs((1 + s * dt / 2) / (1 - s * dt / 2))) / dt / w
    assert zeta == pytest.approx(discrete, rel=0.01)
    assert abs(discrete / expected - 1) == pytest.approx((w * dt) ** 2 / 4, rel=0.1)
    hi, lo = field_model.options.damping_ratios      # 2 % at 8 Hz, 1 % at 50 Hz
    assert 0.8 * lo < zeta < 1.2 * hi


@pytest.fixture(scope="module")
def report():
    """The quick profile's record (2 s at 960 Hz, two worker processes)."""
    return ot.independence_report(seed=0, duration_s=2.0)


@pytest.mark.slow
def test_field_model_is_independent_of_but_close_to_the_nominal(report):
    """The field truth is close to the nominal model (first three vertical frequencies
    within 10 %, MAC ≥ 0.9 at the 16 sensors) but not inside its expansion basis: at
    least 1e-3 of the sensor-motion energy lies outside the span of the nominal modes
    below 60 Hz (the paper world: 1.7e-5)."""
    ratio = np.asarray(report["frequency_ratio"])
    assert np.all(np.abs(ratio - 1) <= 0.10), report
    assert np.all(np.asarray(report["mac_sensors"]) >= 0.9), report
    assert report["out_of_span_share"] >= 1e-3, report
    assert report["out_of_span_share_video"] >= 1e-3, report
    assert report["rms_vertical_m"] == pytest.approx(1e-3, rel=1e-5)
    assert report["rms_lateral_m"] == pytest.approx(0.4e-3, rel=1e-5)
    assert report["n_expansion_modes"] == 11


@pytest.mark.slow
def test_field_response_layout_and_determinism(field_model):
    """A short record: dimensions, float32, rigid-zone end stations, and same seed →
    bit-identical output (one process, both force sets in turn)."""
    kw = dict(model=field_model, duration_s=0.05, seed=3, warmup_s=0.1, workers=1,
              member_load_patterns=2, lateral_ratio=1.0,   # (the start-up is lateral-heavy)
              rms_vertical_m=1e-3)
    a = ot.field_response(**kw)
    b = ot.field_response(**kw)
    n_t = int(round(0.05 * 960))
    assert a.displacement.shape == (n_t, 56, 3) and a.displacement.dtype == np.float32
    assert a.rotation_angle.shape == (n_t, 56, 3)
    assert a.member_displacement.shape == (n_t, 160, 5, 6)
    assert a.time.values[0] == 0.0 and a.time.values[1] == pytest.approx(1 / 960)
    for v in a.data_vars:
        np.testing.assert_array_equal(a[v].values, b[v].values)
    assert a.attrs["method"].startswith("OpenSeesPy Newmark")

    def rms(node, comp):
        return float(np.sqrt(np.mean(a.displacement.sel(node=node, component=comp).values
                                     .astype(float) ** 2)))

    assert rms(ot.MIDSPAN_NODE, "z") == pytest.approx(1e-3, rel=1e-5)
    assert rms(ot.TOP_MIDSPAN_NODE, "y") == pytest.approx(1e-3, rel=1e-5)
    # station 0 of a member is its first joint's rigid-body motion through the offset
    k = 5
    i = int(field_model.truss.connectivity[k, 0])
    u, th = a.displacement.sel(node=i).values, a.rotation_angle.sel(node=i).values
    d = field_model.offsets[k, 0]
    np.testing.assert_allclose(a.member_displacement.values[:, k, 0, :3], u + np.cross(th, d),
                               rtol=1e-5, atol=1e-12)
    c = ot.field_response(**{**kw, "seed": 4})
    assert not np.array_equal(a.displacement.values, c.displacement.values)


def test_loader_works_in_a_fresh_interpreter():
    """openseespy's bundled BLAS/LAPACK/gfortran load without any environment variable."""
    code = ("from trussnb.synth._opensees import ops; o = ops(); o.wipe(); "
            "o.model('basic', '-ndm', 1, '-ndf', 1); o.node(1, 0.0); print('ok', o.version())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok 3.7")


def test_the_truth_does_not_use_the_pipelines_models():
    """No inverse crime: building the field model, its modes and its response imports
    neither the package's FE model nor its prior nor the paper world's response."""
    code = ("import sys; from trussnb.synth import opensees_truth as ot; "
            "m = ot.build_field_model(); ot.field_modes(m, 3); "
            "ot.field_response(model=m, duration_s=0.01, warmup_s=0.02, workers=1, "
            "lateral_ratio=1.0, rms_vertical_m=1e-3, member_load_patterns=1); "
            "print(sorted(k for k in sys.modules if k.startswith('trussnb.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    loaded = out.stdout
    assert "trussnb.model.structure" in loaded
    for name in ("trussnb.model.fe", "trussnb.model.prior", "trussnb.synth.response",
                 "trussnb.synth.world"):
        assert f"'{name}'" not in loaded
