"""The one table of stages: what each notebook runs, reads and writes.

Every row is a function from (params, case folder) to the datasets it
writes (keys of :data:`trussnb.io.case.FILES`). The batch's dependencies
and completeness check, the report's inputs and the notebooks all read this
table; a test checks that every dataset a stage reads is written by exactly
one earlier stage.

Layers
------
``synth``
    stage 00, the synthetic world (:mod:`trussnb.synth`): the video, the
    clicked points, the reference sensors' record, and the truth.
``measure``
    stages 01–06 (:mod:`trussnb.stages`): what a user runs on what a user
    has. Never imports :mod:`trussnb.synth` or :mod:`trussnb.evaluate`
    (enforced by the import contracts in ``pyproject.toml``).
``evaluate``
    the comparisons with the truth (:mod:`trussnb.evaluate`), after the fact.

The reference case
------------------
A damaged case reuses two results of the :data:`REFERENCE_CASE` (the
undamaged first visit), as the paper does: the geometry optimum of Eq. 10
(Table 2) and the tuned twin (Table 5). Rows name them in
``reference_reads``; :func:`reference_folder` is the one place that rule is
written.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from trussnb.io.case import EVALUATION_ONLY, FILES, USER_INPUTS, case_file, case_video
from trussnb.io.conventions import open_dataset
from trussnb.io.paths import case_dir
from trussnb.io.worlds import USER_WORLD, world_of

__all__ = ["Stage", "STAGES", "REFERENCE_CASE", "USER_WORLD", "NOTEBOOKS", "REPORT", "USER_REPORT", "stage", "stages_of",
           "is_reference", "reference_folder", "baseline_folder", "baseline_dataset", "run_stage", "writes_of", "case_datasets", "optional_datasets",
           "notebook_needs_reference", "reference_dataset", "notebook_table",
           "writer_of", "stage_input", "open_input", "folder_of", "video_of"]

#: The case whose geometry optimum and twin the damaged cases reuse.
REFERENCE_CASE = "undamaged"
#: The notebook gathering every case, run last (reads every case's datasets).
REPORT = "07_report"
#: The notebook that gathers user cases (world ``user``): measured results alone.
USER_REPORT = "07_user_report"


@dataclass(frozen=True)
class Stage:
    """One row of :data:`STAGES`.

    Attributes
    ----------
    name : str
        Row name (unique).
    notebook : str
        The notebook that runs it (``NN_name``, a file ``notebooks/NN_name.py``).
    layer : {"synth", "measure", "evaluate"}
    function : str
        ``module:function``; called as ``function(params, folder)``.
    reads : tuple of str
        Dataset keys read from the same case's folder.
    writes : tuple of str
        Dataset keys written on every case the row runs on (less ``optional_writes``).
    reference_reads : tuple of str
        Dataset keys read from the reference case's folder.
    reference_writes : tuple of str
        Dataset keys written only when the case is the reference case.
    optional_reads : tuple of str
        User inputs (:data:`trussnb.io.case.USER_INPUTS`) used when present.
    optional_writes : tuple of str
        Those of ``writes`` the row leaves unwritten when it has nothing to
        compute (its function returns None and says why), so a complete run may
        lack them.
    cases : {"all", "reference", "damaged"}
        Which cases the row runs on.
    user : bool
        Whether the row runs on a user's own case (world ``user``: no truth, no
        reference sensors, no structure model).
    user_function : str
        ``module:function`` run instead on a user's case ("": ``function``).
    """

    name: str
    notebook: str
    layer: str
    function: str
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    reference_reads: tuple[str, ...] = ()
    reference_writes: tuple[str, ...] = ()
    cases: str = "all"
    optional_reads: tuple[str, ...] = ()
    optional_writes: tuple[str, ...] = ()
    user: bool = False
    user_function: str = ""

    def load(self, world=None) -> Callable:
        """The row's function (imported on demand); in a user's world (``world``: a
        :class:`~trussnb.io.worlds.World` or its name) its ``user_function``, if any.

        Parameters
        ----------
        world : World or str, optional
            The world the row runs in.

        Returns
        -------
        callable
            The function ``module:name`` names.
        """
        spec = (self.user_function if self.user_function and world is not None
                and world_of(world).user else self.function)
        module, _, func = spec.partition(":")
        return getattr(importlib.import_module(module), func)

    def runs_on(self, reference: bool, world: str | None = None) -> bool:
        """Whether the row runs on a case.

        Parameters
        ----------
        reference : bool
            The case is the reference case.
        world : str, optional
            The case's world (in a user's world: the row's ``user`` flag alone).

        Returns
        -------
        bool
            ``cases`` is "all", or "reference" on the reference case, or
            "damaged" on another.
        """
        if world is not None and world_of(world).user:
            return self.user
        return self.cases == "all" or (self.cases == "reference") == reference


#: The stages, in the order they run.
STAGES: tuple[Stage, ...] = (
    Stage("pbgm", "00_pbgm", "synth", "trussnb.synth.pbgm:ensure_case",
          writes=("video", "picked_points", "sensor_points", "truth", "truth_camera",
                  "truth_modes", "manifest"),
          reference_writes=("reference_displacement",),
          user=True, user_function="trussnb.stages.user_case:import_case"),
    Stage("calibration", "01_calibration", "measure",
          "trussnb.stages.calibrate:calibrate_case",
          reads=("video", "picked_points", "sensor_points"), writes=("calibration",),
          optional_reads=("lens_target",),
          user=True),
    Stage("ga_refinement", "02_ga_refinement", "measure", "trussnb.stages.refine:refine_case",
          reads=("calibration",), writes=("ga_refinement",),
          user=True),
    Stage("tracking", "03_tracking", "measure", "trussnb.stages.track:track_case",
          reads=("video", "ga_refinement"), writes=("tracking",),
          optional_reads=("fixed_points",),
          user=True),
    Stage("tracking_variants", "03_tracking", "measure",
          "trussnb.stages.track:track_variants",
          reads=("video", "ga_refinement"),
          writes=("tracking_picked_all", "tracking_refined_all"),
          optional_reads=("fixed_points",)),
    Stage("tracking_ha", "03_tracking", "measure", "trussnb.stages.track:track_tutorial_ha",
          reads=("video", "ga_refinement"), writes=("tracking_ha_picked",),
          optional_reads=("fixed_points",)),
    Stage("geometry_optimisation", "04_geometry_optimisation", "measure",
          "trussnb.stages.convert:geometry_optimisation",
          reads=("ga_refinement", "tracking", "tracking_ha_picked", "reference_displacement"),
          reference_writes=("geometry_optimisation",), cases="reference",
          user=True, user_function="trussnb.stages.convert:user_geometry_optimisation"),
    Stage("conversion", "04_geometry_optimisation", "measure",
          "trussnb.stages.convert:convert_case",
          reads=("ga_refinement", "tracking", "tracking_ha_picked"),
          reference_reads=("geometry_optimisation",), writes=("displacement",),
          user=True),
    Stage("table3", "04_geometry_optimisation", "evaluate", "trussnb.evaluate.truth:write_table3",
          reads=("displacement", "truth"), writes=("table3",)),
    Stage("modal_id", "05_modal_id", "measure", "trussnb.stages.identify:identify_case",
          reads=("displacement",), writes=("modal_id",),
          user=True),
    Stage("table4", "05_modal_id", "evaluate", "trussnb.evaluate.truth:write_table4",
          reads=("modal_id", "displacement", "truth"), writes=("table4",)),
    Stage("table4_mx", "05_modal_id", "evaluate", "trussnb.evaluate.truth:write_table4_mx",
          reads=("displacement", "truth"), writes=("table4_mx",)),
    Stage("twin", "06_twin_tuning", "measure", "trussnb.stages.tune:tune_twin",
          reads=("modal_id",), reference_writes=("twin",), cases="reference",
          user=True, user_function="trussnb.stages.tune:tune_user_twin"),
    Stage("damage", "06_twin_tuning", "measure", "trussnb.stages.damage:assess_damage",
          reads=("modal_id", "displacement"), reference_reads=("modal_id", "twin"),
          writes=("damage",), cases="damaged", user=True,
          # none without a baseline visit or a structure file (a user case), or without
          # the modes' bootstrap (modal.bootstrap: 0)
          optional_writes=("damage",)),
    Stage("twin_damaged", "06_twin_tuning", "evaluate",
          "trussnb.evaluate.truth:write_damaged_twin",
          reference_reads=("twin",), writes=("twin_damaged",), cases="damaged"),
)

#: The per-case notebooks, in order.
NOTEBOOKS: tuple[str, ...] = tuple(dict.fromkeys(s.notebook for s in STAGES))


def stage(name: str) -> Stage:
    """The row called ``name``.

    Parameters
    ----------
    name : str
        The stage's name.

    Returns
    -------
    Stage
        Its row of :data:`STAGES`.

    Raises
    ------
    KeyError
        No row has that name (lists the names).
    """
    for s in STAGES:
        if s.name == name:
            return s
    raise KeyError(f"no stage {name!r}; stages: {', '.join(s.name for s in STAGES)}")


def is_reference(case: str) -> bool:
    """Whether ``case`` is the reference case.

    Parameters
    ----------
    case : str
        The case's name.

    Returns
    -------
    bool
        ``case == REFERENCE_CASE``.
    """
    return case == REFERENCE_CASE


def stages_of(notebook: str, case: str | None = None, world: str | None = None) -> list[Stage]:
    """The rows a notebook runs (on ``case`` in ``world``, if given), in order.

    Parameters
    ----------
    notebook : str
        The notebook (``NN_name``).
    case : str, optional
        Only the rows that run on this case.
    world : str, optional
        The case's world.

    Returns
    -------
    list of Stage
        The rows.
    """
    rows = [s for s in STAGES if s.notebook == notebook]
    if case is not None or (world is not None and world_of(world).user):
        rows = [s for s in rows if s.runs_on(case is not None and is_reference(case), world)]
    return rows


def writes_of(row: Stage, case: str, world: str | None = None) -> tuple[str, ...]:
    """The dataset keys ``row`` writes on ``case`` (in ``world``: a user case writes no
    truth and no reference).

    Parameters
    ----------
    row : Stage
        The row.
    case : str
        The case.
    world : str, optional
        The case's world (one without a truth writes no evaluation dataset).

    Returns
    -------
    tuple of str
        The keys (empty if the row does not run on the case).
    """
    if not row.runs_on(is_reference(case), world):
        return ()
    if world is not None and not world_of(world).truth:
        return tuple(k for k in row.writes if k not in EVALUATION_ONLY)
    return row.writes + (row.reference_writes if is_reference(case) else ())


def case_datasets(case: str, world: str | None = None) -> list[str]:
    """Every dataset key a complete run of ``case`` (in ``world``) leaves in its folder.

    Parameters
    ----------
    case : str
        The case.
    world : str, optional
        Its world.

    Returns
    -------
    list of str
        The keys, in stage order.
    """
    return [k for s in STAGES for k in writes_of(s, case, world)]


def optional_datasets(case: str, world: str | None = None) -> list[str]:
    """Those of :func:`case_datasets` a complete run of ``case`` may leave out
    (:attr:`Stage.optional_writes`).

    Parameters
    ----------
    case : str
        The case.
    world : str, optional
        Its world.

    Returns
    -------
    list of str
        The keys.
    """
    return [k for s in STAGES for k in writes_of(s, case, world) if k in s.optional_writes]


def notebook_needs_reference(notebook: str) -> bool:
    """Whether a damaged case's ``notebook`` reads a dataset of the reference case.

    Parameters
    ----------
    notebook : str
        The notebook (``NN_name``).

    Returns
    -------
    bool
        One of its rows has ``reference_reads``.
    """
    return any(s.reference_reads for s in stages_of(notebook))


def notebook_table(notebook: str, case: str | None = None, world: str | None = None):
    """The rows of :data:`STAGES` a notebook runs, as a table to show in it.

    Parameters
    ----------
    notebook : str
        The notebook (``NN_name``).
    case : str, optional
        The case it runs on (not one of Table 1's: a user case).
    world : str, optional
        The case's world.

    Returns
    -------
    pandas.DataFrame
        Per row: layer, function, the datasets it reads (those of the
        reference case marked "undamaged:"), and those it writes on ``case``
        (or on any case).
    """
    import pandas as pd

    if world is None and case:
        from trussnb.io.params import CASES

        world = USER_WORLD if case not in CASES else None
    rows = stages_of(notebook, case, world)         # a user case: its rows alone
    user = world is not None and world_of(world).user
    # a user case reads what its own rows write, its optional inputs and its sensors
    mine = ({k for s in STAGES for k in s.writes if s.user} | set(USER_INPUTS)
            | {"reference_displacement"})

    def reads(s):
        if user:
            return [k for k in (*s.reads, *s.optional_reads) if k in mine]
        return [*s.reads, *(f"{REFERENCE_CASE}:{k}" for k in s.reference_reads)]
    return pd.DataFrame(
        {"layer": [s.layer for s in rows],
         "function": [((user and s.user_function) or s.function).replace(":", ".")
                      for s in rows],
         "reads": [", ".join(reads(s)) for s in rows],
         "writes": [", ".join(writes_of(s, case, world) if case
                              else s.writes + s.reference_writes) for s in rows]},
        index=pd.Index([s.name for s in rows], name="stage"))


def reference_folder(folder: str | Path) -> Path:
    """The reference case's folder beside a case folder (the same profile).

    Parameters
    ----------
    folder : path
        A case folder.

    Returns
    -------
    Path
        ``folder.parent / REFERENCE_CASE``.
    """
    return Path(folder).parent / REFERENCE_CASE


def baseline_folder(params, folder: str | Path | None = None) -> Path | None:
    """The folder of the case this one reuses and is compared with: the rule, in one place.

    A Table 1 damaged case reuses the undamaged case beside it (its geometry optimum
    and twin; its modes are the baseline of the damage test); a user case its
    baseline visit (``case.baseline``) in the same profile; the reference case, and
    a user case without a baseline, none.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).

    Returns
    -------
    pathlib.Path or None
    """
    folder = folder_of(params, folder)
    if world_of(params).user:
        baseline = str(params["case.baseline"])
        return case_dir(baseline, params.profile, params.world) if baseline else None
    return None if is_reference(params.case) else reference_folder(folder)


def baseline_dataset(params, key: str, folder: str | Path | None = None):
    """Dataset ``key`` of the case this one reuses (:func:`baseline_folder`).

    Parameters
    ----------
    params : Params
        The case's parameters.
    key : str
        The dataset.
    folder : path, optional
        The case's folder (default: that of ``params``).

    Returns
    -------
    xarray.Dataset
        The baseline's dataset.

    Raises
    ------
    ValueError
        The case has no baseline (the reference case, a user case without one).
    FileNotFoundError
        The baseline case has not run the stage that writes it (names the
        notebook and the case to run first).
    """
    base = baseline_folder(params, folder)
    if base is None:
        raise ValueError(f"{params.case} has no baseline case to reuse {key} from")
    path = base / FILES[key]
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run notebook {writer_of(key).notebook} on "
                                f"the {base.name} case first (its {key} is reused here)")
    return open_dataset(path)


def run_stage(name: str, params, folder: str | Path | None = None, **kwargs):
    """Run row ``name`` of :data:`STAGES` on a case, as its notebook, the batch's
    kernels and the tests do: the one dispatch.

    The row's function in the case's world (its ``user_function`` in a user's case),
    called as ``function(params, folder, **kwargs)``. On a case the row does not run
    on (a reference-only row on a Table 1 damaged case), the dataset the case reuses
    from the reference case instead (:func:`reference_dataset`); None when there is
    none (a row that does not exist in the world).

    Parameters
    ----------
    name : str
        The row's name (e.g. ``"geometry_optimisation"``).
    params : Params
        The case's parameters.
    folder : path, optional
        The case folder (default: that of ``params``).
    **kwargs
        Passed to the row's function (e.g. ``progress=False``).

    Returns
    -------
    Whatever the row's function returns (a dataset, or None when it has nothing
    to compute), or the reused dataset.
    """
    row = stage(name)
    folder = folder_of(params, folder)
    world = world_of(params)
    if not row.runs_on(is_reference(params.case), params.world):
        reused = row.reference_writes or row.writes
        return (reference_dataset(folder, reused[0])
                if reused and not world.user and not is_reference(params.case) else None)
    return row.load(world)(params, folder, **kwargs)


def folder_of(params, folder: str | Path | None) -> Path:
    """``folder``, or the case folder of ``params`` (its case and profile).

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path or None
        The folder given.

    Returns
    -------
    Path
        The case folder (its world's).
    """
    return (Path(folder) if folder is not None
            else case_dir(params.case, params.profile, params.world))


def video_of(params, folder: str | Path) -> Path:
    """The video the stages track: the case folder's, or the params' ``video.file``.

    Parameters
    ----------
    params : Params
        The case's parameters.
    folder : path
        The case folder.

    Returns
    -------
    Path
        :func:`trussnb.io.case.case_video`.
    """
    return case_video(folder, params["video.file"], case=params.case)


def writer_of(key: str) -> Stage:
    """The row that writes dataset ``key``.

    Parameters
    ----------
    key : str
        The dataset.

    Returns
    -------
    Stage
        The first row writing it (on any case).

    Raises
    ------
    KeyError
        No row writes it.
    """
    for s in STAGES:
        if key in s.writes + s.reference_writes:
            return s
    raise KeyError(f"no stage writes {key!r}")


def stage_input(folder: str | Path, key: str) -> Path:
    """The path of dataset ``key`` in a case folder, which a stage is about to read.

    Parameters
    ----------
    folder : path
        The case folder.
    key : str
        The dataset.

    Returns
    -------
    Path
        The file, which exists.

    Raises
    ------
    FileNotFoundError
        It is not there: names the notebook to run first.
    """
    path = case_file(folder, key)
    if not path.exists():
        w = writer_of(key)
        raise FileNotFoundError(f"{path} is missing: run notebook {w.notebook} for the case "
                                f"{Path(folder).name!r} first (stage {w.name!r} writes it)")
    return path


def open_input(folder: str | Path, key: str):
    """:func:`stage_input`, opened (:func:`trussnb.io.conventions.open_dataset`).

    Parameters
    ----------
    folder : path
        The case folder.
    key : str
        The dataset.

    Returns
    -------
    xarray.Dataset
        The dataset, loaded.
    """
    return open_dataset(stage_input(folder, key))


def reference_dataset(folder: str | Path, key: str):
    """Dataset ``key`` of the reference case (a damaged case reuses it).

    Parameters
    ----------
    folder : path
        A case folder (the reference case's is beside it).
    key : str
        The dataset.

    Returns
    -------
    xarray.Dataset
        The reference case's dataset.

    Raises
    ------
    FileNotFoundError
        The reference case has not run the stage that writes it (names the
        notebook to run first).
    """
    path = reference_folder(folder) / FILES[key]
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run notebook {writer_of(key).notebook} on "
                                f"the {REFERENCE_CASE} case first (its {key} is reused here)")
    return open_dataset(path)
