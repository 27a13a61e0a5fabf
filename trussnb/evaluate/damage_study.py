"""How sure, is it damage, and where — over many seeds of truth records (evaluation).

Rendering hundreds of videos is out of reach on two cores, so the seeds here are
**truth records**: the vertical displacement at the 16 sensors by modal superposition
of the truth model's own modes — the paper world's as-built FE model (its PBGM), or the
field world's OpenSeesPy model (never the twin that localises: no inverse crime) — under
white modal forces, at the video's rate. Optionally the camera's own measured error is
added as a **noise model** (white, of a given std per sensor): a simulation of the
camera, not a rendered video, and labelled so.

Each record goes through the pipeline's estimator (stage 05's bands and nominal FE prior,
EFDD) with its parametric bootstrap (:mod:`trussnb.method.uncertainty`); the undamaged
record's modes tune the twin (Eq. 13); each damaged case's modes are tested against an
undamaged record's (:mod:`trussnb.method.detection`) and localised on that twin
(:mod:`trussnb.method.localisation`).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from trussnb.io.params import CASES, load_params, schema_defaults
from trussnb.method.cross_frames import cross_frame_factors, tune_after_eq13
from trussnb.method.detection import ModeSet, detect_change
from trussnb.method.localisation import (MIN_SHAPE_GAP, change_errors, damage_model,
                                         exact_changes, localise, localise_change, objective)
from trussnb.method.modal_basics import aligned
from trussnb.method.modal_id import identify_modes
from trussnb.method.twin import exhaustive_search, sweep_shear_ratio
from trussnb.method.uncertainty import bootstrap_modes, other_modes
from trussnb.model.fe import FEModel
from trussnb.model.prior import fe_prior, tested_modes
from trussnb.model.structure import DENSITY, SHEAR_MODULUS, YOUNGS_MODULUS, build_truss
from trussnb.synth.oma_records import ModalCase, modal_record

__all__ = ["TruthModes", "truth_modes", "truth_record", "identify_record", "tuned_twin",
           "damaged_cases", "assess", "exact_mode_set", "exact_others",
           "LocalisationLimit", "localisation_limit", "STEEL_E_PER_DEGC"]

#: Steel's Young's modulus changes by about −0.03 % per °C.
STEEL_E_PER_DEGC = -3e-4


@dataclass(frozen=True)
class TruthModes:
    """A truth model's modes at the sensors (vertical), for records and for scoring.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency, damping : ndarray, shape (n,)
        All modes below the cut-off [Hz], [1].
    shapes : ndarray, shape (n, 16)
        Their vertical (uz) shapes at the sensors [1].
    force_std : ndarray, shape (n,)
        Modal force std (participation in a vertical and a lateral deck load) [1].
    vertical : ndarray of int, shape (3,)
        Indices of the first three vertical bending modes.
    """

    frequency: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    force_std: np.ndarray
    vertical: np.ndarray

    @property
    def exact(self) -> np.ndarray:
        """The first three vertical modes' exact frequencies [Hz]."""
        return self.frequency[self.vertical]


def _participation(shape_nodes: np.ndarray) -> np.ndarray:
    """Modal force std of each mode under independent vertical and (0.4×) lateral white
    loads at every joint: √(Σ φ_z² + 0.16 Σ φ_y²)."""
    return np.sqrt(np.sum(shape_nodes[:, :, 2] ** 2, axis=1)
                   + 0.16 * np.sum(shape_nodes[:, :, 1] ** 2, axis=1))


