"""The wheel–rail contact of one wheel in the time loop (paper §2.3; docs/interaction.md).

Each step the structures give the contact a free approach δ₀ (the approach the wheel and the
rail would have under no contact force) and the compliance c through which the contact force
acts back on it (the track's residual flexibility plus the trapezoidal rule's instantaneous
compliance of the rail and the wheel): the contact is solved with δ = δ₀ − c F_n, so the force
and the structures agree within the step. The two models:

* :class:`KalkerWheel` — the non-Hertzian, non-steady variational theory on the pyramidal
  lattice (``TransientRolling``); the undeformed distance at node I is the wheel–rail geometry
  minus the rail's running-surface height z(x_c + x_I, y_I), so the patch shifts and deforms
  over short wavelengths;
* :class:`HertzFastsimWheel` — Hertz's ellipse for the approach at the contact centre, where the
  rail height z(x_c, 0) enters the approach, and non-steady FASTSIM for the tangential problem.

Heights z are of the running surface, positive up: a crest (z > 0) increases the approach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railcorr.contact.fastsim import FastsimGrid, HertzNormal, TransientFastsim
from railcorr.contact.kernel import ContactMesh, PotentialArea, TransientRolling, hertz_for
from railcorr.contact.settings import ContactSettings
from railcorr.surface import RailSurface
from railcorr.wear.archard import WearParameters

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class ContactOutcome:
    """One wheel's contact after a step (forces on the wheel, contact frame = project x, y).

    ``wear_m``: Archard's wear depth of the step (eq 18) at the model's own points (Kalker: the
    inner lattice nodes; FASTSIM: the grid elements), or None when not asked for.
    ``pressure_centroid_m``: x of the normal force's centre relative to the contact centre (the
    patch's shift over a corrugated surface; 0 for Hertz's ellipse), from either loop.
    """

    normal_force_N: float
    force_x_N: float
    force_y_N: float
    spin_moment_Nm: float
    approach_m: float
    area_m2: float
    wear_m: FloatArray | None
    pressure_centroid_m: float | None = None


def _centroid(p: FloatArray, x: FloatArray) -> float:
    total = float(np.sum(p))
    return float(np.dot(p, x)) / total if total > 0.0 else 0.0


class SurfaceSampler:
    """Heights of a rail surface at fixed offsets (x_I, y_I) from a contact centre on the rail
    mesh (bilinear, periodic in x); the stencil is computed once."""

    def __init__(self, surface: RailSurface, dx_m: FloatArray, dy_m: FloatArray) -> None:
        self.nx = surface.nx
        o = np.asarray(dx_m, dtype=float) / surface.spacing_m
        i0 = np.floor(o + 1e-9)
        self._wx = np.where(np.abs(o - i0) < 1e-9, 0.0, o - i0)
        self._i0 = i0.astype(np.int64)
        j0, j1, u = surface._lateral(np.asarray(dy_m, dtype=float))
        self._r0 = j0 * self.nx
        self._r1 = j1 * self.nx
        self._wy = u

    def heights(self, z_flat: FloatArray, ic: int) -> FloatArray:
        """z at the offsets for a centre at rail node ``ic`` (``z_flat`` = z_m.ravel())."""
        nx = self.nx
        i0 = (self._i0 + ic) % nx
        i1 = (i0 + 1) % nx
        wx, wy = self._wx, self._wy
        row0 = (1.0 - wx) * z_flat[self._r0 + i0] + wx * z_flat[self._r0 + i1]
        row1 = (1.0 - wx) * z_flat[self._r1 + i0] + wx * z_flat[self._r1 + i1]
        return np.asarray((1.0 - wy) * row0 + wy * row1)


def centre_height(surface: RailSurface, z_centre: FloatArray, x_m: float) -> float:
    """z(x, 0) from the centre-line profile ``z_centre`` (linear in x, periodic)."""
    s = x_m / surface.spacing_m
    i0 = math.floor(s)
    t = s - i0
    nx = surface.nx
    return float((1.0 - t) * z_centre[i0 % nx] + t * z_centre[(i0 + 1) % nx])


class KalkerWheel:
    """Kalker's variational theory on the paper's pyramidal lattice, one element side per step."""

    model = "kalker"

    def __init__(
        self,
        settings: ContactSettings,
        static_force_N: float,
        wear: WearParameters,
    ) -> None:
        self.settings = settings
        hz = hertz_for(settings.geometry, settings.material, normal_force_N=static_force_N)
        area = PotentialArea.from_hertz(settings.element_size_m, hz, margin=settings.margin)
        self.mesh = ContactMesh(area, settings.material)
        m = self.mesh
        geo = settings.geometry
        self._h_geo = m.x**2 / (2.0 * geo.curvature_radius_x_m) + m.y**2 / (
            2.0 * geo.curvature_radius_y_m
        )
        self.rolling = TransientRolling(
            m,
            friction=settings.friction,
            tol=settings.tolerance,
            max_iter=settings.max_iterations,
            compute_gap=False,
            scheme=settings.scheme,
            rolling=settings.rolling,
        )
        self._kw = wear.coefficient_per_Pa
        self._sampler: SurfaceSampler | None = None
        self._surface: RailSurface | None = None

    def attach(self, surface: RailSurface) -> None:
        """Roll on ``surface`` from now on (a new passage's surface)."""
        if self._surface is None or self._surface.z_m.shape != surface.z_m.shape:
            self._sampler = SurfaceSampler(surface, self.mesh.x, self.mesh.y)
        self._surface = surface
        self._z = surface.z_m.ravel()

    def undeformed_distance(self, ic: int) -> FloatArray:
        """h at the nodes for the centre at rail node ``ic``: geometry − rail height."""
        assert self._sampler is not None, "attach a rail surface first"
        return self._h_geo - self._sampler.heights(self._z, ic)

    def reset(self) -> None:
        self.rolling.reset()

    def mark(self) -> None:
        """Remembers the contact's state, so that the next step can be retaken (:meth:`rewind`)."""
        self.rolling.mark()

    def rewind(self) -> None:
        """Back to the state of the last :meth:`mark`."""
        self.rolling.rewind()

    def semi_axis_x_m(self, normal_force_N: float) -> float:
        """Hertz's semi-axis along x for the force (sizes the pre-roll)."""
        s = self.settings
        return hertz_for(s.geometry, s.material, normal_force_N=normal_force_N).semi_axis_x_m

    def step(
        self,
        ic: int,
        x_m: float,
        *,
        approach_m: float | None,
        compliance_m_N: float = 0.0,
        normal_force_N: float | None = None,
        creepage_x: float,
        creepage_y: float,
        spin_per_m: float,
        want_wear: bool,
    ) -> ContactOutcome:
        """Roll one element side at rail node ``ic`` (x_m its position, unused here)."""
        h = self.undeformed_distance(ic)
        if normal_force_N is not None:
            st = self.rolling.step(
                h,
                normal_force_N=normal_force_N,
                creepage_x=creepage_x,
                creepage_y=creepage_y,
                spin_per_m=spin_per_m,
            )
        else:
            st = self.rolling.step(
                h,
                approach_m=approach_m,
                compliance_m_N=compliance_m_N,
                creepage_x=creepage_x,
                creepage_y=creepage_y,
                spin_per_m=spin_per_m,
            )
        nr, tr = st.normal, st.tangential
        wear = None
        if want_wear:
            wear = self._kw * nr.pressure_Pa * np.hypot(tr.slip_x_m, tr.slip_y_m)  # eq 18
        return ContactOutcome(
            normal_force_N=nr.normal_force_N,
            force_x_N=tr.force_x_N,
            force_y_N=tr.force_y_N,
            spin_moment_Nm=tr.spin_moment_Nm,
            approach_m=nr.approach_m,
            area_m2=nr.node_contact_area_m2,
            wear_m=wear,
            pressure_centroid_m=_centroid(nr.pressure_Pa, self.mesh.x),
        )


class HertzFastsimWheel:
    """Hertz for the approach at the contact centre + non-steady FASTSIM on a strip grid."""

    model = "hertz-fastsim"

    def __init__(
        self,
        settings: ContactSettings,
        static_force_N: float,
        wear: WearParameters,
        step_m: float,
    ) -> None:
        self.settings = settings
        self.hertz = HertzNormal(settings.geometry, settings.material)
        st = self.hertz.state(static_force_N)
        self.grid = FastsimGrid.around(
            step_m,
            st.semi_axis_x_m,
            st.semi_axis_y_m,
            settings.fastsim_strips,
            max(settings.margin, 1.3),
        )
        self.fastsim = TransientFastsim(
            self.grid,
            settings.material,
            settings.friction,
            settings.scheme,
            ratio_ab=st.semi_axis_x_m / st.semi_axis_y_m,
        )
        self._kw = wear.coefficient_per_Pa
        self._surface: RailSurface | None = None

    def attach(self, surface: RailSurface) -> None:
        self._surface = surface
        self._z_centre = surface.profile(0.0)

    def reset(self) -> None:
        self.fastsim.reset()

    def mark(self) -> None:
        """Remembers the contact's state, so that the next step can be retaken (:meth:`rewind`)."""
        self.fastsim.mark()

    def rewind(self) -> None:
        """Back to the state of the last :meth:`mark`."""
        self.fastsim.rewind()

    def semi_axis_x_m(self, normal_force_N: float) -> float:
        """Hertz's semi-axis along x for the force (sizes the pre-roll)."""
        return self.hertz.state(normal_force_N).semi_axis_x_m

    def centre_height(self, x_m: float) -> float:
        assert self._surface is not None, "attach a rail surface first"
        return centre_height(self._surface, self._z_centre, x_m)

    def step(
        self,
        ic: int,
        x_m: float,
        *,
        approach_m: float | None,
        compliance_m_N: float = 0.0,
        normal_force_N: float | None = None,
        creepage_x: float,
        creepage_y: float,
        spin_per_m: float,
        want_wear: bool,
    ) -> ContactOutcome:
        """One step at position x_m (the rail height at the centre adds to the approach)."""
        z_c = self.centre_height(x_m)
        if normal_force_N is not None:
            hz = self.hertz.state(normal_force_N)
        else:
            assert approach_m is not None
            hz = self.hertz.solve(approach_m + z_c, compliance_m_N)
        fs = self.fastsim.step(
            hz, creepage_x=creepage_x, creepage_y=creepage_y, spin_per_m=spin_per_m
        )
        wear = self._kw * fs.pressure_Pa * fs.slip_m if want_wear else None  # eq 18
        return ContactOutcome(
            normal_force_N=hz.normal_force_N,
            force_x_N=fs.force_x_N,
            force_y_N=fs.force_y_N,
            spin_moment_Nm=fs.spin_moment_Nm,
            # the rigid approach of the nominal surfaces (the rail height is not part of it)
            approach_m=hz.approach_m - z_c,
            area_m2=hz.area_m2,
            wear_m=wear,
            pressure_centroid_m=0.0,  # Hertz's ellipse sits at the contact centre
        )
