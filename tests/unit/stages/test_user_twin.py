"""The twin of a user's structure (issue 17, item 1): Eq. 13 on a structure.yaml that is
not the SPEC truss, and a later visit against its baseline.

The structure is a small space-frame girder (8 bays, two planes, tube members). Its
"identified" modes are its own FE modes at known factors on E, G and ρ — Eq. 13's
search must give back their ratios (only E/ρ and G/E are identifiable, the paper's
§4) — and a later visit's are those of the same girder with one member's E halved,
whose frequency changes a direct eigen solve gives independently.
"""
import numpy as np
import pytest
import xarray as xr

from trussnb.io.case import case_file
from trussnb.io.params import load_params
from trussnb.model.fe import modal_analysis
from trussnb.model.structure_file import read_structure

N_BAY, L, W, H = 8, 0.5, 0.4, 0.4


def _girder_yaml() -> str:
    nodes, k = {}, 0
    for plane, y in (("near", 0.0), ("far", W)):
        for chord, z in (("bottom", 0.0), ("top", H)):
            for s in range(N_BAY + 1):
                k += 1
                nodes[(plane, chord, s)] = (k, (s * L, y, z))
    n = {key: v[0] for key, v in nodes.items()}
    members = []
    for plane in ("near", "far"):
        for s in range(N_BAY):
            members += [(n[(plane, "bottom", s)], n[(plane, "bottom", s + 1)]),
                        (n[(plane, "top", s)], n[(plane, "top", s + 1)]),
                        (n[(plane, "bottom", s)], n[(plane, "top", s + 1)])]
        members += [(n[(plane, "bottom", s)], n[(plane, "top", s)]) for s in range(N_BAY + 1)]
    for chord in ("bottom", "top"):
        members += [(n[("near", chord, s)], n[("far", chord, s)]) for s in range(N_BAY + 1)]
    members += [(n[("near", "bottom", s)], n[("far", "bottom", s + 1)]) for s in range(N_BAY)]
    sup = {n[("near", "bottom", 0)]: "[ux, uy, uz]", n[("far", "bottom", 0)]: "[ux, uy, uz]",
           n[("near", "bottom", N_BAY)]: "[uy, uz]", n[("far", "bottom", N_BAY)]: "[uy, uz]"}
    lines = ["units: SI", "axes: {longitudinal: x, lateral: y, vertical: z}",
             f"depth_levels: [0.0, {W}]", "material: {E: 2.0e11, G: 7.7e10, density: 7850.0}",
             "section: {outer_diameter: 0.02, inner_diameter: 0.016}", "nodes:"]
    lines += [f"  {k}: [{x}, {y}, {z}]" for k, (x, y, z) in sorted(nodes.values())]
    lines += ["members:"] + [f"  - [{i}, {j}]" for i, j in members]
    lines += ["supports:"] + [f"  {k}: {v}" for k, v in sup.items()]
    return "\n".join(lines) + "\n"


def _sensor_nodes():
    # the bottom chords' inner stations, both planes
    near = [1 + s for s in range(1, N_BAY)]
    far = [2 * (N_BAY + 1) + 1 + s for s in range(1, N_BAY)]
    return np.array(near + far)


def _case(outputs, name, baseline=""):
    d = outputs / "user" / "cases" / name
    d.mkdir(parents=True)
    d.joinpath("case.yaml").write_text(f'case:\n  name: "{name}"\n  baseline: "{baseline}"\n'
                                       f"world:\n  name: user\n")
    return load_params(name, "quick")


def _modal_id(folder, st, nodes, fe_modes, *, E, G, rho, e_factors=None, scramble=0):
    """A stage-05-like modal_id: the FE modes ``fe_modes`` (1-based) at (E, G, ρ) as
    found modes, paired with the nominal FE modes as stage 05 pairs them."""
    m = modal_analysis(st.fe_model(), n_modes=40, E=E, G=G, density=rho, e_factors=e_factors)
    z = m.shape.sel(dof="uz").values[np.asarray(fe_modes) - 1][:, nodes - 1]
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    f = m.frequency.values[np.asarray(fe_modes) - 1]
    nom = modal_analysis(st.fe_model(), n_modes=40, E=st.E, G=st.G, density=st.density)
    zn = nom.shape.sel(dof="uz").values[:, nodes - 1]
    macs = (z @ zn.T) ** 2 / np.outer((z**2).sum(1), (zn**2).sum(1))
    k = len(f)
    pts = [f"M{j + 1}" for j in range(len(nodes))]
    ds = xr.Dataset(
        {"frequency_efdd": (("record", "mode"), f[None]),
         "frequency_fdd": (("record", "mode"), f[None]),
         "mac_prior": (("record", "mode"), macs.max(1)[None]),
         "fe_mode": (("record", "mode"), (macs.argmax(1) + 1)[None]),
         "shape": (("record", "mode", "point"), z[None])},
        coords={"record": ["whole"], "mode": np.arange(1, k + 1), "point": pts})
    folder.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(case_file(folder, "modal_id"))
    disp = xr.Dataset({"displacement": (("conversion", "time", "point", "component"),
                                        np.zeros((1, 2, len(nodes), 3)))},
                      coords={"conversion": ["OPTME_INV"], "time": [0.0, 0.1], "point": pts,
                              "node": ("point", nodes), "component": ["x", "y", "z"]})
    disp.to_netcdf(case_file(folder, "displacement"))
    return f