def truth_modes(world: str, case: str, *, max_hz: float = 60.0,
                e_factors=None) -> TruthModes:
    """The truth model's modes of ``case`` in ``world`` ("paper": the PBGM's as-built FE;
    "field": the OpenSeesPy model, Rayleigh damping 2 % at 8 Hz and 1 % at 50 Hz);
    ``e_factors`` (one per member) replaces the case's damage by another.

    Parameters
    ----------
    world : {"paper", "field"}
        The truth model.
    case : str
        The case (its damage and, in the paper world, its seed for the damping).
    max_hz : float, optional
        Modes at or above this frequency [Hz] are dropped (of the first 40).
    e_factors : array_like, optional
        Young's modulus factor [1] of each member, in place of the case's damage.

    Returns
    -------
    TruthModes
        The modes below ``max_hz`` at the 16 sensors, with their damping and modal
        force std.
    """
    p = load_params(case, "full", world=world)
    sensors = build_truss().sensor_nodes
    f = (FEModel.from_truss(build_truss()).damage_factors(p["damage.member"],
                                                         p["damage.reduction"])
         if e_factors is None else np.asarray(e_factors, float))
    if world == "field":
        from trussnb.synth.opensees_truth import (FieldModelOptions, build_field_model,
                                                  field_modes, rayleigh_coefficients)

        m = field_modes(build_field_model(e_factors=f), 40)
        opt = FieldModelOptions()
        a, b = rayleigh_coefficients(*opt.damping_ratios, *opt.damping_anchor_hz)
        w = 2 * np.pi * m.frequency.values
        zeta = a / (2 * w) + b * w / 2
    else:
        from trussnb.synth.world import case_model

        m = replace(case_model(p), e_factors=f).modes(40)
        rng = np.random.default_rng(int(p["case.seed"]))
        zeta = rng.uniform(p["excitation.damping_min"], p["excitation.damping_max"],
                           m.sizes["mode"])
    keep = m.frequency.values < max_hz
    vert = np.flatnonzero(m.vertical_order.values[keep] > 0)[:3]
    sh = m.shape.values[keep]
    return TruthModes(m.frequency.values[keep], np.asarray(zeta)[keep],
                      m.shape.sel(node=sensors, dof="uz").values[keep],
                      _participation(sh), vert)


def _pipeline(key: str, value=None):
    """``value``, or if None the schema's default of ``key``: what the pipeline runs with."""
    return schema_defaults()[key] if value is None else value


def truth_record(modes: TruthModes, duration_s: float, seed: int, *, fs: float | None = None,
                 temperature_c: float = 0.0, noise_std_m: float = 0.0,
                 rms_m: float | None = None) -> np.ndarray:
    """A record (time, 16) [m] of the modes: white modal forces, exact integration at 8
    steps a sample, stationary; frequencies scaled by √(1 + E change) for a temperature
    change [°C]; the midspan-ish RMS ``rms_m``; plus the camera noise model's white
    noise of std ``noise_std_m`` [m] per sensor.

    Parameters
    ----------
    modes : TruthModes
        The truth model's modes.
    duration_s : float
        Record length [s].
    seed : int
        Seed of the forces (and, + 7 777 777, of the noise).
    fs : float, optional
        Sampling rate [Hz] (default the schema's ``video.fps``).
    temperature_c : float, optional
        Temperature change [°C] (:data:`STEEL_E_PER_DEGC`).
    noise_std_m : float, optional
        White noise std added per sensor [m] (0: none).
    rms_m : float, optional
        RMS of the record over every sensor and sample before the noise [m]
        (default the schema's ``excitation.rms_vertical_m``).

    Returns
    -------
    ndarray, shape (round(duration_s fs), 16)
        The record [m].
    """
    fs, rms_m = _pipeline("video.fps", fs), _pipeline("excitation.rms_vertical_m", rms_m)
    scale = np.sqrt(1.0 + STEEL_E_PER_DEGC * temperature_c)
    burn = int(np.ceil(8.0 / (modes.damping.min() * 2 * np.pi * modes.frequency.min()) * fs))
    case = ModalCase(modes.frequency * scale, modes.damping, modes.shapes, modes.force_std,
                     0.0)
    y = modal_record(case, fs, int(round(duration_s * fs)), seed=seed, burn_in=burn)
    y *= rms_m / np.sqrt(np.mean(y ** 2))
    if noise_std_m:
        y = y + noise_std_m * np.random.default_rng(seed + 7_777_777).standard_normal(y.shape)
    return y


