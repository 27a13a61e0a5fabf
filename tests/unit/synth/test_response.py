"""Ambient response (SPEC §2): integrator exactness, stochastic level, spectrum, truth."""
import numpy as np
import pytest
import scipy.signal as sg

import trussnb.synth.response as resp
from trussnb.io import conventions as cv
from trussnb.synth.world import case_model
from trussnb.io.params import load_params
from trussnb.synth.response import (ambient_response, integrate_modal, member_deflection,
                              modal_damping, modal_filters)
from trussnb.model.structure import node_number

FPS = 120.0
W, ZETA = 2 * np.pi * 8.0, 0.015   # a mode like the first vertical one


def _rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


# --- the modal integrator ---------------------------------------------------------------

def _ramp_response(t, w=W, z=ZETA):
    """q for p(t) = t (t ≥ 0) from rest: q'' + 2 z w q' + w² q = t."""
    t = np.clip(t, 0.0, None)
    wd = w * np.sqrt(1 - z * z)
    q = (t - 2 * z / w) / w**2 + np.exp(-z * w * t) * (
        2 * z / w**3 * np.cos(wd * t) - (1 - 2 * z * z) / (w * w * wd) * np.sin(wd * t))
    return np.where(t > 0, q, 0.0)


def test_integrator_exact_for_piecewise_linear_force():
    """A ramp held after 0.2 s (a smoothed step) is piecewise linear: FOH is exact."""
    dt = 1 / 960
    t = np.arange(20000) * dt
    t1 = 192 * dt
    p = t - np.clip(t - t1, 0, None)
    exact = _ramp_response(t) - _ramp_response(t - t1)
    q = integrate_modal(W, ZETA, p, dt)
    assert np.abs(q - exact).max() < 1e-10 * np.abs(exact).max()
    # the hold: the record ends at the static deflection t1 / w²
    assert q[-1] == pytest.approx(t1 / W**2, rel=1e-6)


def test_integrator_matches_closed_form_sinusoid_at_fine_step():
    dt, Om = 1e-5, 2 * np.pi * 3.0
    t = np.arange(200001) * dt
    q = integrate_modal(W, ZETA, np.sin(Om * t), dt)
    wd, D = W * np.sqrt(1 - ZETA**2), (W * W - Om * Om) ** 2 + (2 * ZETA * W * Om) ** 2
    steady = ((W * W - Om * Om) * np.sin(Om * t) - 2 * ZETA * W * Om * np.cos(Om * t)) / D
    A = 2 * ZETA * W * Om / D
    B = (ZETA * W * A - (W * W - Om * Om) * Om / D) / wd
    exact = steady + np.exp(-ZETA * W * t) * (A * np.cos(wd * t) + B * np.sin(wd * t))
    assert np.abs(q - exact).max() < 1e-8 * np.abs(exact).max()


def test_filters_static_gain_and_vectorised_modes():
    w, z = np.array([30.0, 200.0, 900.0]), np.array([0.01, 0.02, 0.05])
    b, a = modal_filters(w, z, 1 / 960)
    np.testing.assert_allclose(b.sum(1) / a.sum(1), 1 / w**2, rtol=1e-11)
    p = np.random.default_rng(0).standard_normal((500, 3))
    q = integrate_modal(w, z, p, 1 / 960)
    for r in range(3):
        np.testing.assert_array_equal(q[:, r], integrate_modal(w[r], z[r], p[:, r], 1 / 960))


def test_sdof_white_noise_variance_matches_analytic():
    """σ_q² = π S_p / (2 ζ ω³) with S_p = σ_p² dt / (2π): σ_q² = σ_p² dt / (4 ζ ω³)."""
    w, z, dt, sig, T = 2 * np.pi * 5.0, 0.05, 1e-3, 3.0, 4000.0
    n_warm = int(20 / (z * w) / dt)
    p = sig * np.random.default_rng(7).standard_normal(n_warm + int(T / dt))
    q = integrate_modal(w, z, p, dt)[n_warm:]
    expected = sig**2 * dt / (4 * z * w**3)
    # narrow-band Gaussian: var(σ̂²)/σ⁴ ≈ 1 / (ζ ω T); allow four standard errors
    tol = 4 / np.sqrt(z * w * T)
    assert tol < 0.06
    assert np.var(q) == pytest.approx(expected, rel=tol)


