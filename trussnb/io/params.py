"""Case parameters: ``params/defaults.yaml`` plus one file per case, validated.

Each file has shared sections (``structure``, ``camera`` …) and optional
profile sections ``quick`` and ``full`` that override them for that profile.
The merged order, later wins:

1. ``defaults.yaml`` shared sections
2. ``defaults.yaml`` → ``<profile>``
3. ``cases/<case>.yaml`` shared sections
4. ``cases/<case>.yaml`` → ``<profile>``

Every key is checked against :data:`SCHEMA` when its file is read: an
unknown key, a wrong type or an out-of-range value raises
:class:`ParamsError` naming the file, the key and what is allowed. After the
merge every schema key must have a value.

A file may also have a ``notebooks`` section (shared or inside a profile)
giving papermill parameters of single notebooks for the batch, e.g.::

    notebooks:
      03_tracking: {detector: HA}

merged in the same order (:attr:`Params.notebook_parameters`). The notebook
names are checked here; the parameter names against the notebooks
themselves by :func:`trussnb.run.batch.validate` (``papermill.inspect_notebook``).
"""
from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import yaml

from trussnb.io.method_params import (CAMERA_MODELS, CONVERSIONS, DETECTORS, DIC_SHAPES,
                                      METHOD_PARAMS, MODAL_METHODS)
from trussnb.io.paths import params_root
from trussnb.io.worlds import USER_WORLD, WORLDS as _WORLDS

__all__ = ["Spec", "SCHEMA", "PROFILES", "CASES", "ParamsError", "Params", "load_params",
           "case_names", "schema_defaults", "parse_settings", "check_notebook_parameters",
           "QUICK_CAVEAT", "profile_caveat", "profile_note", "USER_WORLD", "USER_CASE_NAME",
           "user_cases_dir", "user_case_file", "user_cases", "default_params", "METHOD_PARAMS"]

PROFILES = ("quick", "full")

#: The worlds: the paper's (SPEC), the synthetic field world and a user's own case
#: (:mod:`trussnb.io.worlds` says what each has); ``params/worlds/<world>.yaml`` holds
#: each one's settings over ``defaults.yaml``. A user case's files live with the user's
#: inputs (:func:`user_case_file`), not in ``params/cases``.
WORLDS = tuple(_WORLDS)
#: What a user case may be called: letters, digits, '_' and '-', not a profile's name.
USER_CASE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,63}$")