def identify_record(y: np.ndarray, *, fs: float | None = None, nperseg: int | None = None,
                    n_boot: int | None = None, seed: int = 0, return_others: bool = False):
    """Stage 05's estimator (bands and shapes of the nominal FE prior, robust EFDD) and its
    bootstrap: (ModeSet, the ModeUncertainty list), and with ``return_others`` the other
    modes the record shows as stage 05 stores them (frequencies, unit shapes).

    Parameters
    ----------
    y : ndarray, shape (time, 16)
        The record [m].
    fs : float, optional
        Sampling rate [Hz] (default the schema's ``video.fps``).
    nperseg : int, optional
        Welch segment length [samples] (default the schema's ``modal.nperseg``; at
        most the record's).
    n_boot : int, optional
        Bootstrap records (default the schema's ``modal.bootstrap``; the interval
        level is ``modal.ci_level``'s).
    seed : int, optional
        The bootstrap's seed.
    return_others : bool, optional
        Also return the other modes.

    Returns
    -------
    modes : ModeSet
        The EFDD frequencies [Hz], unit shapes and their bootstrap samples.
    uncertainty : list of ModeUncertainty
        Per mode, :func:`trussnb.method.uncertainty.bootstrap_modes`'s summary.
    others : tuple of ndarray
        Only with ``return_others``: (frequencies [Hz], unit shapes) of the other
        modes.
    """
    fs, nperseg = _pipeline("video.fps", fs), _pipeline("modal.nperseg", nperseg)
    n_boot = _pipeline("modal.bootstrap", n_boot)
    _, bands, refs = fe_prior(fs, components=("z",))

    def identify(rec):
        return identify_modes(rec, fs, bands, nperseg=nperseg, reference_shapes=refs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        modes = identify(y)
        oth = other_modes(y, fs, modes, nperseg=nperseg)
        unc, smp = bootstrap_modes(y, fs, modes, identify, n_boot=n_boot,
                                   level=_pipeline("modal.ci_level"), nperseg=nperseg,
                                   seed=seed, return_samples=True, others=oth)
    shapes = _unit_rows(np.array([np.real(e.shape) for e in modes]))
    out = ModeSet(np.array([e.frequency_efdd for e in modes]), shapes, smp["frequency"],
                  smp["shape"]), unc
    if not return_others:
        return out
    return (*out, (np.array([o.frequency_efdd for o in oth]),
                   _unit_rows(np.array([np.real(o.shape) for o in oth]).reshape(len(oth),
                                                                                 -1))))


def _unit_rows(a: np.ndarray) -> np.ndarray:
    """Each row at unit norm."""
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def tuned_twin(undamaged: ModeSet, others=None):
    """Eq. 13 on an undamaged record's modes, then (given the record's ``others``:
    frequencies and shapes of the other modes it shows) the cross frames' factor on V2's
    lateral–torsional neighbour (:mod:`trussnb.method.cross_frames`), as stage 06 tunes
    them: (the twin ready to localise on, the CrossFrameTuning or None).

    Parameters
    ----------
    undamaged : ModeSet
        The undamaged record's vertical modes.
    others : tuple of ndarray, optional
        (frequencies [Hz], unit shapes) of the record's other modes; without them
        (or with none) the cross frames keep their nominal stiffness.

    Returns
    -------
    twin : DamageModel
        :func:`trussnb.method.localisation.damage_model` with Eq. 13's first tie
        (E, G, ρ) and the cross frames' factor.
    tuning : CrossFrameTuning or None
        The cross frames' tuning, if it ran.
    """
    truss = build_truss()
    model = FEModel.from_truss(truss)
    sweep = sweep_shear_ratio(model, truss.sensor_nodes, E=YOUNGS_MODULUS, G=SHEAR_MODULUS,
                              density=DENSITY)
    res = exhaustive_search(sweep, undamaged.frequency, undamaged.shapes)
    a, b, c = res.ties[0]
    E, G, rho = a * YOUNGS_MODULUS, c * SHEAR_MODULUS, b * DENSITY
    e, t = None, None
    if others is not None and len(others[0]):
        t = tune_after_eq13(model, truss.sensor_nodes, res, undamaged.frequency,
                            undamaged.shapes, *others)
        e = cross_frame_factors(model, t.factor)
    return damage_model(model, truss.sensor_nodes, E=E, G=G, density=rho, e_factors=e), t


def exact_others(modes: TruthModes):
    """The truth's modes besides the three vertical ones (frequencies, unit sensor shapes):
    what an endless record shows.

    Parameters
    ----------
    modes : TruthModes
        The truth model's modes.

    Returns
    -------
    frequency : ndarray, shape (n - 3,)
        Their frequencies [Hz].
    shapes : ndarray, shape (n - 3, 16)
        Their vertical shapes at the sensors, unit norm.
    """
    oth = [j for j in range(len(modes.frequency)) if j not in set(modes.vertical)]
    return modes.frequency[oth], _unit_rows(modes.shapes[oth])


def damaged_cases() -> list[str]:
    """Table 1's ten damaged cases.

    Returns
    -------
    list of str
        Every case of :data:`trussnb.io.params.CASES` but ``undamaged``.
    """
    return [c for c in CASES if c != "undamaged"]


def assess(u: ModeSet, d: ModeSet, dm, *, alpha: float | None = None, allowance: float = 0.0,
           fs: float | None = None, use_shapes: bool = False,
           min_shape_gap: float = MIN_SHAPE_GAP):
    """Detection and localisation of one damaged record against one undamaged one, as
    stage 06b runs them (:func:`trussnb.stages.damage.assess_damage`); ``min_shape_gap``
    0 localises on every tracked mode's shape changes (the baseline of the rule).

    Parameters
    ----------
    u, d : ModeSet
        The undamaged and the damaged record's modes.
    dm : DamageModel
        The twin tuned on the undamaged record.
    alpha : float, optional
        The detection's significance level (default the schema's ``detection.alpha``).
    allowance : float, optional
        The frequency allowance [1] of :func:`trussnb.method.detection.detect_change`.
    fs : float, optional
        Sampling rate [Hz] (which modes are tested: :func:`trussnb.model.prior.tested_modes`;
        default the schema's ``video.fps``).
    use_shapes : bool, optional
        The detection also tests the shapes (the localisation always uses them).
    min_shape_gap : float, optional
        The localisation's rule (:data:`trussnb.method.localisation.MIN_SHAPE_GAP`).

    Returns
    -------
    test : ChangeTest
        The detection.
    localisation : Localisation
        The members ranked.
    """
    use = tested_modes(_pipeline("video.fps", fs))
    test = detect_change(u, d, alpha=_pipeline("detection.alpha", alpha), frequency_allowance=allowance, use=use,
                         use_shapes=use_shapes)   # localisation: always with the shapes
    return test, localise_change(dm, test, use, min_shape_gap=min_shape_gap,
                                 level=_pipeline("localisation.level"),
                                 n_refine=_pipeline("localisation.n_refine"))


def exact_mode_set(modes: TruthModes, like: ModeSet) -> ModeSet:
    """The truth's exact vertical modes as a ModeSet carrying the spread of a record's
    bootstrap ``like`` (its samples moved onto the exact values): the observations of an
    endless record, with the uncertainty of a record of ``like``'s length.

    Parameters
    ----------
    modes : TruthModes
        The truth model's modes.
    like : ModeSet
        A record's modes: their bootstrap spread, and the shapes' signs to align to.

    Returns
    -------
    ModeSet
        The exact frequencies [Hz] and unit shapes, with ``like``'s bootstrap
        deviations added to them as samples.
    """
    f = modes.exact
    sh = _unit_rows(modes.shapes[modes.vertical])
    sh = aligned(sh, like.shapes)
    return ModeSet(f, sh, like.frequency_boot - like.frequency + f,
                   like.shape_boot - like.shapes[None] + sh[None])


@dataclass(frozen=True)
class LocalisationLimit:
    """What the localisation can do with exact changes (:func:`localisation_limit`).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    rank : int
        The true member's group's rank (1: first; 0: not among the ranked).
    best : int
        The twin's first member (position into the members).
    objective_best, objective_true : float
        J of the twin's first member, and of the true member at its best reduction.
    n_obs : int
        Observations in J.
    truth_separation : float
        To first order, the least J between the truth model's changes with the true
        member's loss and those with the twin's first member's loss at the same
        reduction, any scaling (|v*|² (1 − cos²) of the whitened changes): below
        χ²₁(0.9) = 2.71 the data could not tell the two apart whatever the twin.
    cosine_truth : float
        The cosine of those two whitened change vectors in the truth model.
    twin_misfit : float
        J of the twin's own prediction of the true member at the true reduction against
        the exact changes: the model-form error in units of the measurement's.
    """

    rank: int
    best: int
    objective_best: float
    objective_true: float
    n_obs: int
    truth_separation: float
    cosine_truth: float
    twin_misfit: float

    @property
    def verdict(self) -> str:
        """"found", "indistinguishable" (the truth cannot tell the two members apart:
        collinear sensitivities) or "model-form" (the truth can, the twin cannot)."""
        if self.rank == 1:
            return "found"
        return "indistinguishable" if self.truth_separation < CHI2_1_90 else "model-form"


#: χ²₁ at 0.9: the least J that tells two candidates apart.
CHI2_1_90 = 2.7055


def localisation_limit(world: str, case: str, u: ModeSet, d_like: ModeSet, dm, *,
                       fs: float | None = None, damage=None,
                       min_shape_gap: float = MIN_SHAPE_GAP) -> LocalisationLimit:
    """Localise ``case`` from its exact changes (an endless record) with a record's
    uncertainty, and say why the true member is missed if it is.

    Parameters
    ----------
    world, case : str
        The truth model and the damaged case.
    u : ModeSet
        The undamaged case's exact modes (:func:`exact_mode_set`).
    d_like : ModeSet
        A record's modes whose bootstrap spread the damaged case's exact modes carry.
    dm : DamageModel
        The twin (tuned on ``u``).
    fs : float, optional
        Sampling rate [Hz] (which modes are tested; default the schema's ``video.fps``).
    damage : tuple, optional
        (captured member index 1..29, reduction) instead of the case's.
    min_shape_gap : float, optional
        The localisation's rule (:data:`trussnb.method.localisation.MIN_SHAPE_GAP`; 0:
        every tracked mode's shape changes).

    Returns
    -------
    LocalisationLimit
        The true member's rank, the objectives, the truth's separation of the two
        members and the twin's misfit.
    """
    fs = _pipeline("video.fps", fs)
    p = load_params(case, "full", world=world)
    truss = build_truss()
    idx, r_true = ((p["damage.member"], float(p["damage.reduction"])) if damage is None
                   else (int(damage[0]), float(damage[1])))
    true_m = truss.member_by_index(idx)
    e_true = FEModel.from_truss(truss).damage_factors(idx, r_true)
    d = exact_mode_set(truth_modes(world, case, e_factors=e_true), d_like)
    test, loc = assess(u, d, dm, fs=fs, min_shape_gap=min_shape_gap)
    use = tested_modes(fs)
    sd, sp = change_errors(test, use, dm=dm, min_shape_gap=min_shape_gap)
    rank = loc.rank_of(true_m)
    own = localise(dm, test.frequency_change, test.shape_change, sd, sp, members=[true_m],
                   min_shape_gap=min_shape_gap, level=_pipeline("localisation.level"),
                   n_refine=_pipeline("localisation.n_refine"))
    de, pe = exact_changes(dm, true_m, [r_true])
    misfit = float(objective(de[0], pe[0], test.frequency_change, test.shape_change, sd, sp))
    best = int(loc.members[0])

    def whitened(t):
        a = t.frequency_change / sd
        b = np.where(np.isfinite(sp), t.shape_change / np.where(np.isfinite(sp), sp, 1.0), 0.0)
        return np.concatenate([a, b.ravel()])
    v_true = whitened(test)
    if best == true_m or rank == 1:
        sep, cos = 0.0, 1.0
    else:
        e = np.ones(len(truss.members))
        e[best] = 1.0 - r_true
        v_b = whitened(detect_change(u, exact_mode_set(truth_modes(world, case, e_factors=e),
                                                       d_like),
                                         alpha=_pipeline("detection.alpha"), use=use,
                                         use_shapes=False))
        cos = float(v_true @ v_b / (np.linalg.norm(v_true) * np.linalg.norm(v_b)))
        sep = float(v_true @ v_true * (1.0 - cos ** 2))
    return LocalisationLimit(rank, best, float(loc.objective[0]), float(own.objective[0]),
                             int(loc.n_obs), sep, cos, misfit)
