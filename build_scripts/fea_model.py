"""2D nonlinear magnetostatic finite-element model of a 12/8 switched reluctance motor (NGSolve).

One cross-section, the full 360 deg, z-directed magnetic vector potential A (B = curl A e_z),
second-order Lagrange elements, A = 0 on the stator's outer circle (no flux outside the frame).
The steel's B-H curve enters through its energy density w(B) = int_0^B H db, so the Newton solve
minimises the magnetic energy functional; a backtracking line search on that functional keeps
the iteration convergent at any saturation. Only phase 1 is excited (its four coils, poles
alternating N-S, 90 deg apart); the other phases' coils are present as non-magnetic regions.

Per solve (rotor position x, phase current i) the model returns, per metre of stack scaled by
the stack length (the end winding and the axial fringing are ignored):
    psi   = L * int A j1 dS             (j1: phase-1 turn density per ampere, signed per coil side)
    W'    = L * int (B.H - w(B)) dS     (field co-energy; air: B^2 / (2 mu0))
    T_mst = L / (mu0 (R_s - R_r)) * int_gap r B_r B_phi dS   (Arkkio's Maxwell-stress torque)
x = 0 is the unaligned position of phase 1 (its pole axis on a rotor interpolar axis), x = S
(22.5 deg) the aligned one; the rotor turns by +x (counter-clockwise) from unaligned to aligned.

The geometry is remeshed at every rotor position (netgen's OCC kernel); `tests/test_machine_fea.py`
and docs/machine-fea.md give the validation (linear-case inductances, mesh convergence, two
independent torques, symmetry).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

MU0 = 4e-7 * math.pi


class GeometryFileError(Exception):
    """A geometry TOML that is missing a key or has a value out of range; names the key."""


@dataclass(frozen=True)
class Material:
    name: str
    source: str
    B: np.ndarray  # T, from 0, increasing
    H: np.ndarray  # A/m, from 0, increasing

    def extended(self, B_end: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
        """The curve continued beyond its last point with the vacuum slope dB/dH = mu0."""
        return np.append(self.B, B_end), np.append(self.H, self.H[-1] + (B_end - self.B[-1]) / MU0)


@dataclass(frozen=True)
class Geometry:
    """Dimensions in metres, angles in degrees (pole arcs: full arc at the air-gap surface)."""

    stator_poles: int
    rotor_poles: int
    phases: int
    stator_outer_radius: float
    stator_yoke: float
    stator_pole_arc_deg: float
    air_gap: float
    rotor_outer_radius: float
    rotor_pole_arc_deg: float
    rotor_pole_height: float
    shaft_radius: float
    stack_length: float
    turns_per_pole: int
    slot_wedge: float  # radial depth at the bore kept free of copper
    # mesh: maximum element sizes [m]
    maxh_gap: float
    maxh_iron: float
    maxh_air: float
    order: int = 2
    material: Material = field(default=None)  # type: ignore[assignment]

    @property
    def bore_radius(self) -> float:
        return self.rotor_outer_radius + self.air_gap

    @property
    def yoke_inner_radius(self) -> float:
        return self.stator_outer_radius - self.stator_yoke

    @property
    def rotor_core_radius(self) -> float:
        return self.rotor_outer_radius - self.rotor_pole_height

    @property
    def stator_pole_width(self) -> float:
        return 2.0 * self.bore_radius * math.sin(math.radians(self.stator_pole_arc_deg) / 2.0)

    @property
    def rotor_pole_width(self) -> float:
        return 2.0 * self.rotor_outer_radius * math.sin(math.radians(self.rotor_pole_arc_deg) / 2.0)

    @property
    def half_pitch_deg(self) -> float:
        return 180.0 / self.rotor_poles

    def scaled_mesh(self, factor: float) -> Geometry:
        """The same machine with every mesh size multiplied by `factor`."""
        from dataclasses import replace

        return replace(
            self, maxh_gap=self.maxh_gap * factor, maxh_iron=self.maxh_iron * factor, maxh_air=self.maxh_air * factor
        )


def _get(table: dict[str, Any], key: str, where: str, kind: type = float, positive: bool = True) -> Any:
    if key not in table:
        raise GeometryFileError(f"{where}: key '{key}' missing")
    value = table[key]
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise GeometryFileError(f"{where}: '{key}' must be a {kind.__name__}, got {value!r}")
    if positive and kind in (float, int) and not value > 0:
        raise GeometryFileError(f"{where}: '{key}' must be > 0, got {value!r}")
    return value


def load_geometry(path: str | Path) -> tuple[Geometry, dict[str, Any]]:
    """Reads a geometry TOML (see machines/fea_12_8.toml); returns the geometry and the raw dict."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise GeometryFileError(f"{path}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise GeometryFileError(f"{path}: not valid TOML: {exc}") from None
    for section in ("machine", "stator", "rotor", "winding", "material", "mesh"):
        if not isinstance(raw.get(section), dict):
            raise GeometryFileError(f"{path}: section [{section}] missing")
    m, s, r, w, mat, mesh = (raw[k] for k in ("machine", "stator", "rotor", "winding", "material", "mesh"))
    mm = 1e-3
    B = np.asarray(mat.get("B_T", []), dtype=float)
    H = np.asarray(mat.get("H_A_per_m", []), dtype=float)
    if B.ndim != 1 or B.shape != H.shape or len(B) < 3 or B[0] != 0 or H[0] != 0:
        raise GeometryFileError(f"{path}: [material] B_T and H_A_per_m: equal-length lists from 0 expected")
    if np.any(np.diff(B) <= 0) or np.any(np.diff(H) <= 0):
        raise GeometryFileError(f"{path}: [material] B_T and H_A_per_m must be strictly increasing")
    material = Material(
        name=_get(mat, "name", f"{path} [material]", str, False),
        source=_get(mat, "source", f"{path} [material]", str, False),
        B=B,
        H=H,
    )
    g = Geometry(
        stator_poles=_get(m, "stator_poles", f"{path} [machine]", int),
        rotor_poles=_get(m, "rotor_poles", f"{path} [machine]", int),
        phases=_get(m, "phases", f"{path} [machine]", int),
        stator_outer_radius=_get(s, "outer_diameter_mm", f"{path} [stator]") * mm / 2,
        stator_yoke=_get(s, "yoke_mm", f"{path} [stator]") * mm,
        stator_pole_arc_deg=_get(s, "pole_arc_deg", f"{path} [stator]"),
        air_gap=_get(r, "air_gap_mm", f"{path} [rotor]") * mm,
        rotor_outer_radius=_get(r, "outer_diameter_mm", f"{path} [rotor]") * mm / 2,
        rotor_pole_arc_deg=_get(r, "pole_arc_deg", f"{path} [rotor]"),
        rotor_pole_height=_get(r, "pole_height_mm", f"{path} [rotor]") * mm,
        shaft_radius=_get(r, "shaft_diameter_mm", f"{path} [rotor]") * mm / 2,
        stack_length=_get(m, "stack_length_mm", f"{path} [machine]") * mm,
        turns_per_pole=_get(w, "turns_per_pole", f"{path} [winding]", int),
        slot_wedge=_get(w, "slot_wedge_mm", f"{path} [winding]") * mm,
        maxh_gap=_get(mesh, "maxh_gap_mm", f"{path} [mesh]") * mm,
        maxh_iron=_get(mesh, "maxh_iron_mm", f"{path} [mesh]") * mm,
        maxh_air=_get(mesh, "maxh_air_mm", f"{path} [mesh]") * mm,
        order=_get(mesh, "order", f"{path} [mesh]", int),
        material=material,
    )
    check_geometry(g, str(path))
    return g, raw


