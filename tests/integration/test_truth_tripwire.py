"""The measurement stages never read the truth: stages 01–06b of a paper-world and a
field-world quick case run with every truth file made unreadable at every level a
reader could reach it (Python's ``open`` through an audit hook, and ``h5py.File``,
below which netCDF readers open HDF5 without Python's ``open``).

The truth files stay in place, so a stage that would read the truth "if it is there"
is caught too; the tripwire is shown to fire by breaking one stage on purpose.
"""
import re
import sys

import h5py
import numpy as np
import pytest

from trussnb.io.case import EVALUATION_ONLY, FILES, case_file
from trussnb.io.params import load_params
from trussnb.stages.table import STAGES, is_reference, open_input, stage
from trussnb.synth.pbgm import ensure_case

pytestmark = pytest.mark.slow   # stages 01-06b of a paper and a field quick case

_TRUTH = re.compile(r"(^|[\\/])(%s)$" % "|".join(re.escape(FILES[k]) for k in EVALUATION_ONLY))
_ARMED = {"on": False}
_REAL_H5_INIT = h5py.File.__init__


class TruthRead(PermissionError):
    """A measurement stage opened a truth file."""


def _audit(event, args):
    if _ARMED["on"] and event == "open" and args and isinstance(args[0], (str, bytes)):
        name = args[0].decode() if isinstance(args[0], bytes) else args[0]
        if _TRUTH.search(name):
            raise TruthRead(f"a measurement stage opened {name}")


sys.addaudithook(_audit)   # permanent for the process, but inert unless armed


def _h5_init(self, name, *args, **kwargs):
    if _ARMED["on"] and isinstance(name, (str, bytes)) and _TRUTH.search(
            name.decode() if isinstance(name, bytes) else name):
        raise TruthRead(f"a measurement stage opened {name} (h5py)")
    return _REAL_H5_INIT(self, name, *args, **kwargs)


@pytest.fixture
def tripwire(monkeypatch):
    """Every read of a truth file raises :class:`TruthRead` while the fixture lives."""
    monkeypatch.setattr(h5py.File, "__init__", _h5_init)
    _ARMED["on"] = True
    try:
        yield
    finally:
        _ARMED["on"] = False


def _short(case, world):
    # a short quick case: every stage runs, the bootstrap and localisation small
    return load_params(case, "quick", world=world).replace(**{
        "video.duration_s": 1.5, "modal.bootstrap": 10, "localisation.n_refine": 1})


def _measure(params, folder):
    """Run every measurement row of the stage table on the case, as the batch would."""
    done = []
    for row in STAGES:
        if row.layer != "measure" or not row.runs_on(is_reference(params.case)):
            continue
        row.load()(params, folder)
        done.append(row.name)
    return done


@pytest.fixture(scope="module", params=["paper", "field"])
def cases(request, tmp_path_factory):
    """Stage 00 of the undamaged case and of damage05 (truths written, nothing else)."""
    world = request.param
    root = tmp_path_factory.mktemp(f"tripwire-{world}")
    out = {}
    for case in ("undamaged", "damage05"):
        p = _short(case, world)
        folder = root / case
        ensure_case(p, folder, jobs=1, progress=False)
        out[case] = (p, folder)
    return world, root, out


def test_stages_01_to_06b_never_read_the_truth(cases, tripwire, monkeypatch):
    world, root, out = cases
    for case, (p, folder) in out.items():
        assert all(case_file(folder, k).exists() for k in ("truth", "truth_camera")), case
    # a damaged case reads its reference case's folder beside its own
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(root))
    p_u, f_u = out["undamaged"]
    ran_u = _measure(p_u, f_u)
    p_d, f_d = out["damage05"]
    ran_d = _measure(p_d, f_d)
    assert "twin" in ran_u and "geometry_optimisation" in ran_u
    assert "damage" in ran_d and "modal_id" in ran_d
    damage = open_input(f_d, "damage")
    assert np.isfinite(damage.data_vars[next(iter(damage.data_vars))].values).any()
    # the tripwire is armed: the stage table's evaluation rows, which do read the truth,
    # are refused
    evaluation = [r for r in STAGES if r.layer == "evaluate" and r.runs_on(True)]
    with pytest.raises(TruthRead):
        evaluation[0].load()(p_u, f_u)


def test_the_tripwire_fires_when_a_stage_reads_the_truth(cases, tripwire, monkeypatch):
    """Broken on purpose: stage 05 made to peek at the truth (through xarray/h5netcdf,
    then through a plain JSON read of the true camera) is caught."""
    world, root, out = cases
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(root))
    p, folder = out["undamaged"]
    import trussnb.stages.identify as identify

    real = identify.identify_case

    def peeking(params, folder=None, **kw):
        open_input(folder, "truth").load()
        return real(params, folder, **kw)

    monkeypatch.setattr(identify, "identify_case", peeking)
    with pytest.raises(TruthRead, match="truth.nc"):
        stage("modal_id").load()(p, folder)
    with pytest.raises(TruthRead, match="truth_camera.json"):
        case_file(folder, "truth_camera").read_text()


def test_table4s_exact_column_is_the_truths_own_model(cases, monkeypatch):
    """Table 4's "FE exact" is the model the truth was made from, stored by stage 00: the
    OpenSeesPy model's eigen solve in the field world (not trussnb's FE model, which
    stays beside it as "nominal FE"), trussnb's as-built FE model in the paper world.
    Runs on the cases the tripwire test measured (after it, on the same folders)."""
    from trussnb.evaluate.truth import write_table4
    from trussnb.synth.opensees_truth import (FieldModelOptions, build_field_model,
                                              field_modes)
    from trussnb.synth.world import case_model

    world, root, out = cases
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(root))
    p, folder = out["damage05"]
    if not case_file(folder, "modal_id").exists():
        stage("modal_id").load()(p, folder)
    t4 = write_table4(p, folder)
    built = case_model(p)
    own = built.modes(20)
    own_v = own.frequency.values[own.vertical_order.values > 0][:3]
    np.testing.assert_allclose(t4.nominal_fe_frequency.values, own_v, rtol=1e-12)
    if world == "paper":
        np.testing.assert_allclose(t4.fe_frequency.values, own_v, rtol=1e-12)
        return
    # an eigen solve of the OpenSeesPy model, made here independently of stage 00's file
    m = field_modes(build_field_model(built.model.truss, e_factors=built.e_factors,
                                      options=FieldModelOptions(
                                          youngs_modulus=built.E, shear_modulus=built.G,
                                          density=built.density)), 20)
    truth_v = m.frequency.values[m.vertical_order.values > 0][:3]
    np.testing.assert_allclose(t4.fe_frequency.values, truth_v, rtol=1e-9)
    # and it is not the pipeline's model: V3 differs by several per cent
    assert abs(t4.fe_frequency.values[2] / own_v[2] - 1) > 0.03
    assert "OpenSeesPy" in t4.attrs["exact_model"]