@pytest.fixture()
def outputs(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path / "outputs"))
    return tmp_path / "outputs"


def _uz_modes(st, nodes, n=4):
    """The structure's first n FE modes with most of their motion in uz at the sensors."""
    m = modal_analysis(st.fe_model(), n_modes=40, E=st.E, G=st.G, density=st.density)
    sh = m.shape.values[:, nodes - 1, :3]
    share = (sh[..., 2] ** 2).sum(1) / (sh**2).sum((1, 2))
    return list(np.flatnonzero(share > 0.5)[:n] + 1)


def _girder_case(outputs, name, baseline=""):
    """A user case of the girder: (params, folder, structure, sensor nodes, its vertical
    FE modes)."""
    from trussnb.io.paths import case_dir

    p = _case(outputs, name, baseline=baseline)
    folder = case_dir(name, "quick", "user")
    folder.mkdir(parents=True)
    (folder / "structure.yaml").write_text(_girder_yaml())
    st = read_structure(folder / "structure.yaml")
    nodes = _sensor_nodes()
    return p, folder, st, nodes, _uz_modes(st, nodes)


def test_eq13_on_a_user_structure_gives_back_the_factor_ratios(outputs):
    from trussnb.stages.tune import tune_user_twin

    p, folder, st, nodes, modes = _girder_case(outputs, "girder")
    assert len(modes) >= 3
    a, b, c = 1.05, 1.0, 1.10                      # E, ρ, G factors of the "real" girder
    _modal_id(folder, st, nodes, modes, E=a * st.E, G=c * st.G, rho=b * st.density)
    tw = tune_user_twin(p)
    assert list(tw.fe_mode.values) == modes
    # only the ratios are identifiable; the grid step is 1e-3
    assert abs(tw.attrs["E_over_rho_factor"] - a / b) < 2e-3
    if np.ptp(tw.J_min_per_G.values) > 1e-6:      # G matters for these modes
        assert abs(tw.attrs["G_over_E_factor"] - c / a) < 1e-2
    np.testing.assert_allclose(tw.tuned_frequency.values, tw.experiment_frequency.values,
                               rtol=2e-3)
    assert tw.tuned_mac.min() > 0.999
    # the untuned twin was off by the factors' √(a/b) ≈ 2.5 %
    assert np.all(np.abs(tw.initial_frequency / tw.experiment_frequency - 1) > 0.015)
    assert case_file(folder, "twin").exists()


def test_a_later_visit_reuses_the_baseline_twin_and_shows_the_shift(outputs):
    from trussnb.io.paths import case_dir
    from trussnb.stages.tune import tune_user_twin

    p0, base, st, nodes, modes = _girder_case(outputs, "visit0")
    f0 = _modal_id(base, st, nodes, modes, E=st.E, G=st.G, rho=st.density)
    p1 = _case(outputs, "visit1", baseline="visit0")
    with pytest.raises(FileNotFoundError, match="run the batch on the baseline case 'visit0'"):
        tune_user_twin(p1)
    tw0 = tune_user_twin(p0)
    visit = case_dir("visit1", "quick", "user")
    damage = np.ones(len(st.connectivity))
    damage[0] = 0.5                                 # the first member (a bottom chord) at half E
    # this visit's modes in a different order (a found-mode list is by frequency)
    f1 = _modal_id(visit, st, nodes, modes[::-1], E=st.E, G=st.G, rho=st.density,
                   e_factors=damage)
    tw1 = tune_user_twin(p1)
    np.testing.assert_allclose(tw1.baseline_frequency.values, f0)
    np.testing.assert_allclose(tw1.frequency_change.values, 100 * (f1[::-1] / f0 - 1),
                               atol=1e-9)
    assert np.all(tw1.frequency_change.values < 0)    # a stiffness loss lowers every one
    assert tw1.attrs["baseline"] == "visit0"
    np.testing.assert_allclose(tw1.tuned_frequency, tw0.tuned_frequency)
    assert tw1.mac_baseline.min() > 0.95