def test_modal_damping_in_range_and_seeded():
    p = load_params("undamaged", "quick")
    d = modal_damping(200, p, np.random.default_rng(3))
    assert d.min() >= p["excitation.damping_min"] and d.max() <= p["excitation.damping_max"]
    assert 0.013 < d.mean() < 0.017
    np.testing.assert_array_equal(d[:50], modal_damping(50, p, np.random.default_rng(3)))


# --- the truth --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def quick():
    out = {}
    for case in ("undamaged", "damage01"):
        p = load_params(case, "quick")
        cm = case_model(p)
        out[case] = (p, cm, ambient_response(cm, p))
    return out


@pytest.mark.parametrize("case", ["undamaged", "damage01"])
def test_rms_targets(quick, case):
    p, _, ds = quick[case]
    z = ds.displacement.sel(node=node_number("bottom", "near", 7), component="z")
    y = ds.displacement.sel(node=node_number("top", "near", 7), component="y")
    assert _rms(z) == pytest.approx(p["excitation.rms_vertical_m"], rel=1e-9)
    assert _rms(y) / _rms(z) == pytest.approx(p["excitation.lateral_ratio"], rel=1e-9)
    assert _rms(y) / _rms(z) >= 0.3  # SPEC §2
    # vertical dominant forcing with a real lateral share
    assert 0.1 < float(ds.force_std_lateral / ds.force_std_vertical) < 1.0


def test_dataset_layout_and_writer(quick, tmp_path):
    p, _, ds = quick["undamaged"]
    n = int(round(p["video.duration_s"] * p["video.fps"]))
    assert ds.displacement.dims == ("time", "node", "component")
    assert ds.displacement.shape == (n, 56, 3)
    assert ds.rotation_angle.shape == (n, 56, 3)
    np.testing.assert_allclose(ds.time.values, np.arange(n) / p["video.fps"])
    assert list(ds.node.values) == list(range(1, 57))
    f = ds.modal_frequency.values
    assert f.max() < p["excitation.max_mode_hz"] and np.all(np.diff(f) >= 0)
    assert len(f) > 60 and f[0] > 5.0        # all modes below 150 Hz of this truss
    zeta = ds.modal_damping.values
    assert zeta.min() >= p["excitation.damping_min"] and zeta.max() <= p["excitation.damping_max"]
    # supports: s = 0 bottom nodes are pinned, s = 14 ones are rollers in x
    for plane in ("near", "far"):
        assert np.all(ds.displacement.sel(node=node_number("bottom", plane, 0)) == 0)
        d14 = ds.displacement.sel(node=node_number("bottom", plane, 14))
        assert np.all(d14.sel(component=["y", "z"]) == 0) and _rms(d14.sel(component="x")) > 0
    # zero mean, no drift: the record mean is a small part of its RMS
    z = ds.displacement.sel(node=8, component="z")
    assert abs(float(z.mean())) < 0.3 * _rms(z)
    path = cv.write_dataset(ds, tmp_path / "truth.nc", settings=p.to_dict())
    back = cv.open_dataset(path)
    np.testing.assert_array_equal(back.displacement.values, ds.displacement.values)


def test_same_seed_identical_other_seed_different(quick, monkeypatch):
    p, cm, ds = quick["undamaged"]
    again = ambient_response(cm, p, n_frames=240)
    np.testing.assert_array_equal(again.displacement.values, ds.displacement.values)
    np.testing.assert_array_equal(again.rotation_angle.values, ds.rotation_angle.values)
    other = ambient_response(cm, p, n_frames=240, seed=p.seed + 1)
    assert not np.allclose(other.displacement.values, ds.displacement.values)
    assert not np.array_equal(other.modal_damping.values, ds.modal_damping.values)
    # the block length used to bound memory does not change the record
    monkeypatch.setattr(resp, "_CHUNK", 777)
    blocks = ambient_response(cm, p, n_frames=240)
    np.testing.assert_allclose(blocks.displacement.values, ds.displacement.values,
                               rtol=0, atol=1e-12 * float(np.abs(ds.displacement).max()))