def check_geometry(g: Geometry, where: str) -> None:
    """Refuses a cross-section that does not close (poles overlapping, yoke inside the bore...)."""
    if (g.stator_poles, g.rotor_poles, g.phases) != (12, 8, 3):
        raise GeometryFileError(
            f"{where}: this model draws a 3-phase 12/8 machine, got {g.stator_poles}/{g.rotor_poles}"
        )
    if not g.shaft_radius < g.rotor_core_radius:
        raise GeometryFileError(f"{where}: the shaft must fit inside the rotor core (rotor pole height too large)")
    if not g.bore_radius + g.slot_wedge < g.yoke_inner_radius:
        raise GeometryFileError(f"{where}: the stator yoke must lie outside the bore plus slot wedge")
    slot_pitch = 360.0 / g.stator_poles
    if not g.stator_pole_arc_deg < slot_pitch:
        raise GeometryFileError(f"{where}: stator pole arc must be below the slot pitch {slot_pitch:g} deg")
    if not g.stator_pole_arc_deg + g.rotor_pole_arc_deg < 2 * g.half_pitch_deg:
        raise GeometryFileError(
            f"{where}: stator + rotor pole arcs must stay below the rotor pitch (no overlap at x = 0)"
        )
    if g.order < 1 or g.order > 4:
        raise GeometryFileError(f"{where}: [mesh] order must be 1..4")


