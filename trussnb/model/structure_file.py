"""A structure described in a file: ``structure.yaml``.

A user's structure — nodes, members, their section and material, supports, the
axes and the two depth levels of Eq. 11 — in SI units, from which a frame FE
model (:class:`trussnb.model.fe.FEModel`) is built. The SPEC truss is one such
file (``params/structures/spec_truss.yaml``, written by :func:`write_structure`
from :func:`trussnb.model.structure.build_truss`; a test checks that both give
the same modes).

Format::

    units: SI
    axes: {longitudinal: x, lateral: y, vertical: z}
    depth_levels: [0.0, 0.3937]      # the lateral coordinate of the two planes [m]
    material: {E: 18.5e9, G: 79.3e9, density: 8000.0}        # Pa, Pa, kg/m3
    section: {outer_diameter: 0.01554, inner_diameter: 0.01087}   # a tube [m], or
    # section: {area: ..., second_moment: ..., torsion_constant: ...}   # m2, m4, m4
    nodes:                           # number: [x, y, z] [m]; numbers 1 … n
      1: [0.0, 0.0, 0.0]
      ...
    members:                         # [node, node]
      - [1, 2]
      ...
    supports:                        # node: the fixed DOFs (ux uy uz rx ry rz)
      1: [ux, uy, uz]

One section and one material for every member (the twin of Eq. 13 tunes one
E, G and ρ); a file with per-member sections is refused with a clear error.
Every error names the file and the entry.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from trussnb.model.fe import DOFS, FEModel

__all__ = ["StructureError", "StructureFile", "PropertySection", "read_structure", "write_structure",
           "spec_structure_path"]

_KEYS = {"units", "axes", "depth_levels", "material", "section", "nodes", "members",
         "supports"}


class StructureError(ValueError):
    """A structure file is malformed or describes a mechanism; the message names it."""


@dataclass(frozen=True)
class PropertySection:
    """A section given by its properties (area [m²], second moment and torsion
    constant [m⁴]), for :meth:`trussnb.model.fe.FEModel.from_geometry`."""

    area: float
    second_moment: float
    torsion_constant: float


@dataclass(frozen=True)
class StructureFile:
    """A structure read from a file.

    Parameters
    ----------
    path : Path
        The file.
    xyz : ndarray, shape (n_nodes, 3)
        Node coordinates [m], row n − 1 node n.
    connectivity : ndarray of int, shape (n_members, 2)
        Node numbers of each member's ends.
    section : object
        Area, second moment and torsion constant (attributes).
    E, G, density : float
        Young's and shear modulus [Pa], density [kg/m³].
    fixed : ndarray of bool, shape (6 n_nodes,)
        Supported DOFs.
    axes : dict
        ``longitudinal``, ``lateral``, ``vertical`` → "x" | "y" | "z".
    depth_levels : tuple of float
        The lateral coordinates of the two planes [m] (Eq. 11).
    """

    path: Path
    xyz: np.ndarray
    connectivity: np.ndarray
    section: object
    E: float
    G: float
    density: float
    fixed: np.ndarray
    axes: dict
    depth_levels: tuple

    def fe_model(self) -> FEModel:
        """The frame FE model (supports applied).

        Returns
        -------
        FEModel
            Built from the nodes, members, section and supported DOFs (the material
            is given to the modal analysis).
        """
        return FEModel.from_geometry(self.xyz, self.connectivity, self.section, self.fixed)


def spec_structure_path() -> Path:
    """The SPEC truss as a structure file, ``params/structures/spec_truss.yaml``.

    Returns
    -------
    Path
        The file's path in the project's ``params`` folder.
    """
    from trussnb.io.paths import PARAMS_DIR

    return PARAMS_DIR / "structures" / "spec_truss.yaml"


def _num(where: str, v, positive: bool = False) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise StructureError(f"{where}: {v!r} is not a number") from None
    if not np.isfinite(x) or (positive and x <= 0):
        raise StructureError(f"{where}: {v!r} must be a finite{' positive' if positive else ''} "
                             f"number")
    return x


def read_structure(path) -> StructureFile:
    """Read and check a structure file (module docstring).

    Parameters
    ----------
    path : path-like
        The ``structure.yaml``.

    Returns
    -------
    StructureFile
        The structure, checked (not a mechanism).

    Raises
    ------
    StructureError
        An unknown or missing key, a node numbered other than 1 … n, a member to a
        node that does not exist (named), a member of zero length or given twice,
        a support of an unknown node or DOF, more than one section or material,
        or a structure that is a mechanism (its stiffness matrix is singular: the
        message names the node and DOF that move freely).
    """
    path = Path(path)
    if not path.is_file():
        raise StructureError(f"structure file not found: {path}")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise StructureError(f"{path}: not YAML ({exc})") from None
    if not isinstance(raw, dict):
        raise StructureError(f"{path}: a mapping of {sorted(_KEYS)} is expected")
    unknown = sorted(set(raw) - _KEYS)
    missing = sorted({"material", "section", "nodes", "members", "supports"} - set(raw))
    if unknown or missing:
        raise StructureError(f"{path}: " + "; ".join(
            ([f"unknown key(s) {unknown}"] if unknown else [])
            + ([f"missing key(s) {missing}"] if missing else [])))
    if str(raw.get("units", "SI")) != "SI":
        raise StructureError(f"{path}: units must be SI (m, Pa, kg), got {raw['units']!r}")
    axes = dict(raw.get("axes") or {"longitudinal": "x", "lateral": "y", "vertical": "z"})
    if sorted(axes) != ["lateral", "longitudinal", "vertical"] or sorted(axes.values()) != ["x", "y", "z"]:
        raise StructureError(f"{path}: axes must map longitudinal, lateral and vertical onto "
                             f"x, y and z, got {axes}")
    mat = raw["material"]
    if not isinstance(mat, dict) or set(mat) != {"E", "G", "density"}:
        raise StructureError(f"{path}: material must be one mapping {{E, G, density}} "
                             f"(one material for every member), got {mat!r}")
    E, G, rho = (_num(f"{path}: material.{k}", mat[k], True) for k in ("E", "G", "density"))
    sec = raw["section"]
    if not isinstance(sec, dict):
        raise StructureError(f"{path}: section must be one mapping (one section for every "
                             f"member), got {sec!r}")
    if set(sec) == {"outer_diameter", "inner_diameter"}:
        from trussnb.model.structure import Section

        D, d = (_num(f"{path}: section.{k}", sec[k]) for k in ("outer_diameter", "inner_diameter"))
        if not D > d >= 0:
            raise StructureError(f"{path}: section needs outer_diameter > inner_diameter >= 0")
        section = Section(D, d)
    elif set(sec) == {"area", "second_moment", "torsion_constant"}:
        section = PropertySection(*(_num(f"{path}: section.{k}", sec[k], True)
                                    for k in ("area", "second_moment", "torsion_constant")))
    else:
        raise StructureError(f"{path}: section is {{outer_diameter, inner_diameter}} (a tube) "
                             f"or {{area, second_moment, torsion_constant}}, got {sorted(sec)}")
    nodes = raw["nodes"]
    if not isinstance(nodes, dict) or not nodes:
        raise StructureError(f"{path}: nodes must map node numbers to [x, y, z]")
    try:
        numbers = sorted(int(k) for k in nodes)
    except (TypeError, ValueError):
        raise StructureError(f"{path}: node numbers must be integers") from None
    if numbers != list(range(1, len(numbers) + 1)):
        raise StructureError(f"{path}: nodes must be numbered 1 … {len(numbers)} without gaps")
    xyz = np.zeros((len(numbers), 3))
    for k, v in nodes.items():
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise StructureError(f"{path}: node {k} needs [x, y, z], got {v!r}")
        xyz[int(k) - 1] = [_num(f"{path}: node {k}", c) for c in v]
    members = raw["members"]
    if not isinstance(members, list) or not members:
        raise StructureError(f"{path}: members must be a list of [node, node]")
    conn, seen = [], set()
    for i, m in enumerate(members):
        if isinstance(m, dict):
            raise StructureError(f"{path}: member {i + 1}: one section and material for every "
                                 f"member; give it as [node, node]")
        if not isinstance(m, (list, tuple)) or len(m) != 2:
            raise StructureError(f"{path}: member {i + 1} needs [node, node], got {m!r}")
        try:
            a, b = (int(x) for x in m)
        except (TypeError, ValueError):
            raise StructureError(f"{path}: member {i + 1}: node numbers must be integers, "
                                 f"got {m!r}") from None
        for n in (a, b):
            if not 1 <= n <= len(numbers):
                raise StructureError(f"{path}: member {i + 1} ({a}-{b}) names node {n}, which "
                                     f"does not exist (nodes 1 … {len(numbers)})")
        if a == b or np.allclose(xyz[a - 1], xyz[b - 1]):
            raise StructureError(f"{path}: member {i + 1} ({a}-{b}) has zero length")
        key = (min(a, b), max(a, b))
        if key in seen:
            raise StructureError(f"{path}: member {i + 1} ({a}-{b}) is given twice")
        seen.add(key)
        conn.append((a, b))
    fixed = np.zeros(6 * len(numbers), bool)
    for k, dofs in (raw["supports"] or {}).items():
        if not isinstance(dofs, (list, tuple)) or not dofs:
            raise StructureError(f"{path}: support of node {k}: a list of fixed DOFs is "
                                 f"expected (e.g. [ux, uy, uz]), got {dofs!r}")
        try:
            n = int(k)
        except (TypeError, ValueError):
            raise StructureError(f"{path}: support of node {k!r}: not a node number") from None
        if not 1 <= n <= len(numbers):
            raise StructureError(f"{path}: support of node {k}, which does not exist")
        for dof in dofs:
            if dof not in DOFS:
                raise StructureError(f"{path}: support of node {k}: unknown DOF {dof!r} "
                                     f"(one of {', '.join(DOFS)})")
            fixed[6 * (n - 1) + DOFS.index(dof)] = True
    levels = tuple(_num(f"{path}: depth_levels", x) for x in raw.get("depth_levels", ()) or ())
    if levels and len(levels) != 2:
        raise StructureError(f"{path}: depth_levels are the two planes' lateral coordinates, "
                             f"got {levels}")
    out = StructureFile(path, xyz, np.array(conn, int), section, E, G, rho, fixed, axes, levels)
    _check_mechanism(out)
    return out


def _check_mechanism(s: StructureFile) -> None:
    """Refuse a structure whose stiffness is singular (a mechanism), naming where."""
    import scipy.linalg

    model = s.fe_model()
    KE, KG, _ = model.matrices()
    free = ~model.fixed
    K = (s.E * KE + s.G * KG)[np.ix_(free, free)]
    d = np.sqrt(np.abs(np.diag(K)))
    d[d == 0] = 1.0
    Ks = K / d[:, None] / d[None, :]                    # scaled: comparable DOFs
    w, v = scipy.linalg.eigh(Ks, subset_by_index=[0, 0])
    if w[0] < 1e-10:
        dof = np.flatnonzero(free)[int(np.argmax(np.abs(v[:, 0])))]
        node, comp = divmod(int(dof), 6)
        raise StructureError(f"{s.path}: the structure is a mechanism (its stiffness matrix "
                             f"is singular): node {node + 1} can move in {DOFS[comp]} without "
                             f"deforming a member; add a support or a member")


def write_structure(truss, path, *, E: float, G: float, density: float,
                    supports: dict[int, list[str]], depth_levels=(0.0, None)) -> Path:
    """Write a :class:`~trussnb.model.structure.Truss` as a structure file.

    Parameters
    ----------
    truss : Truss
        Geometry, members and section.
    path : path
        The file.
    E, G, density : float
        Material [Pa, Pa, kg/m³].
    supports : dict
        Node → fixed DOFs.
    depth_levels : tuple of float
        The two planes' lateral coordinates [m].

    Returns
    -------
    Path
    """
    path = Path(path)
    sec = truss.section
    lines = ["# A structure file (trussnb.model.structure_file): the SPEC truss, written by",
             "# write_structure(build_truss(), ...). SI units.",
             "units: SI",
             "axes: {longitudinal: x, lateral: y, vertical: z}",
             f"depth_levels: [{depth_levels[0]!r}, {depth_levels[1]!r}]",
             f"material: {{E: {E!r}, G: {G!r}, density: {density!r}}}",
             f"section: {{outer_diameter: {sec.outer_diameter!r}, "
             f"inner_diameter: {sec.inner_diameter!r}}}",
             "nodes:"]
    lines += [f"  {k + 1}: [{x!r}, {y!r}, {z!r}]   # {truss.labels[k]}"
              for k, (x, y, z) in enumerate(truss.xyz.tolist())]
    lines.append("members:")
    lines += [f"  - [{int(a)}, {int(b)}]" for a, b in truss.connectivity]
    lines.append("supports:")
    lines += [f"  {n}: [{', '.join(d)}]" for n, d in sorted(supports.items())]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path
