"""The as-built model as plain arrays (:class:`FieldModel`, :func:`build_field_model`)
and its creation in the OpenSees domain: members as chains of beam elements with rigid
end zones, eccentricities and bows; lumped masses; elastic bearings; optional
semi-rigid connections."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from trussnb.model.structure import Truss, build_truss, node_number
from trussnb.synth._opensees import ops
from trussnb.synth.opensees_truth._options import FieldModelOptions, rayleigh_coefficients

__all__ = ["DOFS", "MIDSPAN_NODE", "TOP_MIDSPAN_NODE", "AS_BUILT_SCALE", "FieldModel",
           "add_member_chain", "build_field_model"]

DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")
MIDSPAN_NODE = node_number("bottom", "near", 7)    #: vertical RMS target node (near bottom, s = 7)
TOP_MIDSPAN_NODE = node_number("top", "near", 7)   #: lateral RMS target node (near top, s = 7)
#: The as-built / nominal factors of ``params/defaults.yaml`` (structure.as_built_*): the
#: default geometry of :func:`independence_report`.
AS_BUILT_SCALE = (0.998, 0.96, 1.03)
_STREAM = 12               #: spawn key of this package's random streams
_GROUND_TAG = 100000       #: ground nodes of the bearings: _GROUND_TAG + joint number


@dataclass
class FieldModel:
    """The as-built OpenSees model of the field world, as plain arrays.

    Built by :func:`build_field_model`; :meth:`build` creates it in the
    (process-wide) OpenSees domain. Node tags: 1..56 the joints (as the
    truss), then the members' internal nodes (member by member, first to
    second end), then the connection nodes of semi-rigid connections (if
    any); ground nodes of the bearings ``100000 + joint``.

    Parameters
    ----------
    truss : Truss
        The geometry the model was built on.
    options : FieldModelOptions
        The settings.
    e_factors : ndarray, shape (n_members,)
        Factors on E per member [1].
    node_xyz : ndarray, shape (n_nodes, 3)
        Coordinates of node tag ``k + 1`` [m] (joints first, then internal
        nodes; bows included).
    station_nodes : ndarray of int, shape (n_members, n_sub + 1)
        Node tags along each member, first end to second end: the ends are
        the joints for rigid connections, else the member's connection nodes
        (coincident with the joints, tied to them by ``connections``).
    offsets : ndarray, shape (n_members, 2, 3)
        Rigid offsets [m] from the first / second joint to the flexible
        part's end (rigid zone along the axis plus eccentricity).
    station_xyz : ndarray, shape (n_members, n_sub + 1, 3)
        Undeformed positions of the stations [m]: station 0 and n_sub are the
        rigid zones' inner ends (joint + offset), the others the internal
        nodes.
    connection_mass : ndarray, shape (56,)
        Mass of each joint's connection [kg]: gussets and bolts
        (``joint_mass_ratio``) plus the rigid end zones framing into it.
    node_mass : ndarray, shape (n_nodes,)
        Lumped translational mass of every node [kg]: half of each adjacent
        element's ρ A l, plus ``connection_mass`` at the joints (no rotary
        inertia: Euler–Bernoulli). Lumped rather than consistent: with
        n_sub ≥ 4 the difference is small, and OpenSees re-forms a consistent
        element mass at every step, which made the steps 3–4 times slower.
    bearings : list of tuple
        (joint, kx, ky, kz) [N/m] of each bearing.
    connections : list of tuple
        (joint, connection node, k_translation [N/m], k_rotation [N m/rad])
        of each semi-rigid member end (empty for rigid connections).
    rayleigh : tuple of float
        (α [1/s], β [s]).
    """

    truss: Truss
    options: FieldModelOptions
    e_factors: np.ndarray
    node_xyz: np.ndarray
    station_nodes: np.ndarray
    offsets: np.ndarray
    station_xyz: np.ndarray
    connection_mass: np.ndarray
    node_mass: np.ndarray
    bearings: list = field(default_factory=list)
    connections: list = field(default_factory=list)
    rayleigh: tuple[float, float] = (0.0, 0.0)

    @property
    def n_nodes(self) -> int:
        """Number of structural nodes (joints and internal nodes).

        Returns
        -------
        n_nodes : int
            Rows of ``node_xyz``.
        """
        return len(self.node_xyz)

    @property
    def n_joints(self) -> int:
        """Number of joints (the truss's nodes).

        Returns
        -------
        n_joints : int
            56 for the truss.
        """
        return self.truss.n_nodes

    def total_mass(self) -> float:
        """Total mass of the model [kg]: members (flexible and rigid parts) and joints.

        Returns
        -------
        mass : float
            Σ of the lumped node masses [kg].
        """
        return float(self.node_mass.sum())

    def build(self, o=None) -> None:
        """Create the model in the OpenSees domain (wiped first).

        Parameters
        ----------
        o : module, optional
            ``openseespy.opensees``; default :func:`trussnb.synth._opensees.ops`.
        """
        o = ops() if o is None else o
        opt = self.options
        sec = self.truss.section
        o.wipe()
        o.model("basic", "-ndm", 3, "-ndf", 6)
        for tag, p in enumerate(self.node_xyz.tolist(), 1):
            o.node(tag, *p)
        etag, ttag = 1, 1
        for k in range(len(self.station_nodes)):
            etag, ttag = add_member_chain(
                o, self.station_nodes[k].tolist(), self.offsets[k],
                area=sec.area, E=opt.youngs_modulus * float(self.e_factors[k]),
                G=opt.shear_modulus, J=sec.torsion_constant, I=sec.second_moment,
                first_element=etag, first_transf=ttag)
        for n, m in enumerate(self.node_mass.tolist(), 1):
            if m > 0:
                o.mass(n, m, m, m, 0.0, 0.0, 0.0)
        mat = 1
        w1 = 2 * np.pi * opt.damping_anchor_hz[0]
        for joint, kx, ky, kz in self.bearings:
            g = _GROUND_TAG + joint
            o.node(g, *self.node_xyz[joint - 1].tolist())
            o.fix(g, 1, 1, 1, 1, 1, 1)
            mats = []
            for k in (kx, ky, kz):
                o.uniaxialMaterial("Elastic", mat, float(k), float(opt.bearing_loss_factor * k / w1))
                mats.append(mat)
                mat += 1
            o.element("zeroLength", etag, g, joint, "-mat", *mats, "-dir", 1, 2, 3)
            etag += 1
        for joint, end, kt, kr in self.connections:
            o.uniaxialMaterial("Elastic", mat, float(kt))
            o.uniaxialMaterial("Elastic", mat + 1, float(kr))
            o.element("zeroLength", etag, joint, end, "-mat", mat, mat, mat, mat + 1, mat + 1,
                      mat + 1, "-dir", 1, 2, 3, 4, 5, 6)
            mat += 2
            etag += 1


def _vecxz(axis: np.ndarray) -> np.ndarray:
    """A vector in the local x–z plane: global z, or global x for near-vertical members."""
    return np.array([1.0, 0.0, 0.0]) if abs(axis[2]) > 0.99 else np.array([0.0, 0.0, 1.0])


def add_member_chain(o, nodes, offsets, *, area: float, E: float, G: float, J: float,
                     I: float, mass_per_length: float = 0.0, first_element: int = 1,
                     first_transf: int = 1) -> tuple[int, int]:
    """One member as a chain of ``elasticBeamColumn`` elements through existing nodes.

    The first element carries the rigid offset ``offsets[0]`` at its first
    node, the last one ``offsets[1]`` at its last node (``-jntOffset`` of a
    ``Linear`` transformation). Mass, if any, is the elements' lumped mass
    (half of each element's ρ A l at its nodes; Euler–Bernoulli, no rotary
    inertia).

    Parameters
    ----------
    o : module
        ``openseespy.opensees`` with a 3-D, 6-DOF model defined.
    nodes : sequence of int
        Node tags along the member (≥ 2), already defined.
    offsets : array_like, shape (2, 3)
        Rigid offsets [m] from the first / last node to the flexible part.
    area, E, G, J, I : float
        A [m²], E [Pa], G [Pa], torsion constant J [m⁴], I = Iy = Iz [m⁴].
    mass_per_length : float, optional
        ρ A [kg/m] given to the elements; 0 (default): the caller lumps the
        mass at the nodes.
    first_element, first_transf : int, optional
        First element and transformation tags to use.

    Returns
    -------
    next_element, next_transf : int
        The next free element and transformation tags.
    """
    nodes = [int(n) for n in nodes]
    offsets = np.asarray(offsets, float)
    a = np.asarray(o.nodeCoord(nodes[0])) + offsets[0]
    b = np.asarray(o.nodeCoord(nodes[-1])) + offsets[1]
    vec = _vecxz((b - a) / np.linalg.norm(b - a)).tolist()
    zero = [0.0, 0.0, 0.0]
    n_el = len(nodes) - 1
    etag, ttag = first_element, first_transf
    for s in range(n_el):
        oi = offsets[0].tolist() if s == 0 else zero
        oj = offsets[1].tolist() if s == n_el - 1 else zero
        if any(oi) or any(oj):
            o.geomTransf("Linear", ttag, *vec, "-jntOffset", *oi, *oj)
        else:
            o.geomTransf("Linear", ttag, *vec)
        o.element("elasticBeamColumn", etag, nodes[s], nodes[s + 1], float(area), float(E),
                  float(G), float(J), float(I), float(I), ttag,
                  *(["-mass", float(mass_per_length)] if mass_per_length > 0 else []))
        etag += 1
        ttag += 1
    return etag, ttag


def _perpendicular(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Unit vectors perpendicular to ``axis`` (n, 3) at ``angle`` (n,) about it."""
    ref = np.where(np.abs(axis[:, 2:3]) > 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
    p = np.cross(axis, ref)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q = np.cross(axis, p)
    return np.cos(angle)[:, None] * p + np.sin(angle)[:, None] * q


def build_field_model(truss: Truss | None = None, *, e_factors=None,
                      options: FieldModelOptions | None = None,
                      seed: int | None = None) -> FieldModel:
    """The as-built OpenSees model of ``truss`` (see the module docstring).

    Parameters
    ----------
    truss : Truss, optional
        Geometry [m]; default the as-built truss :data:`AS_BUILT_SCALE`.
    e_factors : array_like, shape (n_members,), optional
        Factor on E of each member (damage) [1]; 1 everywhere by default.
    options : FieldModelOptions, optional
        Model settings; the defaults by default.
    seed : int, optional
        Seed of the imperfections (bows, eccentricities); default
        ``options.imperfection_seed``.

    Returns
    -------
    model : FieldModel
        Nodes, stations, offsets, masses, bearings and damping.

    Raises
    ------
    ValueError
        ``e_factors`` has the wrong length or a non-positive entry, or the
        rigid zones leave no flexible part.
    """
    truss = build_truss(AS_BUILT_SCALE) if truss is None else truss
    opt = FieldModelOptions() if options is None else options
    n_mem = len(truss.members)
    ef = np.ones(n_mem) if e_factors is None else np.asarray(e_factors, float).copy()
    if ef.shape != (n_mem,) or not np.all(ef > 0):
        raise ValueError(f"e_factors must be {n_mem} positive factors, got shape {ef.shape}")
    seed = opt.imperfection_seed if seed is None else int(seed)
    rng_bow, rng_ecc = (np.random.default_rng(s) for s in
                        np.random.SeedSequence(seed, spawn_key=(_STREAM, 0)).spawn(2))
    conn = truss.connectivity - 1
    xi, xj = truss.xyz[conn[:, 0]], truss.xyz[conn[:, 1]]
    L = np.linalg.norm(xj - xi, axis=1)
    axis = (xj - xi) / L[:, None]
    r = float(opt.rigid_end_m)
    if np.any(L - 2 * r <= 0.5 * L):
        raise ValueError(f"rigid_end_m = {r} leaves less than half of the shortest member")
    ecc = opt.eccentricity_m * _perpendicular(
        np.repeat(axis, 2, axis=0), rng_ecc.uniform(0, 2 * np.pi, 2 * n_mem)).reshape(n_mem, 2, 3)
    offsets = np.stack([r * axis, -r * axis], axis=1) + ecc
    a, b = xi + offsets[:, 0], xj + offsets[:, 1]
    n = int(opt.n_sub)
    s = np.arange(n + 1) / n
    bow_dir = _perpendicular(axis, rng_bow.uniform(0, 2 * np.pi, n_mem))
    lf = np.linalg.norm(b - a, axis=1)
    bow = (opt.bow_ratio * lf)[:, None, None] * np.sin(np.pi * s)[None, :, None] * bow_dir[:, None]
    station_xyz = a[:, None] + s[None, :, None] * (b - a)[:, None] + bow
    station_xyz[:, 0], station_xyz[:, -1] = a, b           # bow is zero there anyway
    n_j = truss.n_nodes
    internal = station_xyz[:, 1:-1].reshape(-1, 3)
    node_xyz = np.concatenate([truss.xyz, internal])
    station_nodes = np.empty((n_mem, n + 1), int)
    station_nodes[:, 0], station_nodes[:, -1] = conn[:, 0] + 1, conn[:, 1] + 1
    station_nodes[:, 1:-1] = n_j + 1 + np.arange(n_mem * (n - 1)).reshape(n_mem, n - 1)
    mass_nodes = station_nodes.copy()                  # where each station's mass goes
    connections = []
    semi = np.array([np.isfinite(opt.connection_stiffness_ratio)
                     and m.kind in opt.connection_kinds for m in truss.members])
    if semi.any():
        sec = truss.section
        which = np.flatnonzero(semi)
        ends = len(node_xyz) + 1 + np.arange(2 * len(which)).reshape(-1, 2)
        node_xyz = np.concatenate([node_xyz, truss.xyz[conn[which].ravel()]])
        for k, end_tags in zip(which, ends):
            kt = 1e3 * opt.youngs_modulus * ef[k] * sec.area / L[k]
            kr = (opt.connection_stiffness_ratio * opt.youngs_modulus * ef[k]
                  * sec.second_moment / L[k])
            for e in (0, 1):
                connections.append((int(conn[k, e] + 1), int(end_tags[e]), kt, kr))
        station_nodes[which, 0], station_nodes[which, -1] = ends[:, 0], ends[:, 1]
    # joint masses: connection share of half the framing members, plus the rigid zones
    rho_a = opt.density * truss.section.area
    connection = np.zeros(n_j)
    np.add.at(connection, conn.ravel(), np.repeat(opt.joint_mass_ratio * rho_a * L / 2, 2))
    np.add.at(connection, conn.ravel(), rho_a * np.linalg.norm(offsets, axis=2).ravel())
    node_mass = np.zeros(len(node_xyz))
    half = rho_a * np.linalg.norm(np.diff(station_xyz, axis=1), axis=2) / 2   # (member, n)
    np.add.at(node_mass, mass_nodes[:, :-1].ravel() - 1, half.ravel())
    np.add.at(node_mass, mass_nodes[:, 1:].ravel() - 1, half.ravel())
    node_mass[:n_j] += connection
    bearings = []
    for plane in ("near", "far"):
        bearings.append((truss.node("bottom", plane, 0), opt.bearing_longitudinal,
                         opt.bearing_lateral, opt.bearing_vertical))
        bearings.append((truss.node("bottom", plane, 14), opt.bearing_free,
                         opt.bearing_lateral, opt.bearing_vertical))
    return FieldModel(truss=truss, options=opt, e_factors=ef, node_xyz=node_xyz,
                      station_nodes=station_nodes, offsets=offsets, station_xyz=station_xyz,
                      connection_mass=connection, node_mass=node_mass, bearings=bearings, connections=connections,
                      rayleigh=rayleigh_coefficients(*opt.damping_ratios, *opt.damping_anchor_hz))