# ----------------------------------------------------------------------------------------------
# Cross-section


def _pole(inner: float, outer: float, width: float, angle_deg: float) -> Any:
    """A parallel-sided pole along the direction angle_deg, from `inner` to `outer` on its axis.

    Started inside the bore circle and cut by it, so the pole face is the arc of the bore."""
    from netgen.occ import Axis, WorkPlane, Z

    face = WorkPlane().MoveTo(inner, -width / 2).Rectangle(outer - inner, width).Face()
    return face.Rotate(Axis((0, 0, 0), Z), angle_deg)


def _disk(radius: float) -> Any:
    from netgen.occ import WorkPlane

    return WorkPlane().Circle(0, 0, radius).Face()


def _sector(a0_deg: float, a1_deg: float, radius: float) -> Any:
    from netgen.occ import WorkPlane

    low, high = sorted((a0_deg, a1_deg))
    wp = WorkPlane().MoveTo(0, 0)
    for a in np.radians(np.linspace(low, high, 5)):
        wp.LineTo(radius * math.cos(a), radius * math.sin(a))
    return wp.Close().Face()


def phase1_coils(g: Geometry) -> dict[str, int]:
    """Region name -> current direction (+1/-1) of phase 1's coil sides; other coils carry none."""
    return {"coil1p": 1, "coil1m": -1}


