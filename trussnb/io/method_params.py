"""Typed parameters of each method: one frozen dataclass per schema section.

A case's parameters are checked key by key against the schema when their files
are read (:mod:`trussnb.io.params`); here each method's section becomes one
typed value, built once: ``params.typed(ModalParams)`` for a case, or
:func:`trussnb.io.params.default_params` for the schema's defaults. Each
field is the schema key of the same name, its choices a ``Literal``; an
unknown or a missing key is refused, so a misspelt setting never passes
silently. The classes carry **no defaults**: the schema (``params/defaults.yaml``)
is the only place a default lives (``tests/unit/io/test_schema_single_source.py``
checks that no function signature repeats one).

This module reads nothing and imports nothing of trussnb, so the algorithms of
:mod:`trussnb.method`, which never read the schema, can take these values
(e.g. :data:`DETECTORS`, :class:`TrackingParams`).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal, Mapping, get_args, get_origin, get_type_hints

__all__ = ["MethodParamsError", "TrackingParams", "CompensationParams", "CalibrationParams",
           "ConversionParams", "ModalParams", "TwinParams", "DetectionParams",
           "LocalisationParams", "METHOD_PARAMS", "DETECTORS", "MODAL_METHODS", "CONVERSIONS",
           "CAMERA_MODELS", "DIC_SHAPES"]

#: The feature detectors (ME: minimum eigenvalue, HA: Harris) and the subset matcher.
Detector = Literal["ME", "HA", "DIC"]
DETECTORS: tuple[str, ...] = get_args(Detector)
#: The subset matcher's shape functions (:mod:`trussnb.method.dic`).
DicShape = Literal["affine", "translation"]
DIC_SHAPES: tuple[str, ...] = get_args(DicShape)
#: The modal estimators (:func:`trussnb.method.modal_id.identify_modes`).
ModalMethod = Literal["robust", "classic", "ssi"]
MODAL_METHODS: tuple[str, ...] = get_args(ModalMethod)
#: The conversions of Table 3 whose displacements stage 05 may identify.
Conversion = Literal["tutorial_HA_TR", "OPTME_TR", "OPTME_INV", "HA_OPTTR", "OPTME_OPTTR",
                     "proposed", "OPTME_MX"]
CONVERSIONS: tuple[str, ...] = get_args(Conversion)
#: The static scene's image motion models (:mod:`trussnb.method.ego_motion`).
CameraModel = Literal["homography", "similarity", "translation"]
CAMERA_MODELS: tuple[str, ...] = get_args(CameraModel)


class MethodParamsError(ValueError):
    """A section does not make its method's parameters; the message names the key."""


def _check(name: str, value: Any, kind: Any, section: str) -> None:
    where = f"{section}.{name}"
    if get_origin(kind) is Literal:
        if value not in get_args(kind):
            raise MethodParamsError(f"{where} is {value!r}, not one of "
                                    f"{', '.join(map(repr, get_args(kind)))}")
        return
    ok = {bool: lambda v: isinstance(v, bool),
          int: lambda v: isinstance(v, int) and not isinstance(v, bool),
          float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
          str: lambda v: isinstance(v, str)}[kind](value)
    if not ok:
        raise MethodParamsError(f"{where} has type {type(value).__name__}, expected "
                                f"{kind.__name__}")


class _SectionParams:
    """What every section's dataclass shares: :meth:`from_section` and :attr:`SECTION`."""

    SECTION: ClassVar[str]

    @classmethod
    def from_section(cls, section: Mapping[str, Any]):
        """The typed parameters of one schema section.

        Parameters
        ----------
        section : mapping
            The section's keys without its prefix (``Params.section(cls.SECTION)``),
            every one of this class's fields and no other.

        Returns
        -------
        The dataclass, its float fields as floats.

        Raises
        ------
        MethodParamsError
            An unknown key (with the keys allowed), a missing key, a value of the wrong
            type or not among a ``Literal``'s choices.

        Examples
        --------
        >>> from trussnb.io.method_params import TwinParams
        >>> TwinParams.from_section({"tolerance": 0.01, "pair_min_mac": 0.8})
        TwinParams(tolerance=0.01, pair_min_mac=0.8)
        >>> TwinParams.from_section({"tolerance": 0.01, "pair_min_MAC": 0.8})
        Traceback (most recent call last):
        ...
        trussnb.io.method_params.MethodParamsError: unknown key twin.pair_min_MAC; twin takes pair_min_mac, tolerance
        """
        hints = get_type_hints(cls)
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(section) - set(names))
        if unknown:
            raise MethodParamsError(
                f"unknown key{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(f'{cls.SECTION}.{k}' for k in unknown)}; {cls.SECTION} takes "
                f"{', '.join(sorted(names))}")
        missing = [k for k in names if k not in section]
        if missing:
            raise MethodParamsError(f"{cls.SECTION} lacks {', '.join(missing)}")
        values = {}
        for k in names:
            _check(k, section[k], hints[k], cls.SECTION)
            values[k] = float(section[k]) if hints[k] is float else section[k]
        return cls(**values)


