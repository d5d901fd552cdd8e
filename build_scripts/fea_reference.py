"""FE-independent references for the linear (unsaturated) 12/8 SRM of fea_model.py.

* `aligned_inductance_circuit`: the magnetic-circuit estimate of the aligned inductance that
  docs/machine-fea.md derives: air gap with Roters' fringing tubes at the rotor-pole overhang,
  the iron path (poles, quarter yokes) at a constant permeability, and the slot leakage of the
  coil sides.
* `inductance_fd`: a finite-difference (finite-volume, 5-point) solution of the linear field
  with infinitely permeable iron on a Cartesian grid over one quarter of the cross-section. It
  shares nothing with the FE model but the geometry's numbers: no mesh generator, no FE space,
  staircased iron boundaries. It is the reference for the unaligned inductance, where the flux
  paths (pole face to rotor core and to the rotor-pole flanks, slot leakage) defy a hand
  flux-tube model at the few-per-cent level.

Both use the `Geometry` of fea_model.py (dimensions in metres).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fea_model import MU0, Geometry


def _slot_width(g: Geometry, r: np.ndarray) -> np.ndarray:
    """Distance across a slot between the parallel flanks of two neighbouring stator poles at radius r."""
    half_pitch = math.pi / g.stator_poles
    # each flank is a line at distance w_s/2 from its pole axis; the slot bisector is at half_pitch
    return 2.0 * (r * np.sin(half_pitch) - g.stator_pole_width / 2.0)


def slot_leakage_permeance(g: Geometry, samples: int = 2000) -> float:
    """Flux-linkage-weighted permeance [H/m^2 * m = H per turn^2 / stack m] of one coil side's slot leakage.

    The leakage flux crosses the slot at height y (from the yoke); the MMF it encloses grows
    linearly over the coil height h_c and is the full coil MMF in the wedge below it, so
    P = mu0 * [int_0^hc (y/hc)^2 dy / b(y) + int_hc^(hc+hw) dy / b(y)] (per metre of stack), with
    b the slot width at that radius; each slot holds two coil sides (half width each side) and the
    flux crosses the whole slot.
    """
    h_c = g.yoke_inner_radius - g.bore_radius - g.slot_wedge
    y = np.linspace(0.0, h_c, samples)
    r = g.yoke_inner_radius - y
    coil = np.trapezoid((y / h_c) ** 2 / _slot_width(g, r), y)
    yw = np.linspace(0.0, g.slot_wedge, 200)
    wedge = np.trapezoid(1.0 / _slot_width(g, g.bore_radius + yw), yw)
    return MU0 * (coil + wedge)


def aligned_inductance_circuit(g: Geometry, mu_r: float) -> dict[str, float]:
    """The magnetic-circuit aligned inductance [H] at constant iron permeability mu_r, and its parts."""
    L = g.stack_length
    mu = MU0 * mu_r
    R_s, R_r = g.bore_radius, g.rotor_outer_radius
    arc_s = R_s * math.radians(g.stator_pole_arc_deg)  # stator pole face (the narrower one)
    overhang = R_r * math.radians(g.rotor_pole_arc_deg - g.stator_pole_arc_deg) / 2.0
    # Roters' fringing tube from a pole corner to the opposite face, extent x, gap g: (2/pi) ln(1 + pi x / g)
    fringe = (2.0 / math.pi) * math.log(1.0 + math.pi * overhang / g.air_gap)
    P_gap = MU0 * L * (arc_s / g.air_gap + 2.0 * fringe)
    R_gap = 1.0 / P_gap
    R_stator_pole = (g.yoke_inner_radius - R_s) / (mu * g.stator_pole_width * L)
    R_rotor_pole = g.rotor_pole_height / (mu * g.rotor_pole_width * L)
    yoke_mean = g.stator_outer_radius - g.stator_yoke / 2.0
    R_yoke_quarter = (math.pi / 2.0) * yoke_mean / (mu * g.stator_yoke * L)
    core_width = g.rotor_core_radius - g.shaft_radius
    R_core_quarter = (math.pi / 2.0) * (g.shaft_radius + core_width / 2.0) / (mu * core_width * L)
    # per pole: N i = Phi (R_gap + R_sp + R_rp) + (Phi/2)(R_yq + R_cq)/2  (each quarter arc carries Phi/2,
    # shared by the two poles of a loop)
    R_pole = R_gap + R_stator_pole + R_rotor_pole + (R_yoke_quarter + R_core_quarter) / 4.0
    poles = g.stator_poles // g.phases
    N = g.turns_per_pole
    L_main = poles * N**2 / R_pole
    L_leak = 2 * poles * N**2 * slot_leakage_permeance(g) * L
    return {
        "L": L_main + L_leak,
        "L_main": L_main,
        "L_leak": L_leak,
        "gap_share": R_gap / R_pole,
        "fringe_share": 2.0 * fringe / (arc_s / g.air_gap + 2.0 * fringe),
    }


def _iron(g: Geometry, x: np.ndarray, y: np.ndarray, rotor_angle: float) -> np.ndarray:
    """True where (x, y) lies in stator or rotor iron (rotor turned by rotor_angle rad)."""
    r = np.hypot(x, y)
    out = np.zeros(x.shape, dtype=bool)
    out |= (r >= g.yoke_inner_radius) | (r > g.stator_outer_radius)
    for k in range(g.stator_poles):
        a = 2 * math.pi * k / g.stator_poles
        along = x * math.cos(a) + y * math.sin(a)
        across = -x * math.sin(a) + y * math.cos(a)
        out |= (r >= g.bore_radius) & (along > 0) & (np.abs(across) <= g.stator_pole_width / 2)
    rotor = (r <= g.rotor_core_radius) & (r >= g.shaft_radius)
    for k in range(g.rotor_poles):
        a = rotor_angle + 2 * math.pi * k / g.rotor_poles
        along = x * math.cos(a) + y * math.sin(a)
        across = -x * math.sin(a) + y * math.cos(a)
        rotor |= (r <= g.rotor_outer_radius) & (along > 0) & (np.abs(across) <= g.rotor_pole_width / 2)
    return out | rotor


def inductance_fd(g: Geometry, x_deg: float, h: float) -> float:
    """Phase inductance [H] of the linear machine with mu_r = infinity, finite differences on an h grid.

    One quarter (0..90 deg, phase-1 poles on both axes): by the machine's symmetries A = 0 on both
    axes (each is a flux line through the centre). Iron cells are left out (zero normal derivative
    of A at their faces: infinitely permeable iron); the coil sides of phase 1 carry the current.
    """
    n = int(math.ceil(g.stator_outer_radius / h))
    c = (np.arange(n) + 0.5) * h
    X, Y = np.meshgrid(c, c, indexing="ij")
    rotor_angle = math.radians(x_deg - g.half_pitch_deg)
    air = ~_iron(g, X, Y, rotor_angle)
    r = np.hypot(X, Y)
    phi = np.degrees(np.arctan2(Y, X))
    copper = air & (r >= g.bore_radius + g.slot_wedge) & (r < g.yoke_inner_radius)
    # phase-1 coil sides in this quarter: pole at 0 deg, counter-clockwise side (0..15 deg), and
    # pole at 90 deg (opposite polarity), clockwise side (75..90 deg): the same current direction
    slot_half = 180.0 / g.stator_poles
    side_a = copper & (phi < slot_half)
    side_b = copper & (phi > 90.0 - slot_half)
    area = side_a.sum() * h * h
    turn_density = np.where(side_a | side_b, g.turns_per_pole / area, 0.0)
    index = -np.ones(air.shape, dtype=np.int64)
    index[air] = np.arange(int(air.sum()))
    rows, cols, vals = [], [], []
    diag = np.zeros(int(air.sum()))
    for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        I, J = np.nonzero(air)
        In, Jn = I + di, J + dj
        me = index[I, J]
        axis = (In < 0) | (Jn < 0)  # across an axis: A = 0 at the face, half a cell away
        np.add.at(diag, me[axis], 2.0)
        inside = (~axis) & (In < n) & (Jn < n)
        In, Jn, me = In[inside], Jn[inside], me[inside]
        neighbour_air = air[In, Jn]
        np.add.at(diag, me[neighbour_air], 1.0)
        rows.append(me[neighbour_air])
        cols.append(index[In[neighbour_air], Jn[neighbour_air]])
        vals.append(-np.ones(int(neighbour_air.sum())))
    K = sp.csr_matrix(
        (
            np.concatenate([diag, *vals]),
            (np.concatenate([np.arange(len(diag)), *rows]), np.concatenate([np.arange(len(diag)), *cols])),
        ),
        shape=(len(diag), len(diag)),
    )
    rhs = MU0 * turn_density[air] * h * h  # unit current
    A = spla.spsolve(K.tocsc(), rhs)
    quarters = 4
    return float(quarters * g.stack_length * np.sum(A * turn_density[air]) * h * h)