def build_mesh(g: Geometry, x_deg: float) -> Any:
    """The meshed cross-section with the rotor at phase position x [deg] (0 = unaligned)."""
    from netgen.occ import Axis, Glue, OCCGeometry, Z
    from ngsolve import Mesh

    rotor_angle = x_deg - g.half_pitch_deg  # a rotor pole axis at -S + x
    R_so, R_yi, R_s = g.stator_outer_radius, g.yoke_inner_radius, g.bore_radius
    R_r, R_rc, R_sh = g.rotor_outer_radius, g.rotor_core_radius, g.shaft_radius
    R_mid = R_r + g.air_gap / 2
    slot_pitch = 360.0 / g.stator_poles
    rotor_pitch = 360.0 / g.rotor_poles

    outer = _disk(R_so)
    outer.edges.name = "outer"
    stator_poles = [
        _pole(0.9 * R_s, R_yi + 0.25 * g.stator_yoke, g.stator_pole_width, k * slot_pitch)
        for k in range(g.stator_poles)
    ]
    stator_pole_union = stator_poles[0]
    for p in stator_poles[1:]:
        stator_pole_union = stator_pole_union + p
    stator = (outer - _disk(R_yi)) + (stator_pole_union - _disk(R_s))
    stator = stator * outer
    rotor_poles = [
        _pole(R_rc - 0.25 * g.rotor_pole_height, R_r + g.air_gap, g.rotor_pole_width, k * rotor_pitch)
        for k in range(g.rotor_poles)
    ]
    rotor = _disk(R_rc)
    for p in rotor_poles:
        rotor = rotor + p
    rotor = (rotor * _disk(R_r)) - _disk(R_sh)
    rotor = rotor.Rotate(Axis((0, 0, 0), Z), rotor_angle)
    shaft = _disk(R_sh).Rotate(Axis((0, 0, 0), Z), rotor_angle)
    rotor_air = _disk(R_r) - rotor - shaft
    gap_in = _disk(R_mid) - _disk(R_r)
    gap_out = _disk(R_s) - _disk(R_mid)
    slots = (_disk(R_yi) - _disk(R_s)) - stator_pole_union
    copper_zone = _disk(R_yi) - _disk(R_s + g.slot_wedge)

    faces = [stator, rotor, shaft, rotor_air, gap_in, gap_out]
    names = ["stator", "rotor", "shaft", "rotor_air", "gap_in", "gap_out"]
    coil_faces = []
    for k in range(g.stator_poles):
        axis = k * slot_pitch
        phase = k % g.phases  # poles k, k+3, k+6, k+9 belong to one phase
        polarity = 1 if (k // g.phases) % 2 == 0 else -1
        for side in (1, -1):  # +: counter-clockwise side of the pole
            half = _sector(axis, axis + side * slot_pitch / 2, 2 * R_so) * slots * copper_zone
            direction = polarity * side
            if phase == 0:
                name = "coil1p" if direction > 0 else "coil1m"
            else:
                name = "coil"
            coil_faces.append((half, name))
    wedges = slots - copper_zone
    for face, name in coil_faces:
        faces.append(face)
        names.append(name)
    faces.append(wedges)
    names.append("slot_air")
    for face, name in zip(faces, names):
        face.faces.name = name
        if name in ("gap_in", "gap_out"):
            face.faces.maxh = g.maxh_gap
        elif name in ("stator", "rotor"):
            face.faces.maxh = g.maxh_iron
        else:
            face.faces.maxh = g.maxh_air
    shape = Glue(faces)
    ngmesh = OCCGeometry(shape, dim=2).GenerateMesh(maxh=g.maxh_air, grading=0.25)
    return Mesh(ngmesh)


# ----------------------------------------------------------------------------------------------
# Solve


@dataclass
class Solution:
    psi: float  # Wb
    coenergy: float  # J
    torque_mst: float  # N.m
    newton_steps: int


class Problem:
    """The FE problem at one rotor position; `solve(i)` for a sequence of currents reuses the
    previous solution as the Newton start (continuation)."""

    IRON = "stator|rotor"

    def __init__(self, g: Geometry, x_deg: float, linear_mu_r: float | None = None) -> None:
        import ngsolve as ng

        self.g = g
        self.mesh = build_mesh(g, x_deg)
        mesh = self.mesh
        self.fes = ng.H1(mesh, order=g.order, dirichlet="outer")
        u = self.fes.TrialFunction()
        B_, H_ = g.material.extended()
        self._H_of_B = ng.BSpline(2, [0.0, *B_.tolist()], H_.tolist())
        w_of_B = self._H_of_B.Integrate()
        self.current = ng.Parameter(0.0)
        areas = {
            name: ng.Integrate(ng.CoefficientFunction(1.0), mesh, definedon=mesh.Materials(name))
            for name in phase1_coils(g)
        }
        # each coil side holds turns_per_pole conductors; the 4 poles' sides of one sign share a region
        sides = g.stator_poles // g.phases
        self.turn_density = mesh.MaterialCF(
            {name: sign * g.turns_per_pole * sides / areas[name] for name, sign in phase1_coils(g).items()}, default=0
        )
        self.coil_area = {k: v / sides for k, v in areas.items()}
        self.linear_mu_r = linear_mu_r
        B2 = ng.grad(u) * ng.grad(u)
        nu0 = 1.0 / MU0
        iron = mesh.Materials(self.IRON)
        air = mesh.Materials("shaft|rotor_air|gap_in|gap_out|coil1p|coil1m|coil|slot_air")
        self.a = ng.BilinearForm(self.fes, symmetric=True)
        if linear_mu_r is None:
            self.a += ng.Variation(w_of_B(ng.sqrt(B2 + 1e-16)) * ng.dx(definedon=iron))
        else:
            self.a += ng.Variation(0.5 * nu0 / linear_mu_r * B2 * ng.dx(definedon=iron))
        self.a += ng.Variation(0.5 * nu0 * B2 * ng.dx(definedon=air))
        self.a += ng.Variation(-self.current * self.turn_density * u * ng.dx)
        self.gfu = ng.GridFunction(self.fes)
        self._iron = iron
        self._air = air
        self._w = w_of_B

    def energy(self) -> float:
        return float(self.a.Energy(self.gfu.vec))

    def _newton(self, tol: float = 1e-10, max_steps: int = 50) -> int:
        import ngsolve as ng

        vec = self.gfu.vec
        res = vec.CreateVector()
        du = vec.CreateVector()
        trial = vec.CreateVector()
        freedofs = self.fes.FreeDofs()
        for step in range(1, max_steps + 1):
            self.a.AssembleLinearization(vec)
            self.a.Apply(vec, res)
            inverse = self.a.mat.Inverse(freedofs, inverse="sparsecholesky")
            du.data = inverse * res
            decrement = abs(ng.InnerProduct(du, res))  # Newton decrement^2 (energy units)
            energy = self.a.Energy(vec)
            tau = 1.0
            while True:
                trial.data = vec - tau * du
                if self.a.Energy(trial) <= energy + 1e-14 * abs(energy) or tau < 1e-6:
                    break
                tau *= 0.5
            vec.data = trial
            scale = max(abs(energy), 1e-30)
            if decrement <= tol * scale:
                return step
        raise RuntimeError(f"Newton did not converge in {max_steps} steps (decrement {decrement:.3g})")

    def solve(self, current: float) -> Solution:
        import ngsolve as ng

        self.current.Set(current)
        if current == 0.0:
            self.gfu.vec[:] = 0.0
            return Solution(0.0, 0.0, 0.0, 0)
        steps = self._newton()
        mesh, L = self.mesh, self.g.stack_length
        A = self.gfu
        psi = L * ng.Integrate(A * self.turn_density, mesh)
        gradA = ng.grad(A)
        B2 = gradA * gradA
        Bn = ng.sqrt(B2 + 1e-30)
        if self.linear_mu_r is None:
            coenergy_iron = Bn * self._H_of_B(Bn) - self._w(Bn)
        else:
            coenergy_iron = 0.5 / (MU0 * self.linear_mu_r) * B2
        coenergy = L * (
            ng.Integrate(coenergy_iron, mesh, definedon=self._iron)
            + ng.Integrate(0.5 / MU0 * B2, mesh, definedon=self._air)
        )
        # B = (dA/dy, -dA/dx); r B_r B_phi over the whole air-gap annulus (Arkkio)
        Bx, By = gradA[1], -gradA[0]
        r = ng.sqrt(ng.x * ng.x + ng.y * ng.y)
        Br = (Bx * ng.x + By * ng.y) / r
        Bphi = (-Bx * ng.y + By * ng.x) / r
        gap = mesh.Materials("gap_in|gap_out")
        stress = ng.Integrate(r * Br * Bphi, mesh, definedon=gap)
        torque = L * stress / (MU0 * self.g.air_gap)
        return Solution(float(psi), float(coenergy), float(torque), steps)


def sweep_position(
    g: Geometry, x_deg: float, currents: Sequence[float], linear_mu_r: float | None = None
) -> list[Solution]:
    """Solutions at one rotor position for increasing currents (Newton continuation)."""
    problem = Problem(g, x_deg, linear_mu_r)
    return [problem.solve(float(i)) for i in currents]