def test_lateral_ratio_limits(quick):
    p, cm, _ = quick["undamaged"]
    ds = ambient_response(cm, p.replace(**{"excitation.lateral_ratio": 0.0}), n_frames=240)
    assert float(ds.force_std_lateral) == 0.0
    with pytest.raises(ValueError, match="lateral_ratio"):
        # below what the vertical forces alone produce through the torsion modes
        ambient_response(cm, p.replace(**{"excitation.lateral_ratio": 0.01}), n_frames=240)


# --- spectrum against the FE ------------------------------------------------------------

@pytest.fixture(scope="module")
def long_records():
    """Four-minute truths of the undamaged and damage01 cases, same force seed."""
    out = {}
    for case in ("undamaged", "damage01"):
        p = load_params(case, "quick")
        cm = case_model(p)
        modes = cm.modes(40)
        fv = modes.frequency.values[modes.vertical_order.values > 0][:2]
        ds = ambient_response(cm, p, duration_s=240.0, seed=12345)
        out[case] = (fv, ds)
    return out


def _quarter_span_vertical(ds):
    """Mean z of the near and far bottom nodes at s = 4: both planes together cancel
    the torsion modes; at the quarter point the 2nd (antisymmetric) vertical mode,
    which has a node at mid-span, is large."""
    d = ds.displacement.sel(component="z")
    return 0.5 * (d.sel(node=node_number("bottom", "near", 4))
                  + d.sel(node=node_number("bottom", "far", 4))).values


def _peak(f, P, f0, rel=0.2):
    band = (f > (1 - rel) * f0) & (f < (1 + rel) * f0)
    return int(np.flatnonzero(band)[np.argmax(P[band])])


@pytest.mark.slow
def test_spectrum_peaks_at_fe_vertical_frequencies(long_records):
    fv, ds = long_records["undamaged"]
    assert fv[0] == pytest.approx(8.27, abs=0.05) and fv[1] == pytest.approx(27.23, abs=0.05)
    z = _quarter_span_vertical(ds)
    for f0, nperseg in zip(fv, (1200, 480)):      # bins 0.1 Hz and 0.25 Hz (mode widths)
        f, P = sg.welch(z, fs=FPS, nperseg=nperseg)
        k = _peak(f, P, f0)
        assert abs(f[k] - f0) <= f[1], (f[k], f0)
    f, P = sg.welch(z, fs=FPS, nperseg=1200)
    assert abs(f[np.argmax(P)] - fv[0]) <= f[1]   # the first vertical mode dominates
    # and the 2nd vertical mode is a clear local peak above the floor between the two
    gap = (f > 15) & (f < 22)
    assert P[_peak(f, P, fv[1])] > 5 * np.median(P[gap])


@pytest.mark.slow
def test_damage_moves_first_peak_with_fe(long_records):
    """damage01 (member 3, E × 0.473) lowers the first vertical mode by ~0.12 Hz, about
    half its half-power width: located by a parabola through the log-PSD peak, each
    case's peak is nearer its own FE frequency than the other case's."""
    (fu, du), (fd, dd) = long_records["undamaged"], long_records["damage01"]
    shift = fu[0] - fd[0]
    assert 0.08 < shift < 0.2
    est = []
    for ds, f0 in ((du, fu[0]), (dd, fd[0])):
        f, P = sg.welch(_quarter_span_vertical(ds), fs=FPS, nperseg=1200)
        k = _peak(f, P, f0)
        y0, y1, y2 = np.log(P[k - 1:k + 2])
        fk = f[k] + 0.5 * f[1] * (y0 - y2) / (y0 - 2 * y1 + y2)
        assert abs(fk - f0) < shift / 2, (fk, f0)
        est.append(fk)
    assert est[0] - est[1] == pytest.approx(shift, abs=shift / 2), est


# --- member shapes ----------------------------------------------------------------------

