"""The truss bridge: nodes, members, sensors and properties (SPEC §1).

Everything in this module can be checked line by line against
``docs/design.md`` (SPEC §1) and the paper's Fig. 3 (Table 1 for the member
indices of the captured region).

Axes: x along the span, y across (away from the camera, out-of-plane), z up.
SI units: m, kg, Pa.

Numbering
---------
Nodes are numbered 1..56 (the ``node`` coordinate of every dataset):

=========  =====================  ==========
numbers    position               stations
=========  =====================  ==========
1..15      bottom chord, near     s = 0..14
16..30     bottom chord, far      s = 0..14
31..43     top chord, near        s = 1..13
44..56     top chord, far         s = 1..13
=========  =====================  ==========

Sensor nodes 1..8 are the near bottom nodes at s = 3..10, sensors 9..16 the
near top nodes at s = 3..10. Captured-region member indices 1..29 (the damage
locations of Table 1): 1–7 bottom chords of bays 3..9, 8–14 top chords of
bays 3..9, 15–22 verticals at s = 3..10, 23–29 diagonals of bays 3..9 (bay s
joins stations s and s + 1), all on the near plane.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["BAY_LENGTH", "BAY_HEIGHT", "BAY_WIDTH", "N_BAYS", "OUTER_DIAMETER",
           "INNER_DIAMETER", "YOUNGS_MODULUS", "SHEAR_MODULUS", "DENSITY", "Section",
           "Member", "Truss", "build_truss", "tube_section", "node_number", "DEPTH_BARS"]

# --- geometry (SPEC §1) -------------------------------------------------------
N_BAYS = 14
BAY_LENGTH = 0.3937  # m, x
BAY_HEIGHT = 0.4000  # m, z
BAY_WIDTH = 0.3937   # m, y
CAPTURED_STATIONS = range(3, 11)  # s = 3..10, the camera's view
CAPTURED_BAYS = range(3, 10)      # bays 3..9

# --- section and material (SPEC §1, the paper §3.1) ---------------------------
OUTER_DIAMETER = 0.01554  # m
INNER_DIAMETER = 0.01087  # m
YOUNGS_MODULUS = 18.5e9   # Pa (effective, see SPEC)
SHEAR_MODULUS = 79.3e9    # Pa (effective: G > E is the paper's value)
DENSITY = 8000.0          # kg/m^3

PLANE_Y = {"near": 0.0, "far": 1.0}  # multiples of the bay width


@dataclass(frozen=True)
class Section:
    """Hollow circular tube: area, second moments and torsion constant.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    outer_diameter : float
        Outer diameter D [m].
    inner_diameter : float
        Inner diameter d [m].
    """

    outer_diameter: float
    inner_diameter: float

    @property
    def area(self) -> float:
        """Cross-section area A [m^2].

        Returns
        -------
        area : float
            π/4 (D² − d²) [m^2].
        """
        return np.pi / 4 * (self.outer_diameter**2 - self.inner_diameter**2)

    @property
    def second_moment(self) -> float:
        """Second moment of area I = Iy = Iz [m^4].

        Returns
        -------
        inertia : float
            π/64 (D⁴ − d⁴) [m^4].
        """
        return np.pi / 64 * (self.outer_diameter**4 - self.inner_diameter**4)

    @property
    def torsion_constant(self) -> float:
        """Torsion constant J = 2 I for a circular tube [m^4].

        Returns
        -------
        torsion : float
            J [m^4].
        """
        return 2 * self.second_moment

    @property
    def outer_radius(self) -> float:
        """Outer radius D / 2 [m].

        Returns
        -------
        radius : float
            D / 2 [m].
        """
        return self.outer_diameter / 2


def tube_section() -> Section:
    """The SPEC's tube: D = 0.01554 m, d = 0.01087 m.

    Returns
    -------
    section : Section
        The tube of :data:`OUTER_DIAMETER` and :data:`INNER_DIAMETER`.
    """
    return Section(OUTER_DIAMETER, INNER_DIAMETER)


@dataclass(frozen=True)
class Member:
    """One member between two nodes (numbers 1..56).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    i, j : int
        Node numbers (1..56) of the member's ends.
    kind : str
        One of bottom_chord, top_chord, vertical, end_post, diagonal,
        bottom_transverse, top_transverse, bottom_bracing, top_bracing.
    plane : str
        The plane: near / far for the two main trusses, bottom / top for
        the cross members and bracing.
    station : int
        The bay (chords, diagonals, bracing) or station (verticals,
        transverse members) the member belongs to.
    index : int, optional
        Captured-region index 1..29 (SPEC §1), 0 outside it.
    """

    i: int
    j: int
    kind: str
    plane: str
    station: int
    index: int = 0


@dataclass
class Truss:
    """Nodes, members and sensors of one truss geometry.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    xyz : ndarray, shape (56, 3)
        Node coordinates [m]; row ``n - 1`` is node ``n``.
    members : list of Member
        The members.
    labels : list of str, length 56
        ``B``/``T`` (bottom/top), ``N``/``F`` (near/far), two-digit station.
    scale : tuple of float, length 3
        (longitudinal, lateral, vertical) factors applied to the nominal bay
        [1].
    section : Section, optional
        The members' cross-section; default :func:`tube_section`.
    """

    xyz: np.ndarray
    members: list[Member]
    labels: list[str]
    scale: tuple[float, float, float]
    section: Section = field(default_factory=tube_section)

    # ----- lookups -----------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        """Number of nodes.

        Returns
        -------
        n_nodes : int
            Rows of ``xyz`` (56 for the truss).
        """
        return len(self.xyz)

    @property
    def node_numbers(self) -> np.ndarray:
        """Node numbers 1 … n_nodes.

        Returns
        -------
        numbers : ndarray of int, shape (n_nodes,)
            1, 2, …, n_nodes.
        """
        return np.arange(1, self.n_nodes + 1)

    def node(self, chord: str, plane: str, station: int) -> int:
        """Node number of chord ('bottom'/'top'), plane ('near'/'far'), station.

        Parameters
        ----------
        chord : {"bottom", "top"}
            The chord.
        plane : {"near", "far"}
            The truss plane.
        station : int
            The station, 0..14 (bottom) or 1..13 (top).

        Returns
        -------
        number : int
            The node number (1..56), as :func:`node_number`.

        Raises
        ------
        ValueError
            As :func:`node_number`.
        """
        return node_number(chord, plane, station)

    @property
    def connectivity(self) -> np.ndarray:
        """(n_members, 2) node numbers of each member's ends.

        Returns
        -------
        connectivity : ndarray of int, shape (n_members, 2)
            (i, j) node numbers (1..56) of each member.
        """
        return np.array([(m.i, m.j) for m in self.members])

    def member_by_index(self, index: int) -> int:
        """Position in ``members`` of captured-region member ``index`` (1..29).

        Parameters
        ----------
        index : int
            Captured-region member index (1..29).

        Returns
        -------
        position : int
            Index into ``members``.

        Raises
        ------
        ValueError
            ``index`` is not in the captured region (1..29).
        """
        for k, m in enumerate(self.members):
            if m.index == index:
                return k
        raise ValueError(f"member index {index} is not in the captured region (1..29)")

    @property
    def sensor_nodes(self) -> np.ndarray:
        """Node numbers of sensors 1..16 (sensor k is element k - 1).

        Returns
        -------
        nodes : ndarray of int, shape (16,)
            Near bottom nodes at s = 3..10, then near top nodes at s = 3..10.
        """
        return np.array(SENSOR_NODES)

    def lengths(self) -> np.ndarray:
        """Member lengths.

        Returns
        -------
        lengths : ndarray, shape (n_members,)
            Distance between each member's end nodes [m].
        """
        c = self.connectivity - 1
        return np.linalg.norm(self.xyz[c[:, 1]] - self.xyz[c[:, 0]], axis=1)


def node_number(chord: str, plane: str, station: int) -> int:
    """Node number (1..56) of a node given by chord, plane and station.

    Parameters
    ----------
    chord : {"bottom", "top"}
        The chord.
    plane : {"near", "far"}
        The truss plane (anything but "near" is taken as far).
    station : int
        The station, 0..14 (bottom) or 1..13 (top).

    Returns
    -------
    number : int
        The node number (1..56).

    Raises
    ------
    ValueError
        ``chord`` is neither "bottom" nor "top", or ``station`` is outside the
        chord's stations.
    """
    if chord == "bottom":
        if not 0 <= station <= N_BAYS:
            raise ValueError(f"bottom stations are 0..{N_BAYS}, not {station}")
        return 1 + station + (0 if plane == "near" else N_BAYS + 1)
    if chord == "top":
        if not 1 <= station <= N_BAYS - 1:
            raise ValueError(f"top stations are 1..{N_BAYS - 1}, not {station}")
        return 2 * (N_BAYS + 1) + station + (0 if plane == "near" else N_BAYS - 1)
    raise ValueError(f"chord must be 'bottom' or 'top', not {chord!r}")


SENSOR_NODES = tuple([node_number("bottom", "near", s) for s in CAPTURED_STATIONS]
                     + [node_number("top", "near", s) for s in CAPTURED_STATIONS])


#: The two transverse bars of the depth interpolation (Eq. 11, Fig. 6a):
#: near (F) and far (B) node numbers of the bottom cross members at s = 3, 10.
DEPTH_BARS = tuple((node_number("bottom", "near", s), node_number("bottom", "far", s))
                   for s in (3, 10))


def _members() -> list[Member]:
    b = lambda p, s: node_number("bottom", p, s)  # noqa: E731
    t = lambda p, s: node_number("top", p, s)     # noqa: E731
    members: list[Member] = []
    for p in ("near", "far"):
        near = p == "near"
        # bottom chord, 14 bays; captured indices 1..7 for bays 3..9
        for s in range(N_BAYS):
            idx = s - 2 if near and s in CAPTURED_BAYS else 0
            members.append(Member(b(p, s), b(p, s + 1), "bottom_chord", p, s, idx))
        # top chord, bays 1..12; captured indices 8..14 for bays 3..9
        for s in range(1, N_BAYS - 1):
            idx = s + 5 if near and s in CAPTURED_BAYS else 0
            members.append(Member(t(p, s), t(p, s + 1), "top_chord", p, s, idx))
        # verticals s = 1..13; indices 15..22 at s = 3..10
        for s in range(1, N_BAYS):
            idx = s + 12 if near and s in CAPTURED_STATIONS else 0
            members.append(Member(b(p, s), t(p, s), "vertical", p, s, idx))
        # inclined end posts
        members.append(Member(b(p, 0), t(p, 1), "end_post", p, 0))
        members.append(Member(b(p, N_BAYS), t(p, N_BAYS - 1), "end_post", p, N_BAYS - 1))
        # Pratt diagonals sloping down toward mid-span; indices 23..29 bays 3..9
        for s in range(1, N_BAYS - 1):
            idx = s + 20 if near and s in CAPTURED_BAYS else 0
            if s <= 6:
                members.append(Member(t(p, s), b(p, s + 1), "diagonal", p, s, idx))
            else:
                members.append(Member(b(p, s), t(p, s + 1), "diagonal", p, s, idx))
    # cross members
    for s in range(N_BAYS + 1):
        members.append(Member(b("near", s), b("far", s), "bottom_transverse", "bottom", s))
    for s in range(1, N_BAYS):
        members.append(Member(t("near", s), t("far", s), "top_transverse", "top", s))
    # lateral bracing, alternating direction bay by bay
    for s in range(N_BAYS):
        if s % 2 == 0:
            members.append(Member(b("near", s), b("far", s + 1), "bottom_bracing", "bottom", s))
        else:
            members.append(Member(b("far", s), b("near", s + 1), "bottom_bracing", "bottom", s))
    for s in range(1, N_BAYS - 1):
        if s % 2 == 1:
            members.append(Member(t("near", s), t("far", s + 1), "top_bracing", "top", s))
        else:
            members.append(Member(t("far", s), t("near", s + 1), "top_bracing", "top", s))
    return members


def build_truss(scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> Truss:
    """Build the truss with one scale factor per direction.

    Parameters
    ----------
    scale : tuple of float, length 3, optional
        (longitudinal, lateral, vertical) factors [1] on the nominal bay
        length, width and height. ``(1, 1, 1)`` is the drawing (nominal); the
        PBGM's as-built structure uses the factors of ``params/defaults.yaml``
        (SPEC §1, 'As built versus nominal').

    Returns
    -------
    truss : Truss
        Nodes [m], members and labels of the scaled truss.

    Raises
    ------
    ValueError
        A scale factor is not positive.
    """
    sx, sy, sz = (float(v) for v in scale)
    if min(sx, sy, sz) <= 0:
        raise ValueError(f"scale factors must be positive, got {scale}")
    xyz = np.zeros((2 * (N_BAYS + 1) + 2 * (N_BAYS - 1), 3))
    labels = [""] * len(xyz)
    for chord, stations, z in (("bottom", range(N_BAYS + 1), 0.0),
                               ("top", range(1, N_BAYS), BAY_HEIGHT)):
        for plane, yfac in PLANE_Y.items():
            for s in stations:
                n = node_number(chord, plane, s)
                xyz[n - 1] = (s * BAY_LENGTH * sx, yfac * BAY_WIDTH * sy, z * sz)
                labels[n - 1] = f"{chord[0].upper()}{plane[0].upper()}{s:02d}"
    members = _members()
    return Truss(xyz=xyz, members=members, labels=labels, scale=(sx, sy, sz))
