"""The kiteplane's geometry as the flight loads see it: each wing's plate, mesh and nodes, the kite's centre of mass.

Entry points: :class:`KiteGeometry` (``KiteGeometry.of(model, drawing_grid)``: both :class:`WingGeometry` and
``r_com_f``). No Exudyn here: :func:`kite_exudyn.flight.assembly.build` creates the items from
this geometry (a :class:`~kite_exudyn.flight.assembly.WingBody` is a :class:`WingGeometry` with the numbers of its
Exudyn items), and the trim (:mod:`kite_exudyn.flight.trim`) evaluates the flight loads on it without a system.

Each wing's mesh (plate coordinates, SPEC §2): the Gauss-Legendre mass nodes of its Rayleigh-Ritz plate
(:func:`kite_exudyn.plate.gauss_mass_nodes`, so Psi^T M Psi = F exactly), then the layout's 3 quarter-chord load
points, the 3 mid-chord points, the deflection tip and the drawing grid (:func:`kite_exudyn.plate.wing_layout` for
the model's ``wing.clamp``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..params import Model
from ..plate import PlateMatrices, WingLayout, gauss_mass_nodes, wing_layout, wing_matrices

__all__ = ["WING_SIDES", "WingGeometry", "KiteGeometry"]

WING_SIDES = ("right", "left")


@dataclass
class WingGeometry:
    """One flexible wing: where it sits on the fuselage, its plate matrices and its mesh nodes (indices into the
    mesh)."""

    side: str
    C_fw: np.ndarray                 # wing-frame axes as columns in F_f
    r_fw_f: np.ndarray               # wing-frame origin in F_f (m)
    plate: PlateMatrices
    mesh_xy: np.ndarray              # (P, 2) mesh-node coordinates in the wing frame (m)
    mass_nodes: np.ndarray           # indices of the mass-carrying Gauss nodes
    node_masses: np.ndarray          # their masses (kg)
    load_nodes: np.ndarray           # 3 quarter-chord load points, inboard -> outboard
    midchord_nodes: np.ndarray       # the 3 mid-chord points at the same stations
    tip_node: int                    # the deflection tip: the leading-edge wingtip (right wing: the paper's w(c, l)),
                                     # except the left wing under the paper's clamp, whose leading edge is clamped
                                     # (w = 0 there): its trailing-edge tip, the far corner (a, b) of its plate
    grid_nodes: np.ndarray           # (gs, gc) drawing grid, span index root -> tip
    grid_triangles: np.ndarray       # (T, 3) into grid_nodes.ravel()
    layout: WingLayout               # where the plate sits (kite_exudyn.plate.wing_layout)
    span_axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))   # wing frame, ~ +f1
    chord_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))  # wing frame, to the LE

    @classmethod
    def of(cls, model: Model, side: str, grid: tuple[int, int] = (7, 3)) -> "WingGeometry":
        """The wing of ``side`` ('right' | 'left') with a (spanwise, chordwise) drawing grid."""
        pm, lay, xy, mass_nodes, masses, load_nodes, mid_nodes, tip, grid_nodes, tris = _wing_mesh(model, side, grid)
        # undeformed span axis (+f1 on both wings, the aero law's 1_1) and chord axis (toward the leading edge, +f2)
        # in wing-frame components, from the layout
        return cls(side, lay.C_fw, lay.r_fw_f, pm, xy, mass_nodes, masses, load_nodes, mid_nodes, tip, grid_nodes,
                   tris, lay, span_axis=lay.span_axis_w.copy(), chord_axis=lay.chord_axis_w.copy())

    @property
    def shapes(self) -> np.ndarray:
        """RR shape-function table (P, N) at all mesh nodes."""
        return self.plate.basis.values(self.mesh_xy[:, 0], self.mesh_xy[:, 1])

    @property
    def tip_shape(self) -> np.ndarray:
        """(N,) the upward (+f3 at rest) elastic deflection of the tip node per modal coordinate (m per unit q):
        ``normal_up`` times the shape functions there, so ``tip_shape @ q`` is positive when the tip bends up."""
        return self.layout.normal_up * self.plate.basis.values(*self.mesh_xy[self.tip_node])[0]


@dataclass
class KiteGeometry:
    """The kiteplane's geometry (module docstring): the model, both wings by side, and the undeformed kite's centre
    of mass ``r_com_f`` in F_f (m), where the tether pulls."""

    model: Model
    wings: dict[str, WingGeometry]
    r_com_f: np.ndarray

    @classmethod
    def of(cls, model: Model, drawing_grid: tuple[int, int] = (7, 3)) -> "KiteGeometry":
        wings = {side: WingGeometry.of(model, side, drawing_grid) for side in WING_SIDES}
        r_com_f = np.zeros(3)
        for wg in wings.values():
            r_com_f += wg.C_fw @ (wg.plate.c0) + wg.plate.mass_kg * wg.r_fw_f
        return cls(model, wings, r_com_f / model.kiteplane.total_mass_kg)


def _wing_mesh(model: Model, side: str, grid: tuple[int, int]):
    """Mesh nodes of one wing in plate coordinates: Gauss mass nodes, then the layout's 3 quarter-chord load
    points, 3 mid-chord points, the deflection tip (:attr:`WingGeometry.tip_node`) and the (gs x gc) drawing grid
    (span-major). Returns (plate matrices, layout, xy, mass nodes, masses, load nodes, mid-chord nodes, tip node,
    grid nodes, grid triangles)."""
    pm = wing_matrices(model.wing)
    lay = wing_layout(model, side)
    gauss_xy, masses = gauss_mass_nodes(pm.basis, pm.mass_kg)
    gs, gc = grid
    tip_xy = lay.tip_far_xy if lay.tip_le_on_clamp else lay.tip_le_xy
    xy = np.vstack([gauss_xy, lay.quarter_chord_xy, lay.mid_chord_xy, tip_xy[None, :],
                    lay.grid_xy(gs, gc).reshape(-1, 2)])
    n0 = len(gauss_xy)
    idx = np.arange(len(xy))
    grid_nodes = idx[n0 + 7:].reshape(gs, gc)
    tris = []
    for i in range(gs - 1):
        for j in range(gc - 1):
            a, b, cc, d = i * gc + j, (i + 1) * gc + j, (i + 1) * gc + j + 1, i * gc + j + 1
            tris += [(a, b, cc), (a, cc, d)]
    return (pm, lay, xy, idx[:n0], masses, idx[n0:n0 + 3], idx[n0 + 3:n0 + 6], int(n0 + 6), grid_nodes,
            np.array(tris))