#: The paper's Table 1 cases, in order.
CASES = ("undamaged",) + tuple(f"damage{k:02d}" for k in range(1, 11))


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads ``1e-3`` and ``18.5e9`` as floats (YAML 1.2 style)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+][0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


class ParamsError(ValueError):
    """A parameter file is wrong; the message names the file, key and rule."""


@dataclass(frozen=True)
class Spec:
    """What one parameter may be.

    kind : "float", "int", "str" or "bool"
    low, high : inclusive bounds for numbers
    choices : allowed values for strings
    doc : one line, with the unit
    excluded : an inclusive range of numbers inside [low, high] not allowed (e.g. a
        count where 0 means "none" and a few are too few)
    """

    kind: str
    doc: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    excluded: tuple[float, float] | None = None

    def allowed(self) -> str:
        """What the key accepts, in words (for error messages).

        Returns
        -------
        str
            "one of …" for choices, else the kind with its range
            (e.g. ``"0 <= float value <= 1"``).
        """
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        rng = []
        low = self.low
        if self.excluded is not None:
            rng.append(f"{self.low} or")
            low = self.excluded[1] + 1
        if low is not None:
            rng.append(f"{low} <=")
        rng.append(f"{self.kind} value")
        if self.high is not None:
            rng.append(f"<= {self.high}")
        return " ".join(rng)

    def check(self, value: Any) -> str | None:
        """None if ``value`` is allowed, else a sentence why not.

        Parameters
        ----------
        value : object
            A value for the key (as read from YAML).

        Returns
        -------
        str or None
            Why the type, the choice or the range is wrong; None if allowed.
        """
        if self.kind == "float":
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        elif self.kind == "int":
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif self.kind == "str":
            ok = isinstance(value, str)
        elif self.kind == "bool":
            ok = isinstance(value, bool)
        else:  # pragma: no cover - schema error
            raise AssertionError(self.kind)
        if not ok:
            return f"has type {type(value).__name__}, expected {self.kind}"
        if self.choices is not None and value not in self.choices:
            return f"is {value!r}, not {self.allowed()}"
        if (self.low is not None and value < self.low
                or self.high is not None and value > self.high
                or self.excluded is not None
                and self.excluded[0] <= value <= self.excluded[1]):
            return f"is {value!r}, out of range ({self.allowed()})"
        return None


#: Every parameter trussnb reads, by dotted key.
SCHEMA: dict[str, Spec] = {
    # case identity and damage (Table 1)
    "case.name": Spec("str", "case name: one of Table 1's, or a user case's"),
    "case.baseline": Spec("str", "a user case's baseline case (its first, undamaged visit), "
                          "whose geometry optimum and twin this visit reuses; '': none"),
    "case.seed": Spec("int", "base seed of this case (the run's seed adds the world's and the "
                      "seed role's offsets: Params.seed)", 0, 2**31 - 1),
    # the world and the seed split: tune seeds for choices, report seeds for numbers
    "world.name": Spec("str", "world: 'paper' (the paper's PBGM, exact reference), "
                       "'field' (OpenSeesPy truth, a real site's camera, contact sensors) or "
                       "'user' (a user's own video, no truth)",
                       choices=WORLDS),
    "world.seed_offset": Spec("int", "added to every seed of this world (worlds never share a "
                              "realisation)", 0, 2**30),
    "seeds.role": Spec("str", "which seeds this run draws: 'report' (every reported number) or "
                       "'tune' (every choice made by looking at the truth)",
                       choices=("report", "tune")),
    "seeds.tune_offset": Spec("int", "tune seeds = case.seed + world offset + this "
                              "(+ 100 × replicate)", 0, 2**30),
    "seeds.report_offset": Spec("int", "report seeds = case.seed + world offset + this",
                                0, 2**30),
    "seeds.replicate": Spec("int", "further tune seeds: 100 × replicate is added (tune role "
                            "only)", 0, 99),
    "damage.member": Spec("int", "captured-region member index with reduced E (0: none)", 0, 29),
    "damage.reduction": Spec("float", "fractional reduction of E of that member", 0.0, 0.95),
    # structure (SPEC §1)
    "structure.as_built_longitudinal": Spec("float", "as-built / nominal bay length", 0.8, 1.2),
    "structure.as_built_lateral": Spec("float", "as-built / nominal bay width", 0.8, 1.2),
    "structure.as_built_vertical": Spec("float", "as-built / nominal bay height", 0.8, 1.2),
    "material.youngs_modulus": Spec("float", "E [Pa]", 1e9, 1e12),
    "material.shear_modulus": Spec("float", "G [Pa]", 1e9, 1e12),
    "material.density": Spec("float", "rho [kg/m^3]", 100.0, 50000.0),
    "fe.n_modes": Spec("int", "modes computed by the modal analysis", 3, 300),
    # ambient response (SPEC §2)
    "excitation.damping_min": Spec("float", "lowest modal damping ratio", 0.001, 0.2),
    "excitation.damping_max": Spec("float", "highest modal damping ratio", 0.001, 0.2),
    "excitation.band_hz": Spec("float", "upper edge of the force band [Hz] (paper world: below "
                               "the video's Nyquist; field world: above it, so aliasing "
                               "exists)", 1.0, 480.0),
    "truth.engine": Spec("str", "what computes the ground truth: 'modal' (modal superposition "
                         "of trussnb's own FE, the paper world) or 'opensees' (an independent, "
                         "richer OpenSeesPy model integrated by Newmark, the field world)",
                         choices=("modal", "opensees")),
    "excitation.rms_vertical_m": Spec("float", "target RMS vertical displacement at mid-span [m]",
                                      1e-5, 1e-2),
    "excitation.lateral_ratio": Spec("float", "target RMS lateral (top chord, mid-span) / RMS "
                                     "vertical (mid-span)", 0.0, 3.0),
    "excitation.substeps": Spec("int", "integration steps per video frame", 1, 64),
    "excitation.max_mode_hz": Spec("float", "modes up to this frequency are superposed [Hz]",
                                   60.0, 1000.0),
    # video (SPEC §3)
    "video.fps": Spec("float", "frame rate [1/s]", 1.0, 10000.0),
    "video.width": Spec("int", "image width [px]", 64, 7680),
    "video.height": Spec("int", "image height [px]", 64, 4320),
    "video.duration_s": Spec("float", "record length [s]", 0.05, 3600.0),
    "video.codec": Spec("str", "video codec", choices=("mjpg", "ffv1", "mp4v", "h264")),
    "video.bitrate_mbps": Spec("float", "H.264 bitrate [Mbit/s]; 0: a phone's, scaled by pixels "
                               "and frame rate (trussnb.io.video.h264_bitrate)", 0.0, 1000.0),
    "video.file": Spec("str", "the video tracked: '' for the PBGM-rendered one in the case "
                       "folder, else a path (absolute, or relative to the project) of a video "
                       "of the same scene, e.g. re-encoded"),
    "video.allow_short": Spec("bool", "track the frames that decode when the video has fewer "
                              "than its container declares (else stage 03 stops)"),
    "video.noise_sigma": Spec("float", "sensor noise standard deviation [grey levels of 255]",
                              0.0, 50.0),
    # the camera effects of a real site (sources: docs/field_world.md), each one
    # switchable so that its share of the error can be measured
    "site.ego_motion": Spec("bool", "camera ego-motion: tripod rotation jitter plus slow drift"),
    "site.ego_jitter_rms_rad": Spec("float", "RMS of the tripod's rotation jitter, per axis "
                                    "[rad]", 0.0, 0.01),
    "site.ego_drift_rad_per_s": Spec("float", "slow drift rate of the camera's rotation "
                                     "[rad/s]", 0.0, 0.01),
    "site.lens": Spec("str", "lens distortion (Brown-Conrady): none, a standard lens or an "
                      "action camera", choices=("none", "standard", "action")),
    "site.readout_s": Spec("float", "rolling shutter: time to read out all rows [s]; 0: a "
                           "global shutter", 0.0, 0.1),
    "site.rs_bands": Spec("int", "rolling shutter: row bands rendered at their own instants",
                          1, 1080),
    "site.exposure_s": Spec("float", "exposure time [s] (motion blur); 0: instantaneous",
                            0.0, 0.1),
    "site.exposure_samples": Spec("int", "sub-frame samples averaged over the exposure", 1, 64),
    "site.frame_jitter_s": Spec("float", "std of the capture instants about k/fps [s] "
                                "(variable-frame-rate phone video)", 0.0, 0.01),
    "site.frame_drop_rate": Spec("float", "fraction of captures dropped (the next stored frame "
                                 "is one period later)", 0.0, 0.1),
    "site.illumination": Spec("bool", "illumination drift (cloud passes) and auto-exposure "
                              "steps"),
    "site.noise": Spec("str", "sensor noise: 'gaussian' (video.noise_sigma) or 'emva' (shot, "
                       "read and fixed-pattern noise, EMVA 1288)", choices=("gaussian", "emva")),
    "site.surface": Spec("str", "member surfaces: 'speckle' (the paper's PBGM) or 'painted' "
                         "steel (texture only at bolts, welds, rust spots)",
                         choices=("speckle", "painted")),
    "site.markers": Spec("bool", "painted surfaces: stick-on markers at the joints"),
    "site.background": Spec("str", "background: 'blurred' scenery (the paper's PBGM) or a "
                            "'site' with static objects (abutment, ground, a sign)",
                            choices=("blurred", "site")),
    # the undamaged case's reference of Eq. 10
    "reference.kind": Spec("str", "'exact': the truth at the 16 sensors, as in the paper; "
                           "'lvdt' or 'accelerometer': a few contact sensors with their own "
                           "noise and clock", choices=("exact", "lvdt", "accelerometer")),
    "reference.stations": Spec("str", "near bottom chord stations with a contact sensor, "
                               "comma-separated (e.g. '4,7,10')"),
    "reference.rate_hz": Spec("float", "contact sensors' sampling rate [Hz]", 1.0, 100000.0),
    "reference.noise": Spec("float", "contact sensors' RMS noise [m for LVDTs, m/s^2 for "
                            "accelerometers]", 0.0, 1.0),
    "reference.clock_offset_s": Spec("float", "contact sensors' clock offset against the "
                                     "video [s] (positive: late)", -0.02, 0.02),
    "reference.clock_drift_ppm": Spec("float", "contact sensors' clock drift against the "
                                      "video [ppm]", -1000.0, 1000.0),
    # camera pose (SPEC §3); the look-at point is on the captured region
    "camera.yaw_deg": Spec("float", "camera azimuth about z, 0 = square to the truss [deg]",
                           -25.0, 25.0),
    "camera.pitch_deg": Spec("float", "camera elevation above the look-at point [deg]",
                             -15.0, 15.0),
    "camera.roll_deg": Spec("float", "roll about the optical axis [deg]", -5.0, 5.0),
    "camera.distance_m": Spec("float", "camera to look-at point [m]", 1.0, 20.0),
    "camera.focal_ratio": Spec("float", "focal length / image width", 0.3, 5.0),
    "camera.aim_dx_m": Spec("float", "look-at offset along x from the region centre [m]",
                            -1.0, 1.0),
    "camera.aim_dz_m": Spec("float", "look-at offset along z from the region centre [m]",
                            -0.5, 0.5),
    "camera.principal_dx_px": Spec("float", "principal point offset from the image centre, "
                                   "in px of a 1920-wide image", -50.0, 50.0),
    "camera.principal_dy_px": Spec("float", "principal point offset, rows (1920-wide px)",
                                   -50.0, 50.0),
    "camera.margin": Spec("float", "required margin around the captured region, fraction of "
                          "the image size", 0.0, 0.3),
    # GA refinement of the picked points (Eq. 5, §3.2)
    "calibration.ga_pop_size": Spec("int", "GA population (the paper: 200)", 4, 5000),
    "calibration.ga_generations": Spec("int", "GA generations", 1, 10000),
    "calibration.ga_crossover": Spec("float", "GA crossover rate (the paper: 0.8)", 0.0, 1.0),
    "calibration.ga_bound_px": Spec("float", "how far each picked coordinate may move [px of "
                                    "a 1920-wide image] (the paper: 10)", 0.0, 100.0),
    # tracking (§2.2, Eq. 1, 6-9); sizes in px of a 1920-wide image, scaled to the video
    "tracking.roi_size_px": Spec("float", "ROI width and height", 5.0, 400.0),
    "tracking.detector": Spec("str", "feature detector: minimum eigenvalue or Harris; or "
                              "DIC, subset matching (IC-GN on ZNSSD, the ROI as subset)",
                              choices=DETECTORS),
    "tracking.max_features": Spec("int", "features per ROI at most", 1, 1000),
    "tracking.quality_level": Spec("float", "detector quality level (relative)", 1e-4, 1.0),
    "tracking.min_distance_px": Spec("float", "least distance between features", 0.5, 50.0),
    "tracking.win_size_px": Spec("float", "Lucas-Kanade window", 5.0, 101.0),
    "tracking.levels": Spec("int", "pyramid levels", 0, 6),
    "tracking.fb_max_px": Spec("float", "largest forward-backward error of a kept track "
                               "[px of the video]", 0.01, 10.0),
    "tracking.rmse_filter": Spec("bool", "RMSE-band filter (Eq. 6-7)"),
    "tracking.rmse_two_sided": Spec("bool", "Eq. 7 with its lower bound"),
    "tracking.svd_filter": Spec("bool", "SVD similarity filter (Eq. 8-9)"),
    "tracking.svd_min": Spec("float", "least |similarity| kept (Eq. 9)", 0.0, 1.0),
    "tracking.static_filter": Spec("bool", "drop a ROI's features that do not move with its "
                                   "point (RMS motion under 10 % of its median feature's): "
                                   "a letterbox edge, an overlay, the static background"),
    "tracking.redetect": Spec("bool", "new features where a point has lost most of its "
                              "own (under half), in its last good frame, joined by an "
                              "offset fitted on the overlap"),
    "tracking.weighted": Spec("bool", "a point's displacement the inverse-variance weighted "
                              "mean of its features (their gradients and the video's noise) "
                              "instead of the plain mean"),
    "tracking.dic_shape": Spec("str", "DIC's shape function: translation (u, v) or affine "
                               "(with the four gradients)", choices=DIC_SHAPES),
    "tracking.rotation_correction": Spec("bool", "divide by Eq. 1's out-of-plane rotation "
                                         "factor (bottom/top sensor pairs)"),
    "tracking.member_mask": Spec("bool", "restrict each sensor's features to its members' "
                                 "pixels: the tubes at its node projected by the calibration "
                                 "(the SPEC truss, or the case's structure.yaml)"),
    "tracking.mask_margin_px": Spec("float", "the member mask's tube silhouettes shrunk by "
                                    "this (no background pixel inside; negative: grown, "
                                    "the edges kept)", -10.0, 20.0),
    "tracking.mask_align_px": Spec("float", "each sensor's member mask moved onto the first "
                                   "frame's tube edges, by at most this each way (the "
                                   "calibration's and the as-built's error; 0: as "
                                   "projected)", 0.0, 20.0),
    # measuring on a site (docs/site_measurement.md): each compensation switchable for the ablation
    "compensation.camera_motion": Spec("bool", "remove the camera's motion with the case's "
                                       "static scene points, when it has them"),
    "compensation.camera_model": Spec("str", "image motion of the static scene: a homography "
                                      "(8 dof), a similarity (rotation, scale, shift: 4) or a "
                                      "shift (2)",
                                      choices=CAMERA_MODELS),
    "compensation.readout_s": Spec("float", "the camera's rolling-shutter readout time [s] "
                                   "(data sheet, or measured: trussnb.method.timing); 0: a "
                                   "global shutter, nothing is moved", 0.0, 0.1),
    "compensation.distortion": Spec("str", "lens distortion: calibrated from the case's "
                                    "lens_target video ('target'), or fitted jointly with the "
                                    "DLT from the control points where they determine k1 "
                                    "('points', else the target), or not corrected ('off')",
                                    choices=("target", "points", "off")),
    "compensation.reference_clock": Spec("str", "the reference sensors' clock against the "
                                         "video before Eq. 10: 'fit' (offset to a fraction of "
                                         "a frame, and drift), 'coarse' (offset to one frame, "
                                         "no drift), 'off' (both start together)",
                                         choices=("fit", "coarse", "off")),
    "compensation.frame_stamps": Spec("bool", "use the frames' stamps from the video's "
                                      "container (a variable frame rate: jitter, dropped "
                                      "frames); false: k / fps"),
    # pixels to metres (Eq. 10-11): the geometry / depth-interpolation GA
    "conversion.ga_pop_size": Spec("int", "GA population", 4, 2000),
    "conversion.ga_generations": Spec("int", "GA generations", 1, 5000),
    "conversion.expansion_modes": Spec("int", "nominal FE modes of the modal expansion "
                                       "(OPTME_MX); 0: those below the Nyquist frequency",
                                       0, 32),
    "conversion.n_int_max": Spec("int", "largest number of depth-interpolation points "
                                 "(the paper: 30000)", 2, 100000),
    # modal identification (§3.4-3.5, notebook 05)
    "modal.conversion": Spec("str", "the conversion whose displacements are identified",
                             choices=CONVERSIONS),
    "modal.method": Spec("str", "estimator: 'robust' (MAC-tracked gated picking, bias-corrected "
                         "EFDD), 'classic' (the first implementation) or 'ssi' (the robust "
                         "pick plus covariance-driven SSI; without a prior SSI's modes)",
                         choices=MODAL_METHODS),
    "modal.nperseg": Spec("int", "Welch segment length of the FDD [samples]", 16, 1 << 20),
    "modal.bootstrap": Spec("int", "records of the parametric bootstrap of each mode's "
                            "uncertainty (trussnb.method.uncertainty), at least 10; 0: none",
                            0, 10000, excluded=(1, 9)),
    "modal.ci_level": Spec("float", "nominal level of the modes' intervals", 0.5, 0.999),
    "modal.first_samples": Spec("int", "also identify the first N samples alone (the paper's "
                                "Table 4: 1200); 0: the whole record only", 0, 1 << 30),
    # digital twin (Eq. 13, notebook 06)
    "twin.tolerance": Spec("float", "relative band above the optimum J in which the G factor's "
                           "range is reported", 0.0, 1.0),
    "twin.pair_min_mac": Spec("float", "a user case: least MAC of a found mode with its "
                              "structure FE mode for the mode to enter Eq. 13 (and between "
                              "a visit's modes and its baseline's)", 0.0, 1.0),
    # is there damage, and where (notebook 06)
    "detection.alpha": Spec("float", "level (false-alarm rate) of the test of a case's modes "
                            "against the undamaged case's", 0.001, 0.5),
    "detection.frequency_allowance": Spec("float", "relative frequency fall not counted as "
                                          "damage (e.g. 0.0015: +-10 degC of steel)", 0.0, 0.1),
    "detection.use_shapes": Spec("bool", "test the mode shapes' MAC deficits too"),
    "localisation.level": Spec("float", "level of the reduction's interval and of 'cannot "
                               "tell apart'", 0.5, 0.999),
    "localisation.use_shapes": Spec("bool", "fit the shape changes too (not the frequencies "
                                    "alone)"),
    "localisation.n_refine": Spec("int", "best screened members re-solved exactly", 1, 50),
    "localisation.min_shape_gap": Spec("float", "a tracked mode's shape changes are left out "
                                       "if the twin has another mode within this relative "
                                       "distance of it (0: all used)", 0.0, 1.0),
    # evaluation against the truth (never read by a measurement stage)
    "evaluation.long_record_s": Spec("float", "length of notebook 05's truth-only long record "
                                     "[s]; 0: none", 0.0, 7200.0),
    # manual picking (SPEC §3)
    "picking.click_sigma_px": Spec("float", "click error standard deviation [px of a "
                                   "1920-wide image]", 0.0, 10.0),
}

_SECTIONS = sorted({k.split(".")[0] for k in SCHEMA})


def case_names() -> tuple[str, ...]:
    """The 11 case names, in Table 1 order.

    Returns
    -------
    tuple of str
        :data:`CASES`.
    """
    return CASES


def _flatten(d: Mapping[str, Any], where: str, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            if prefix:
                raise ParamsError(f"{where}: '{key}' is a section inside a section; "
                                  f"sections are {', '.join(_SECTIONS)}")
            out.update(_flatten(v, where, key + "."))
        else:
            out[key] = v
    return out


def _validate(flat: Mapping[str, Any], where: str) -> None:
    for key, value in flat.items():
        spec = SCHEMA.get(key)
        if spec is None:
            section = key.split(".")[0]
            keys = sorted(k.split(".", 1)[1] for k in SCHEMA if k.startswith(section + "."))
            if keys:
                hint = f"allowed keys in '{section}': {', '.join(keys)}"
            else:
                hint = f"allowed sections: {', '.join(_SECTIONS + list(PROFILES))}"
            raise ParamsError(f"{where}: unknown key '{key}'; {hint}")
        why = spec.check(value)
        if why:
            raise ParamsError(f"{where}: '{key}' {why}")


def _notebook_section(raw: Any, where: str) -> dict[str, dict[str, Any]]:
    """Validate a ``notebooks`` section: notebook stem -> {parameter: scalar}."""
    from trussnb.io.paths import NOTEBOOKS_DIR

    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ParamsError(f"{where}: 'notebooks' must map notebook names to parameters")
    known = sorted(p.stem for p in NOTEBOOKS_DIR.glob("[0-9][0-9]_*.py"))
    out = {}
    for nb, kv in raw.items():
        if nb not in known:
            raise ParamsError(f"{where}: 'notebooks' names {nb!r}, which is not a notebook; "
                              f"notebooks are {', '.join(known)}")
        if not isinstance(kv, Mapping) or any(isinstance(v, (Mapping, list)) for v in kv.values()):
            raise ParamsError(f"{where}: 'notebooks.{nb}' must map parameter names to "
                              f"single values")
        out[nb] = dict(kv)
    return out


def _read(path: Path) -> tuple[dict[str, Any], dict[str, dict[str, Any]], list[dict]]:
    """Shared and per-profile flat dicts of one file, each validated, and the
    file's ``notebooks`` sections (shared, then per profile)."""
    if not path.exists():
        raise ParamsError(f"{path}: no such parameter file")
    try:
        raw = yaml.load(path.read_text(), Loader=_Loader) or {}
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(raw, Mapping):
        raise ParamsError(f"{path}: top level must be a mapping of sections")
    for k, v in raw.items():
        if not isinstance(v, Mapping):
            raise ParamsError(f"{path}: top-level '{k}' must be a section (a mapping), "
                              f"got {type(v).__name__}")
    raw = dict(raw)
    notebooks = {"shared": _notebook_section(raw.pop("notebooks", None), str(path))}
    shared = {k: v for k, v in raw.items() if k not in PROFILES}
    flat = _flatten(shared, str(path))
    _validate(flat, str(path))
    profiles = {}
    for p in PROFILES:
        section = dict(raw.get(p) or {})
        notebooks[p] = _notebook_section(section.pop("notebooks", None), f"{path} [{p}]")
        pf = _flatten(section, f"{path} [{p}]")
        _validate(pf, f"{path} [{p}]")
        profiles[p] = pf
    return flat, profiles, notebooks


class Params(Mapping[str, Any]):
    """Validated, merged parameters of one case and profile.

    A read-only mapping by dotted key (``p["camera.yaw_deg"]``);
    :meth:`section` gives one section as a plain dict.
    """

    def __init__(self, flat: dict[str, Any], case: str, profile: str, sources: list[Path],
                 notebook_parameters: dict[str, dict[str, Any]] | None = None):
        self._flat = dict(flat)
        self.case = case
        self.profile = profile
        self.sources = sources
        #: papermill parameters per notebook stem (the files' ``notebooks`` sections)
        self.notebook_parameters = copy.deepcopy(notebook_parameters or {})

    @property
    def world(self) -> str:
        """The synthetic world of these parameters ("paper" or "field")."""
        return self._flat["world.name"]

    @property
    def seed(self) -> int:
        """The run's seed: ``case.seed`` plus the world's offset plus the seed role's
        (report, or tune + 100 × replicate). Everything random in a case derives from it."""
        f = self._flat
        role = (f["seeds.report_offset"] if f["seeds.role"] == "report"
                else f["seeds.tune_offset"] + 100 * f["seeds.replicate"])
        return int(f["case.seed"] + f["world.seed_offset"] + role)

    def __getitem__(self, key: str) -> Any:
        try:
            return self._flat[key]
        except KeyError:
            raise KeyError(f"no parameter '{key}'") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._flat)

    def __len__(self) -> int:
        return len(self._flat)

    def section(self, name: str) -> dict[str, Any]:
        """All keys of one section, without the section prefix.

        Parameters
        ----------
        name : str
            The section, e.g. "tracking".

        Returns
        -------
        dict
            key (without ``name.``) → value.
        """
        return {k.split(".", 1)[1]: v for k, v in self._flat.items() if k.startswith(name + ".")}

    def typed(self, cls):
        """One method's parameters of this case, typed (:mod:`trussnb.io.method_params`).

        Parameters
        ----------
        cls : type
            A class of :data:`~trussnb.io.method_params.METHOD_PARAMS`, e.g.
            :class:`~trussnb.io.method_params.ModalParams`.

        Returns
        -------
        cls
            Built from the section ``cls.SECTION`` of this case.

        Examples
        --------
        >>> from trussnb.io.method_params import ModalParams
        >>> from trussnb.io.params import load_params
        >>> load_params("undamaged", "full").typed(ModalParams).nperseg
        512
        """
        return cls.from_section(self.section(cls.SECTION))

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict (for storing as a dataset's settings).

        Returns
        -------
        dict
            Section -> {key: value}, plus ``profile.name`` and ``seeds.run_seed``
            (:attr:`seed`, what the run drew from).
        """
        out: dict[str, dict[str, Any]] = {}
        for k, v in self._flat.items():
            s, name = k.split(".", 1)
            out.setdefault(s, {})[name] = v
        out["profile"] = {"name": self.profile}
        out["seeds"]["run_seed"] = self.seed  # derived (Params.seed): what the run drew from
        return out

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text.

        Returns
        -------
        str
            The JSON, keys sorted.
        """
        return json.dumps(self.to_dict(), sort_keys=True)

    def replace(self, **changes: Any) -> "Params":
        """A copy with some dotted keys changed (``replace(**{"video.width": 320})``).

        Parameters
        ----------
        **changes
            Dotted key -> value, each checked against :data:`SCHEMA`.

        Returns
        -------
        Params
            The copy (same case, profile and sources).

        Raises
        ------
        ParamsError
            An unknown key or a value it does not allow.
        """
        flat = copy.deepcopy(self._flat)
        for k, v in changes.items():
            if k not in SCHEMA:
                raise ParamsError(f"replace: unknown key '{k}'")
            why = SCHEMA[k].check(v)
            if why:
                raise ParamsError(f"replace: '{k}' {why}")
            flat[k] = v
        return Params(flat, self.case, self.profile, self.sources, self.notebook_parameters)

    def __repr__(self) -> str:
        return f"Params(case={self.case!r}, profile={self.profile!r}, {len(self)} keys)"


def load_params(case: str = "undamaged", profile: str = "quick", *,
                params_dir: str | Path | None = None,
                overrides: Mapping[str, Any] | None = None,
                world: str | None = None) -> Params:
    """Load, validate and merge the parameters of ``case`` for ``profile``.

    The world's file ``worlds/<world>.yaml`` (shared, then ``<profile>``)
    sits between ``defaults.yaml`` and the case file: a case keeps its camera
    pose and damage in every world.

    Parameters
    ----------
    case : str
        One of :data:`CASES` (a file ``cases/<case>.yaml`` must exist).
    profile : {"quick", "full"}
    params_dir : path, optional
        The parameter folder (default ``$TRUSSNB_PARAMS`` or ``<project>/params``).
    overrides : mapping, optional
        Dotted keys set last, over every file (the batch's ``--set
        section.key=value``), validated like a file's values.
    world : {"paper", "field"}, optional
        Sets ``world.name`` (the batch's ``--world``); default the files'
        value, ``paper``.

    Returns
    -------
    Params
        Every key of :data:`SCHEMA` with its value, read as ``p["section.key"]``;
        the case, profile, world, seed and the files read.

    Raises
    ------
    ParamsError
        Unknown case or profile, unknown key, wrong type, out of range,
        missing key, or inconsistent values (names file and key).

    Examples
    --------
    >>> from trussnb import load_params
    >>> p = load_params("damage04", "full")
    >>> p.case, p.profile, p.world, p["video.width"], p["video.fps"]
    ('damage04', 'full', 'paper', 1920, 120.0)
    >>> p["damage.member"], p["damage.reduction"]          # Table 1's damage of the case
    (16, 0.725)
    >>> load_params("undamaged", "quick", overrides={"tracking.detector": "HA"}
    ...             )["tracking.detector"]
    'HA'
    """
    root = Path(params_dir) if params_dir is not None else params_root()
    if profile not in PROFILES:
        raise ParamsError(f"profile must be one of {', '.join(PROFILES)}, not {profile!r}")
    case_file = root / "cases" / f"{case}.yaml"
    if not case_file.exists() and user_case_file(case).exists():
        case_file = user_case_file(case)        # a user's own case
    if not case_file.exists():
        known = sorted(p.stem for p in (root / "cases").glob("*.yaml"))
        users = user_cases()
        raise ParamsError(f"{case_file}: no such case; known cases: {', '.join(known)}"
                          + (f"; user cases: {', '.join(users)}" if users else "")
                          + " (a user case is made by 'python -m trussnb new-case')")
    d_shared, d_prof, d_nb = _read(root / "defaults.yaml")
    c_shared, c_prof, c_nb = _read(case_file)
    extra = dict(overrides or {})
    if world is not None:
        extra["world.name"] = world
    _validate(extra, "--set")
    world = extra.get("world.name", c_shared.get("world.name", d_shared.get("world.name", "paper")))
    user = case_file == user_case_file(case)
    if user and world != USER_WORLD:
        raise ParamsError(f"{case_file}: a user case runs in the '{USER_WORLD}' world, not "
                          f"{world!r}")
    if not user and (world == USER_WORLD or case not in CASES):
        raise ParamsError(f"{case_file}: the '{USER_WORLD}' world is for user cases (made by "
                          f"'python -m trussnb new-case'); Table 1's cases are "
                          f"{', '.join(CASES)}")
    w_file = root / "worlds" / f"{world}.yaml"
    sources = [root / "defaults.yaml"]
    w_shared, w_prof, w_nb = {}, {p: {} for p in PROFILES}, {"shared": {}, profile: {}}
    if w_file.exists():
        w_shared, w_prof, w_nb = _read(w_file)
        sources.append(w_file)
    elif world != "paper":
        raise ParamsError(f"{w_file}: no such world file (world {world!r})")
    flat = {**d_shared, **d_prof[profile], **w_shared, **w_prof[profile], **c_shared,
            **c_prof[profile], **extra}
    if flat.get("world.name", world) != world:
        raise ParamsError(f"{w_file}: 'world.name' is {flat['world.name']!r}, not {world!r}")
    notebook_parameters: dict[str, dict[str, Any]] = {}
    for layer in (d_nb["shared"], d_nb[profile], w_nb["shared"], w_nb.get(profile, {}),
                  c_nb["shared"], c_nb[profile]):
        for nb, kv in layer.items():
            notebook_parameters.setdefault(nb, {}).update(kv)
    missing = sorted(set(SCHEMA) - set(flat))
    if missing:
        raise ParamsError(f"{case_file} (with {root / 'defaults.yaml'}): missing keys "
                          f"{', '.join(missing)}")
    if flat["case.name"] != case:
        raise ParamsError(f"{case_file}: 'case.name' is {flat['case.name']!r} but the file is "
                          f"for case {case!r}")
    if flat["excitation.damping_min"] > flat["excitation.damping_max"]:
        raise ParamsError(f"{case_file}: 'excitation.damping_min' exceeds 'damping_max'")
    if (flat["damage.member"] == 0) != (flat["damage.reduction"] == 0):
        raise ParamsError(f"{case_file}: 'damage.member' and 'damage.reduction' must both be "
                          f"zero (undamaged) or both non-zero")
    return Params(flat, case, profile, sources + [case_file], notebook_parameters)


def user_cases_dir() -> Path:
    """Where the user cases' inputs live: ``<outputs>/user/cases`` (each a folder with its
    ``case.yaml``, video and point files; the results go to ``<outputs>/user/<profile>/``).

    Returns
    -------
    Path
        The folder (not created).
    """
    from trussnb.io.paths import outputs_dir

    return outputs_dir() / USER_WORLD / "cases"


def user_case_file(case: str) -> Path:
    """The parameter file of the user case ``case`` (it may not exist).

    Parameters
    ----------
    case : str
        The user case's name.

    Returns
    -------
    Path
        ``user_cases_dir() / case / "case.yaml"``.
    """
    return user_cases_dir() / case / "case.yaml"


def user_cases() -> tuple[str, ...]:
    """The user cases made so far (folders with a ``case.yaml``), sorted.

    Returns
    -------
    tuple of str
        Their names (empty without the folder).
    """
    d = user_cases_dir()
    return tuple(sorted(p.parent.name for p in d.glob("*/case.yaml"))) if d.is_dir() else ()


def schema_defaults(section: str | None = None, profile: str | None = None, *,
                    params_dir: str | Path | None = None) -> dict[str, Any]:
    """The values of ``defaults.yaml`` (shared, then ``profile``'s if given).

    Parameters
    ----------
    section : str, optional
        One section's keys without the prefix (e.g. "tracking"); all dotted
        keys if None.
    profile : {"quick", "full"}, optional
    params_dir : path, optional
        The parameter folder (default ``$TRUSSNB_PARAMS`` or ``<project>/params``).

    Returns
    -------
    dict
        Key -> value (no world or case file applied).
    """
    root = Path(params_dir) if params_dir is not None else params_root()
    shared, prof, _ = _read(root / "defaults.yaml")
    flat = {**shared, **(prof[profile] if profile else {})}
    if section is None:
        return flat
    return {k.split(".", 1)[1]: v for k, v in flat.items() if k.startswith(section + ".")}


#: What the quick profile is, said wherever its numbers meet the paper's.
QUICK_CAVEAT = ("quick profile: a smoke profile (640×360 px, 2 s of video, small GAs) for "
                "trying things and for the tests — its numbers are not the reproduction "
                "(run --profile full for that)")


def default_params(cls):
    """One method's parameters at the schema's defaults (no case, no profile).

    Parameters
    ----------
    cls : type
        A class of :data:`~trussnb.io.method_params.METHOD_PARAMS`.

    Returns
    -------
    cls
        Built from ``params/defaults.yaml``'s section ``cls.SECTION``.

    Examples
    --------
    >>> from trussnb.io.method_params import TrackingParams
    >>> from trussnb.io.params import default_params
    >>> default_params(TrackingParams).detector
    'ME'
    """
    return cls.from_section(schema_defaults(cls.SECTION))


def profile_caveat(profile: str, *, short: bool = False) -> str:
    """The caveat to print beside a result of ``profile`` ("" for the full profile).

    Parameters
    ----------
    profile : str
        The profile.
    short : bool, optional
        The short form, for a line's end.

    Returns
    -------
    str
        The caveat.
    """
    if profile == "full":
        return ""
    return " [quick profile: not the reproduction]" if short else QUICK_CAVEAT


def profile_note(profile: str):
    """:func:`profile_caveat` as a Markdown block for the top of a notebook (empty if full).

    Parameters
    ----------
    profile : str
        The profile.

    Returns
    -------
    IPython.display.Markdown
        The note, as a quoted bold line.
    """
    from IPython.display import Markdown

    text = profile_caveat(profile)
    return Markdown(f"> **Note — {text}.**" if text else "")


#: Names a Jupyter kernel defines by itself (never notebook parameters).
_KERNEL_NAMES = {"In", "Out", "get_ipython", "exit", "quit", "open", "display"}


def check_notebook_parameters(namespace: Mapping[str, Any], declared: tuple[str, ...],
                              notebook: str = "this notebook") -> None:
    """Stop a notebook run with a parameter it does not declare.

    papermill injects every ``-p NAME VALUE`` it is given, declared or not,
    with only a warning; a misspelt name would leave the default in force
    silently. Called in a notebook's first cell after its parameters, with
    ``globals()``, it raises for any other user-defined name.

    Parameters
    ----------
    namespace : mapping
        The notebook's ``globals()`` (modules, callables, ``_``-names and the
        kernel's own names are ignored).
    declared : tuple of str
        The parameters the notebook declares.
    notebook : str, optional
        Its name, for the message.

    Raises
    ------
    ParamsError
        Names the unknown parameter, the closest declared one, and all of them.
    """
    import difflib
    import types

    unknown = sorted(k for k, v in namespace.items()
                     if not k.startswith("_") and k not in declared and k not in _KERNEL_NAMES
                     and not isinstance(v, types.ModuleType) and not callable(v))
    if unknown:
        close = difflib.get_close_matches(unknown[0], declared, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ParamsError(f"{notebook}: unknown parameter {unknown[0]!r}{hint}; its parameters "
                          f"are {', '.join(declared)}")


def parse_settings(items) -> dict[str, Any]:
    """``section.key=value`` strings (the batch's ``--set``) as dotted keys.

    Values are read as YAML (``true``, ``3``, ``0.5``, ``HA``) and checked
    against :data:`SCHEMA` like a file's.

    Parameters
    ----------
    items : iterable of str, or None
        The ``section.key=value`` strings.

    Returns
    -------
    dict
        Dotted key -> value.

    Raises
    ------
    ParamsError
        Not ``key=value``, an unknown key (with the allowed ones) or a bad value.
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParamsError(f"--set expects section.key=value, got {item!r}")
        try:
            out[key] = yaml.load(value, Loader=_Loader)
        except yaml.YAMLError as exc:
            raise ParamsError(f"--set {key}: value {value!r} is not valid YAML ({exc})") from None
    _validate(out, "--set")
    return out
