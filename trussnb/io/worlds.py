"""The worlds a case lives in, as data: what each stage does there.

A world is not a flag for the stages to test by name: it is a :class:`World`, whose
fields say what the world has (a truth, the SPEC truss and its FE prior, reference
sensors that may be missing …), and the stages and notebooks ask it
(``if world.truth:``) rather than compare names. The three worlds:

``paper``
    the paper's physics-based graphics model: trussnb renders the case from its own
    FE model, the reference is exact, Table 1's cases on the SPEC truss;
``field``
    the same cases made independent and hard (OpenSeesPy truth, a real site's
    camera, contact-sensor reference);
``user``
    a user's own video and points: nothing rendered and no truth anywhere, any
    structure (a ``structure.yaml`` or none), every mode the record shows.

Their parameter files (``params/worlds/<name>.yaml``) hold the settings; this module
holds the behaviour those settings cannot express.

Examples
--------
>>> from trussnb.io.worlds import world_of
>>> world_of("field").truth, world_of("user").truth
(True, False)
>>> world_of("user").finds_every_mode
True
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["World", "WORLDS", "USER_WORLD", "world_of"]

#: The name of a user's own case's world.
USER_WORLD = "user"


@dataclass(frozen=True)
class World:
    """What a world has, and so what each stage does in it.

    Parameters
    ----------
    name : str
        The world's name (``params/worlds/<name>.yaml``).
    synthetic : bool
        Stage 00 makes the case (renders the video from a truth); otherwise it
        imports a user's inputs (:func:`trussnb.stages.user_case.import_case`).
    truth : bool
        A truth exists: the stage table's evaluation rows and the notebooks'
        evaluation cells run.
    spec_truss : bool
        The structure is the SPEC truss of Table 1: its FE prior gives modal
        identification's bands and reference shapes (the three vertical modes),
        and the conversions that need its planar face (OPTTR, the modal expansion)
        run. Otherwise every mode the record shows is found, without a prior.
    reference_optional : bool
        The reference sensors of Eq. 10 may be missing (a user may have none): stage
        04 then converts by Eq. 4 alone and stage 05 falls back to that conversion.
    exports_modes : bool
        Stage 05 exports the modes for other tools (``modes.csv``, ``modes.uff``).
    site_effects : bool
        The rendered camera has a real site's effects (ego-motion, lens, rolling
        shutter, …; notebook 00 checks their realism).
    """

    name: str
    synthetic: bool
    truth: bool
    spec_truss: bool
    reference_optional: bool
    exports_modes: bool
    site_effects: bool = False

    @property
    def finds_every_mode(self) -> bool:
        """Modal identification without bands or a prior (every mode the record shows),
        on the whole record only: the modes found in two records need not be the same."""
        return not self.spec_truss

    @property
    def user(self) -> bool:
        """A user's own case (nothing synthetic): its inputs live with the user's files."""
        return not self.synthetic


#: The worlds by name.
WORLDS: dict[str, World] = {
    "paper": World("paper", synthetic=True, truth=True, spec_truss=True,
                   reference_optional=False, exports_modes=False),
    "field": World("field", synthetic=True, truth=True, spec_truss=True,
                   reference_optional=False, exports_modes=False, site_effects=True),
    USER_WORLD: World(USER_WORLD, synthetic=False, truth=False, spec_truss=False,
                  reference_optional=True, exports_modes=True),
}


def world_of(params_or_name) -> World:
    """The :class:`World` of a case's parameters (``Params.world``) or of a world's name.

    Parameters
    ----------
    params_or_name : Params or str or World or None
        A case's parameters, a world's name, a world (returned as it is), or None
        (the default world, ``paper``).

    Returns
    -------
    World

    Raises
    ------
    KeyError
        An unknown world's name (the known ones named).
    """
    if isinstance(params_or_name, World):
        return params_or_name
    name = params_or_name if isinstance(params_or_name, str) or params_or_name is None \
        else params_or_name.world
    name = name or "paper"
    try:
        return WORLDS[name]
    except KeyError:
        raise KeyError(f"no world {name!r}; the worlds: {', '.join(WORLDS)}") from None
