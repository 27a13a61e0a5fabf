"""trussnb: truss-bridge displacement from video, modal identification and a tuned twin.

The package is layered by role (the import contracts in ``pyproject.toml``
enforce it; ``docs/layout.md`` draws it):

``trussnb.io``
    paths, the parameter schema, dataset conventions, video, the case folder.
``trussnb.model``
    the nominal structure, its FE model and the FE prior.
``trussnb.method``
    the paper's algorithms on plain arrays (calibration, refinement,
    tracking, conversion, modal identification, twin).
``trussnb.stages``
    one module per notebook stage, from (params, case folder) to datasets;
    :data:`trussnb.stages.table.STAGES` lists them.
``trussnb.synth``
    the synthetic world (the physics-based graphics model, stage 00).
``trussnb.evaluate``
    the only readers of the truth: comparisons, the report, the paper's numbers.
``trussnb.run``
    the batch and the command line.

The names below are the calls a user makes; they are imported on first use,
so ``import trussnb`` stays cheap.
"""
from __future__ import annotations

import importlib

from trussnb._reproducible import pin_environment

pin_environment()   # before numpy, OpenBLAS, OpenCV or numba load: the same numbers anywhere

__all__ = ["load_params", "open_dataset", "write_dataset", "track_video", "track_points_file",
           "tracking_settings", "identify_modes", "identify_multi_setup", "STAGES"]

_WHERE = {"load_params": "trussnb.io.params", "open_dataset": "trussnb.io.conventions",
          "write_dataset": "trussnb.io.conventions", "track_video": "trussnb.stages.video_tracking",
          "track_points_file": "trussnb.stages.track",
          "tracking_settings": "trussnb.stages.track",
          "identify_modes": "trussnb.method.modal_id",
          "identify_multi_setup": "trussnb.method.multi_setup", "STAGES": "trussnb.stages.table"}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'trussnb' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