@dataclass(frozen=True)
class TrackingParams(_SectionParams):
    """``tracking.*``: the KLT/DIC settings in px of a 1920-wide image (§2.2, Eq. 6–9).

    :func:`trussnb.stages.track.tracking_settings` scales them to a video.
    Each field is the schema key of the same name (``params/defaults.yaml``).
    """

    SECTION: ClassVar[str] = "tracking"
    roi_size_px: float
    detector: Detector
    max_features: int
    quality_level: float
    min_distance_px: float
    win_size_px: float
    levels: int
    fb_max_px: float
    rmse_filter: bool
    rmse_two_sided: bool
    svd_filter: bool
    svd_min: float
    static_filter: bool
    redetect: bool
    dic_shape: DicShape
    weighted: bool
    rotation_correction: bool
    member_mask: bool
    mask_margin_px: float
    mask_align_px: float


@dataclass(frozen=True)
class CompensationParams(_SectionParams):
    """``compensation.*``: the site compensations of stage 03 and 04."""

    SECTION: ClassVar[str] = "compensation"
    camera_motion: bool
    camera_model: CameraModel
    readout_s: float
    distortion: Literal["target", "points", "off"]
    reference_clock: Literal["fit", "coarse", "off"]
    frame_stamps: bool


@dataclass(frozen=True)
class CalibrationParams(_SectionParams):
    """``calibration.*``: the GA refinement of the picked points (Eq. 5)."""

    SECTION: ClassVar[str] = "calibration"
    ga_pop_size: int
    ga_generations: int
    ga_crossover: float
    ga_bound_px: float


@dataclass(frozen=True)
class ConversionParams(_SectionParams):
    """``conversion.*``: the geometry and depth-interpolation GA (Eq. 10–11) and the
    modal expansion's modes."""

    SECTION: ClassVar[str] = "conversion"
    ga_pop_size: int
    ga_generations: int
    expansion_modes: int
    n_int_max: int


@dataclass(frozen=True)
class ModalParams(_SectionParams):
    """``modal.*``: FDD + EFDD and its bootstrap (§3.4–3.5)."""

    SECTION: ClassVar[str] = "modal"
    conversion: Conversion
    method: ModalMethod
    nperseg: int
    bootstrap: int
    ci_level: float
    first_samples: int


@dataclass(frozen=True)
class TwinParams(_SectionParams):
    """``twin.*``: the twin's tuning (Eq. 13)."""

    SECTION: ClassVar[str] = "twin"
    tolerance: float
    pair_min_mac: float


@dataclass(frozen=True)
class DetectionParams(_SectionParams):
    """``detection.*``: the change test of stage 06b."""

    SECTION: ClassVar[str] = "detection"
    alpha: float
    frequency_allowance: float
    use_shapes: bool


@dataclass(frozen=True)
class LocalisationParams(_SectionParams):
    """``localisation.*``: the member ranking of stage 06b."""

    SECTION: ClassVar[str] = "localisation"
    level: float
    use_shapes: bool
    n_refine: int
    min_shape_gap: float


#: Every method's parameters, by schema section.
METHOD_PARAMS: dict[str, type] = {c.SECTION: c for c in (
    TrackingParams, CompensationParams, CalibrationParams, ConversionParams, ModalParams,
    TwinParams, DetectionParams, LocalisationParams)}