def _members(rng, n=5):
    xi = rng.normal(size=(n, 3))
    xj = xi + rng.normal(size=(n, 3)) * 0.4
    return xi, xj


def test_member_deflection_rigid_motion_is_exact():
    rng = np.random.default_rng(1)
    xi, xj = _members(rng)
    c, om = rng.normal(size=(5, 3)) * 1e-3, rng.normal(size=(5, 3)) * 1e-3
    s = np.linspace(0, 1, 7)
    pts, tor = member_deflection(xi, xj, c, om, c + np.cross(om, xj - xi), om, s)
    x0 = xi[:, None] + s[None, :, None] * (xj - xi)[:, None]
    rigid = x0 + c[:, None] + np.cross(om[:, None], x0 - xi[:, None])
    np.testing.assert_allclose(pts, rigid, rtol=0, atol=1e-15)
    e = (xj - xi) / np.linalg.norm(xj - xi, axis=1)[:, None]
    np.testing.assert_allclose(tor, np.repeat(np.sum(om * e, 1)[:, None], 7, 1), atol=1e-18)
    assert pts.shape == (5, 7, 3) and tor.shape == (5, 7)


def test_member_deflection_end_rotations_midpoint():
    """Only end rotations about an axis ⊥ the member: w(L/2) = L (θ_i − θ_j) / 8."""
    L, ti, tj = 0.4, 2e-3, -5e-4
    xi, xj = np.zeros((1, 3)), np.array([[L, 0.0, 0.0]])
    z = np.zeros((1, 3))
    ri, rj = np.array([[0, 0, ti]]), np.array([[0, 0, tj]])   # about z: bending in x–y
    pts, tor = member_deflection(xi, xj, z, ri, z, rj, [0.0, 0.5, 1.0])
    assert pts[0, 1, 1] == pytest.approx(L * (ti - tj) / 8, rel=1e-12)
    np.testing.assert_allclose(pts[0, [0, 2]], [[0, 0, 0], [L, 0, 0]], atol=1e-18)
    assert np.all(tor == 0)


def test_member_deflection_matches_cantilever_elastica():
    """One element with the FE's tip displacement and rotation for a tip load P:
    the shape is the exact w(x) = P x² (3L − x) / (6 E I), in any direction."""
    rng = np.random.default_rng(4)
    xi, xj = _members(rng, 1)
    d = xj[0] - xi[0]
    L, e = np.linalg.norm(d), d / np.linalg.norm(d)
    n = np.cross(e, rng.normal(size=3))
    n /= np.linalg.norm(n)                                         # load direction ⊥ e
    PEI = 1e-3                                                     # P / (E I) [1/m²]
    u_tip = PEI * L**3 / 3 * n
    r_tip = PEI * L**2 / 2 * np.cross(e, n)          # slope θ × e = P L² / (2EI) n
    s = np.linspace(0, 1, 11)
    z = np.zeros((1, 3))
    pts, _ = member_deflection(xi, xj, z, z, u_tip[None], r_tip[None], s)
    x = s * L
    exact = xi[0] + np.outer(x, e) + np.outer(PEI * x**2 * (3 * L - x) / 6, n)
    np.testing.assert_allclose(pts[0], exact, rtol=0, atol=1e-15)


def test_member_deflection_axial_and_torsion_linear():
    xi, xj = np.zeros((1, 3)), np.array([[0.0, 0.0, 0.4]])   # a vertical
    ui, uj = np.array([[0, 0, 1e-4]]), np.array([[0, 0, 3e-4]])
    ri, rj = np.array([[0, 0, 1e-3]]), np.array([[0, 0, -1e-3]])
    pts, tor = member_deflection(xi, xj, ui, ri, uj, rj, [0, 0.25, 1])
    np.testing.assert_allclose(pts[0, :, 2], [1e-4, 0.1 + 1.5e-4, 0.4 + 3e-4], rtol=1e-12)
    np.testing.assert_allclose(pts[0, :, :2], 0, atol=1e-18)
    np.testing.assert_allclose(tor[0], [1e-3, 5e-4, -1e-3], rtol=1e-12)
