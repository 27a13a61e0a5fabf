"""The typed method parameters match the schema key for key, and refuse what it refuses."""
from __future__ import annotations

import dataclasses
from typing import Literal, get_args, get_origin, get_type_hints

import pytest

from trussnb.io.method_params import (METHOD_PARAMS, MethodParamsError, ModalParams,
                                      TrackingParams)
from trussnb.io.params import CASES, SCHEMA, default_params, load_params, schema_defaults

KIND = {"int": int, "float": float, "bool": bool, "str": str}


@pytest.mark.parametrize("section", sorted(METHOD_PARAMS))
def test_each_class_is_its_schema_section_key_for_key(section):
    cls = METHOD_PARAMS[section]
    hints = get_type_hints(cls)
    keys = sorted(k.split(".", 1)[1] for k in SCHEMA if k.startswith(section + "."))
    assert sorted(f.name for f in dataclasses.fields(cls)) == keys
    for name in keys:
        spec, hint = SCHEMA[f"{section}.{name}"], hints[name]
        if spec.choices is not None:
            assert get_origin(hint) is Literal and get_args(hint) == tuple(spec.choices), name
        else:
            assert hint is KIND[spec.kind], name
    # no defaults: the schema is the one place they live
    assert all(f.default is dataclasses.MISSING for f in dataclasses.fields(cls))


@pytest.mark.parametrize("section", sorted(METHOD_PARAMS))
def test_the_schema_defaults_build_every_class(section):
    p = default_params(METHOD_PARAMS[section])
    assert dataclasses.asdict(p) == schema_defaults(section)


def test_every_case_of_both_worlds_and_profiles_builds_every_class():
    for world in ("paper", "field"):
        for profile in ("quick", "full"):
            for case in CASES:
                params = load_params(case, profile, world=world)
                for cls in METHOD_PARAMS.values():
                    typed = params.typed(cls)
                    assert dataclasses.asdict(typed) == params.section(cls.SECTION)
    assert load_params("undamaged", "quick").typed(ModalParams).nperseg == 128
    assert load_params("undamaged", "full").typed(ModalParams).nperseg == 512


def test_an_unknown_missing_mistyped_or_unlisted_value_is_refused():
    good = schema_defaults("tracking")
    with pytest.raises(MethodParamsError, match=r"unknown key tracking\.roi_px; tracking "
                                                r"takes detector, dic_shape, fb_max_px"):
        TrackingParams.from_section({**good, "roi_px": 41})
    short = {k: v for k, v in good.items() if k != "levels"}
    with pytest.raises(MethodParamsError, match=r"^tracking lacks levels$"):
        TrackingParams.from_section(short)
    with pytest.raises(MethodParamsError, match=r"tracking\.levels has type float, expected int"):
        TrackingParams.from_section({**good, "levels": 2.0})
    with pytest.raises(MethodParamsError, match=r"tracking\.rmse_filter has type int"):
        TrackingParams.from_section({**good, "rmse_filter": 1})
    with pytest.raises(MethodParamsError, match=r"tracking\.detector is 'SIFT', not one of "
                                                r"'ME', 'HA', 'DIC'"):
        TrackingParams.from_section({**good, "detector": "SIFT"})
    # an int where a float is asked is a float afterwards (YAML writes 41 for 41.0)
    assert isinstance(TrackingParams.from_section({**good, "roi_size_px": 41}).roi_size_px,
                      float)


def test_the_params_are_frozen():
    p = default_params(ModalParams)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.nperseg = 256
