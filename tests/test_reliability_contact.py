"""Random contact problems through the kernel (docs/reliability.md, "Random contact problems").

Every problem of :mod:`railcorr.contact.problems` (seeded; problem i is reproduced by
``problem(i)``) is solved through the public API — the normal problem under force and under
prescribed approaches, the steady tangential problem, transient rolling from rest with the
active-set stepper and with the iterative solvers, and the mirror images — and must give:

* finite numbers only (no NaN, no inf);
* every solve converged within its tolerance (residual ≤ tol), or a ``ConvergenceError``
  naming its iteration count and residual (counted, not failed);
* the stepper within tolerance of the iterative solvers, step by step;
* the invariants: p ≥ 0; |F_t| ≤ μ F_n; each node's traction within its bound μ p_n (none
  outside the contact); F_n monotone in the approach; the y-mirror (η, φ and the surface
  mirrored) gives the mirrored tractions, the x-mirror the mirrored pressure.

The default suite runs the first :data:`SAMPLE` problems; the ``slow`` test runs
:data:`FULL` and prints the figures recorded in docs/reliability.md.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from railcorr import contact as rc
from railcorr.contact.problems import ContactProblem, mirror_permutation, problem
from railcorr.errors import ConvergenceError

SAMPLE = 200
FULL = 10_000
#: The solutions of two solvers (or of a problem and its mirror image), each converged to the
#: relative residual tol, may differ by the conditioning of the problem times tol: the bound is
#: DIFF_FACTOR × tol of the scale (max p_z for pressures, μ max p_z for tractions), with a floor
#: of round-off (ROUNDOFF) for the tightest tolerances. Measured worst ratios: docs/reliability.md.
DIFF_FACTOR = 100.0
ROUNDOFF = 1e-9
#: A node's traction may exceed μ p_n by round-off of the projection only.
BOUND_SLACK = 1e-9
#: Approaches of the monotonicity check, as fractions of the force-controlled approach.
APPROACHES = (0.2, 0.5, 0.8, 1.0, 1.2)


@dataclass
class Figures:
    """What one problem measured (the worst of its solves)."""

    index: int
    nodes: int = 0
    solves: int = 0
    convergence_errors: list[str] = field(default_factory=list)
    worst_residual_over_tol: float = 0.0
    worst_solver_diff_over_tol: float = 0.0  # stepper vs iterative, per scale, per tol
    worst_mirror_diff_over_tol: float = 0.0
    worst_bound_excess: float = 0.0  # max(|p_t| − μ p_n) / (μ max p_n)
    worst_force_ratio: float = 0.0  # |F_t| / (μ F_n)
    failures: list[str] = field(default_factory=list)
    seconds: float = 0.0


class _Checker:
    def __init__(self, p: ContactProblem, fig: Figures) -> None:
        self.p = p
        self.fig = fig

    def fail(self, what: str) -> None:
        self.fig.failures.append(what)

    def solve(self, what: str, fn: Any, *args: Any, **kw: Any) -> Any:
        """One solve: a result, or None after a ConvergenceError (which must name its
        iterations and residual); any other exception is a failure of the problem."""
        self.fig.solves += 1
        try:
            return fn(*args, **kw)
        except ConvergenceError as exc:
            msg = str(exc)
            if not (
                exc.iterations >= 1
                and math.isfinite(exc.residual)
                and f"{exc.iterations} iterations" in msg
                and "residual" in msg
            ):
                self.fail(f"{what}: ConvergenceError without its iterations/residual: {msg}")
            self.fig.convergence_errors.append(f"{what}: {msg}")
            return None

    def residual(self, what: str, r: float) -> None:
        tol = self.p.tol
        if not math.isfinite(r):
            self.fail(f"{what}: residual {r}")
            return
        self.fig.worst_residual_over_tol = max(self.fig.worst_residual_over_tol, r / tol)
        if r > tol:
            self.fail(f"{what}: residual {r:.3e} > tol {tol:.1e} without a ConvergenceError")

    def finite(self, what: str, **arrays: Any) -> bool:
        for name, a in arrays.items():
            if a is not None and not np.all(np.isfinite(np.asarray(a, dtype=float))):
                self.fail(f"{what}: {name} holds NaN or inf")
                return False
        return True

    def normal(self, what: str, n: rc.NormalResult) -> None:
        if not self.finite(
            what, pressure=n.pressure_Pa, gap=n.gap_m, force=n.normal_force_N, app=n.approach_m
        ):
            return
        self.residual(what, n.residual)
        if np.any(n.pressure_Pa < 0.0):
            self.fail(f"{what}: negative pressure {n.pressure_Pa.min():.3e} Pa")
        if np.any(n.pressure_Pa[~n.contact] != 0.0):
            self.fail(f"{what}: pressure outside the contact set")

    def tangential(self, what: str, n: rc.NormalResult, t: rc.TangentialResult) -> None:
        mu = self.p.friction
        if not self.finite(
            what,
            tx=t.traction_x_Pa,
            ty=t.traction_y_Pa,
            sx=t.slip_x_m,
            sy=t.slip_y_m,
            forces=[t.force_x_N, t.force_y_N, t.spin_moment_Nm],
        ):
            return
        self.residual(what, t.residual)
        pmax = float(n.pressure_Pa.max()) if n.pressure_Pa.size else 0.0
        if pmax <= 0.0:
            if np.any(t.traction_Pa != 0.0):
                self.fail(f"{what}: tractions without contact")
            return
        excess = float(np.max(t.traction_Pa - mu * n.pressure_Pa)) / (mu * pmax)
        self.fig.worst_bound_excess = max(self.fig.worst_bound_excess, excess)
        if excess > BOUND_SLACK:
            self.fail(f"{what}: a node's traction exceeds mu p_n by {excess:.3e} mu p_max")
        ratio = math.hypot(t.force_x_N, t.force_y_N) / (mu * n.normal_force_N)
        self.fig.worst_force_ratio = max(self.fig.worst_force_ratio, ratio)
        if ratio > 1.0 + BOUND_SLACK:
            self.fail(f"{what}: |F_t| = {ratio:.9f} mu F_n")

    def close(
        self, what: str, a: np.ndarray, b: np.ndarray, scale: float, kind: str = "solver"
    ) -> None:
        """|a − b| within DIFF_FACTOR × tol of ``scale`` (round-off floor)."""
        if scale <= 0.0:
            scale = 1.0
        d = float(np.max(np.abs(a - b))) / scale if a.size else 0.0
        per_tol = d / self.p.tol
        if kind == "solver":
            self.fig.worst_solver_diff_over_tol = max(self.fig.worst_solver_diff_over_tol, per_tol)
        else:
            self.fig.worst_mirror_diff_over_tol = max(self.fig.worst_mirror_diff_over_tol, per_tol)
        if d > max(DIFF_FACTOR * self.p.tol, ROUNDOFF):
            self.fail(f"{what}: differ by {d:.3e} of the scale (tol {self.p.tol:.1e})")


def _tangential_kw(p: ContactProblem) -> dict[str, Any]:
    return dict(
        friction=p.friction,
        creepage_x=p.creepage_x,
        creepage_y=p.creepage_y,
        spin_per_m=p.spin_per_m,
        scheme=p.scheme,
        tol=p.tol,
        max_iter=p.max_iter,
    )


def _roll(
    c: _Checker, p: ContactProblem, mesh: rc.ContactMesh, solver: str, tag: str
) -> list[rc.RollingStep] | None:
    """``p.steps`` transient steps from rest under force control with ``solver``."""
    roll = rc.TransientRolling(
        mesh, friction=p.friction, tol=p.tol, max_iter=p.max_iter, solver=solver, scheme=p.scheme
    )
    out = []
    for k in range(p.steps):
        h = p.height(mesh, k * mesh.element_size_m)
        st = c.solve(
            f"{tag} {solver} step {k + 1}",
            roll.step,
            h,
            normal_force_N=p.normal_force_N,
            creepage_x=p.creepage_x,
            creepage_y=p.creepage_y,
            spin_per_m=p.spin_per_m,
        )
        if st is None:
            return None
        c.normal(f"{tag} {solver} step {k + 1} normal", st.normal)
        c.tangential(f"{tag} {solver} step {k + 1}", st.normal, st.tangential)
        out.append(st)
    return out


def check_problem(p: ContactProblem) -> Figures:
    """Every check of the module docstring on problem ``p``."""
    t0 = time.perf_counter()
    fig = Figures(p.index)
    c = _Checker(p, fig)
    mesh = p.mesh()
    fig.nodes = mesh.n_nodes
    h = p.height(mesh)
    kw_n = dict(tol=p.tol, max_iter=p.max_iter)
    # --- the normal problem under force control
    n = c.solve("normal", rc.solve_normal, mesh, h, normal_force_N=p.normal_force_N, **kw_n)
    if n is None:
        fig.seconds = time.perf_counter() - t0
        return fig
    c.normal("normal", n)
    if abs(n.normal_force_N - p.normal_force_N) > 1e-6 * p.normal_force_N:
        c.fail(f"normal: force {n.normal_force_N!r} N for {p.normal_force_N!r} N")
    pmax = n.max_pressure_Pa
    # --- F_n monotone in the approach
    forces = []
    for f in APPROACHES:
        m = c.solve(f"approach {f}", rc.solve_normal, mesh, h, approach_m=f * n.approach_m, **kw_n)
        if m is None:
            break
        c.normal(f"approach {f}", m)
        forces.append(m.normal_force_N)
    for (fa, Fa), (fb, Fb) in zip(
        zip(APPROACHES, forces, strict=False),
        zip(APPROACHES[1:], forces[1:], strict=False),
        strict=False,
    ):
        if Fb < Fa - DIFF_FACTOR * p.tol * max(Fb, Fa, 1e-30):
            c.fail(f"F_n not monotone: {Fa!r} N at {fa} δ, {Fb!r} N at {fb} δ")
    if len(forces) == len(APPROACHES) and forces[APPROACHES.index(1.0)] > 0.0:
        c.close(
            "F_n(δ) = F",
            np.array([forces[APPROACHES.index(1.0)]]),
            np.array([p.normal_force_N]),
            p.normal_force_N,
        )
    # --- mirror images of the normal problem (same mesh: the area is symmetric)
    for axis, q in (("y", p.mirrored_y()), ("x", p.mirrored_x())):
        perm = mirror_permutation(mesh, axis)
        hm = q.height(mesh)
        if not np.allclose(
            hm[perm], h, rtol=0.0, atol=1e-12 * max(float(np.max(np.abs(h))), 1e-30)
        ):
            c.fail(f"{axis}-mirror: the mirrored surface is not the mirror image")
        nm = c.solve(
            f"normal {axis}-mirror",
            rc.solve_normal,
            mesh,
            hm,
            normal_force_N=p.normal_force_N,
            **kw_n,
        )
        if nm is not None:
            c.normal(f"normal {axis}-mirror", nm)
            c.close(f"pressure {axis}-mirror", nm.pressure_Pa[perm], n.pressure_Pa, pmax, "mirror")
    # --- steady rolling
    if p.rolling == "steady":
        t = c.solve("steady", rc.solve_tangential, mesh, n, steady=True, **_tangential_kw(p))
        if t is not None:
            c.tangential("steady", n, t)
            q = p.mirrored_y()
            perm = mirror_permutation(mesh, "y")
            nm = c.solve(
                "steady y-mirror normal",
                rc.solve_normal,
                mesh,
                q.height(mesh),
                normal_force_N=p.normal_force_N,
                **kw_n,
            )
            if nm is not None:
                tm = c.solve(
                    "steady y-mirror",
                    rc.solve_tangential,
                    mesh,
                    nm,
                    steady=True,
                    **_tangential_kw(q),
                )
                if tm is not None:
                    c.tangential("steady y-mirror", nm, tm)
                    s = p.friction * pmax
                    c.close(
                        "steady y-mirror p_x", tm.traction_x_Pa[perm], t.traction_x_Pa, s, "mirror"
                    )
                    c.close(
                        "steady y-mirror p_y", -tm.traction_y_Pa[perm], t.traction_y_Pa, s, "mirror"
                    )
    # --- transient rolling from rest: the stepper against the iterative solvers, the y-mirror
    a = _roll(c, p, mesh, "active-set", "transient")
    b = _roll(c, p, mesh, "iterative", "transient")
    if a is not None and b is not None:
        for k, (sa, sb) in enumerate(zip(a, b, strict=True)):
            s = max(sa.normal.max_pressure_Pa, 1e-300)
            c.close(f"step {k + 1} pressure", sa.normal.pressure_Pa, sb.normal.pressure_Pa, s)
            st = p.friction * s
            c.close(
                f"step {k + 1} p_x", sa.tangential.traction_x_Pa, sb.tangential.traction_x_Pa, st
            )
            c.close(
                f"step {k + 1} p_y", sa.tangential.traction_y_Pa, sb.tangential.traction_y_Pa, st
            )
    q = p.mirrored_y()
    m = _roll(c, q, mesh, "active-set", "transient y-mirror")
    if a is not None and m is not None:
        perm = mirror_permutation(mesh, "y")
        for k, (sa, sm) in enumerate(zip(a, m, strict=True)):
            s = max(sa.normal.max_pressure_Pa, 1e-300)
            st = p.friction * s
            c.close(
                f"step {k + 1} y-mirror pressure",
                sm.normal.pressure_Pa[perm],
                sa.normal.pressure_Pa,
                s,
                "mirror",
            )
            c.close(
                f"step {k + 1} y-mirror p_x",
                sm.tangential.traction_x_Pa[perm],
                sa.tangential.traction_x_Pa,
                st,
                "mirror",
            )
            c.close(
                f"step {k + 1} y-mirror p_y",
                -sm.tangential.traction_y_Pa[perm],
                sa.tangential.traction_y_Pa,
                st,
                "mirror",
            )
    fig.seconds = time.perf_counter() - t0
    return fig


def _run(count: int) -> dict[str, Any]:
    figs = [check_problem(problem(i)) for i in range(count)]
    failed = {f.index: f.failures for f in figs if f.failures}
    summary = {
        "problems": count,
        "solves": sum(f.solves for f in figs),
        "convergence_errors": sum(len(f.convergence_errors) for f in figs),
        "problems_with_convergence_errors": [f.index for f in figs if f.convergence_errors],
        "failed": len(failed),
        "nodes_min_max": [min(f.nodes for f in figs), max(f.nodes for f in figs)],
        "worst_residual_over_tol": max(f.worst_residual_over_tol for f in figs),
        "worst_solver_diff_over_tol": max(f.worst_solver_diff_over_tol for f in figs),
        "worst_mirror_diff_over_tol": max(f.worst_mirror_diff_over_tol for f in figs),
        "worst_bound_excess": max(f.worst_bound_excess for f in figs),
        "worst_force_ratio": max(f.worst_force_ratio for f in figs),
        "seconds": sum(f.seconds for f in figs),
        "slowest": max(figs, key=lambda f: f.seconds).index,
    }
    print("\nrandom contact problems:", json.dumps(summary))
    report = os.environ.get("RAILCORR_RELIABILITY_JSON")
    if report:
        with open(report, "w", encoding="utf-8") as fh:
            json.dump({"summary": summary, "failed": failed}, fh, indent=1)
    first = dict(list(failed.items())[:5])
    assert not failed, f"{len(failed)} problems failed (index: failures): {first}"
    return summary


def test_a_sample_of_random_contact_problems() -> None:
    _run(SAMPLE)


@pytest.mark.slow
def test_ten_thousand_random_contact_problems() -> None:
    _run(FULL)


def test_a_problem_is_reproduced_from_its_index() -> None:
    """Problem i does not depend on the problems drawn before it (SeedSequence spawn keys)."""
    later = problem(137)
    for i in range(5):
        problem(i)
    assert problem(137) == later
    assert problem(137) != problem(138)
