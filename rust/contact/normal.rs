//! The normal contact problem (paper eqs 5–7) by Polonsky & Keer's constrained conjugate
//! gradients (Wear 231 (1999) 206–219).
//!
//! Find p ≥ 0 at the inner nodes with e = D33 p + h − δ ≥ 0 and p·e = 0, for a prescribed
//! approach δ or a prescribed force Fn = A_node Σ p (eq 12), δ then being the mean of D33 p + h
//! over the contact set, or a free approach δ₀ through a series compliance c (the structures the
//! contact loads: δ = δ₀ − c Fn). The iteration is CG on the current contact set, with the
//! pressure clipped at zero and nodes that penetrate re-admitted (CG restarted) — the contact set
//! and the pressure are found together, and a warm start (the previous step's pressure) is
//! natural.
//!
//! The compliance is exact within the solve: with δ = δ₀ − c A 1ᵀp the gap is
//! e = (D33 + c A 11ᵀ) p + h − δ₀, the approach-controlled problem of the matrix D33 + c A 11ᵀ
//! (a rank-one positive addition: still symmetric positive definite), which the CG solves as it
//! is — its product D33 t + c A (1ᵀt) 1.
//!
//! **Residual** (dimensionless): r = max_I |min(p_I, e_I / d)| / max_I p_I with d = D33 at the node
//! itself (the natural residual of the complementarity problem in units of pressure): zero iff
//! p ≥ 0, e ≥ 0 and p e = 0. The solver stops when r ≤ tol.
use crate::contact::influence::{apply_many, Block, ProductKind, Segments};
use crate::contact::Kernel;
use crate::error::{check_array, check_finite, check_positive, KernelError, Result};

/// What is prescribed in the normal problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalLoad {
    /// Approach δ, m.
    Approach(f64),
    /// Total normal force Fn, N.
    Force(f64),
    /// A free approach δ₀ (m) through a series compliance c ≥ 0 (m/N): the rigid approach
    /// applied is δ = δ₀ − c Fn with Fn the solution's own normal force (the algebraic loop of a
    /// vehicle–track step). c = 0 is `Approach(δ₀)`.
    Compliant { approach: f64, compliance: f64 },
}

impl NormalLoad {
    /// Finite values; a force ≥ 0; a compliance ≥ 0.
    pub(crate) fn validate(self) -> Result<()> {
        match self {
            NormalLoad::Approach(d) => check_finite("approach_m", d),
            NormalLoad::Force(f) => {
                check_finite("normal_force_N", f)?;
                if f < 0.0 {
                    return Err(KernelError::config(
                        "normal_force_N",
                        format!("must be >= 0 (compressive), got {f}"),
                    ));
                }
                Ok(())
            }
            NormalLoad::Compliant {
                approach,
                compliance,
            } => {
                check_finite("approach_m", approach)?;
                if !(compliance.is_finite() && compliance >= 0.0) {
                    return Err(KernelError::config(
                        "compliance_m_N",
                        format!("must be a finite number >= 0, got {compliance}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// The free approach δ₀ where the approach is prescribed (with or without a compliance).
    pub(crate) fn free_approach(self) -> Option<f64> {
        match self {
            NormalLoad::Approach(d) | NormalLoad::Compliant { approach: d, .. } => Some(d),
            NormalLoad::Force(_) => None,
        }
    }

    /// c A: the compliance times the node area `area` (0 without a compliance).
    pub(crate) fn compliance_area(self, area: f64) -> f64 {
        match self {
            NormalLoad::Compliant { compliance, .. } => compliance * area,
            _ => 0.0,
        }
    }
}

/// Solution of the normal problem.
#[derive(Debug, Clone)]
pub struct NormalResult {
    pub pressure: Vec<f64>,
    pub contact: Vec<bool>,
    pub gap: Vec<f64>,
    pub approach: f64,
    pub normal_force: f64,
    pub contact_area: f64,
    pub max_pressure: f64,
    pub iterations: usize,
    pub residual: f64,
    pub touches_boundary: bool,
}

/// u = D33 p at every inner node, p non-zero only on `segs`.
fn displacement(k: &Kernel, segs: &Segments, p: &[f64], u: &mut [f64]) {
    let tab = &k.tables.data[Block::B33 as usize];
    let all: Vec<usize> = (0..u.len()).collect();
    u.copy_from_slice(&apply_many(&k.mesh, tab, &k.tables, segs, p, &all));
}

pub(crate) fn finish(
    k: &Kernel,
    p: Vec<f64>,
    gap: Vec<f64>,
    approach: f64,
    iterations: usize,
    residual: f64,
) -> NormalResult {
    let contact: Vec<bool> = p.iter().map(|&v| v > 0.0).collect();
    let nc = contact.iter().filter(|&&c| c).count();
    let a = k.mesh.node_area();
    let touches_boundary = contact
        .iter()
        .zip(&k.mesh.near_boundary)
        .any(|(&c, &b)| c && b);
    NormalResult {
        normal_force: a * p.iter().sum::<f64>(),
        max_pressure: p.iter().copied().fold(0.0, f64::max),
        contact_area: a * nc as f64,
        pressure: p,
        contact,
        gap,
        approach,
        iterations,
        residual,
        touches_boundary,
    }
}

/// Solve the normal problem for the undeformed distance `h` (N values, m, without the approach),
/// the products on the tables or by FFT as [`Kernel::product_kind`] chooses for the area.
pub fn solve_normal(
    k: &Kernel,
    h: &[f64],
    load: NormalLoad,
    initial: Option<&[f64]>,
    tol: f64,
    max_iter: usize,
) -> Result<NormalResult> {
    solve_normal_with(k, h, load, initial, tol, max_iter, k.product_kind())
}

/// [`solve_normal`] with the products of `kind`: the same iterates up to rounding.
pub fn solve_normal_with(
    k: &Kernel,
    h: &[f64],
    load: NormalLoad,
    initial: Option<&[f64]>,
    tol: f64,
    max_iter: usize,
    kind: ProductKind,
) -> Result<NormalResult> {
    let n = k.mesh.n();
    check_array("h", h, n)?;
    check_positive("tol", tol)?;
    if max_iter == 0 {
        return Err(KernelError::config("max_iter", "must be >= 1, got 0"));
    }
    if let Some(p0) = initial {
        check_array("initial_pressure", p0, n)?;
        if let Some(q) = p0.iter().position(|&v| v < 0.0) {
            return Err(KernelError::config(
                "initial_pressure",
                format!("entry {q} is negative ({}); pressures are >= 0", p0[q]),
            ));
        }
    }
    load.validate()?;
    let area = k.mesh.node_area();
    let hmin = h.iter().copied().fold(f64::INFINITY, f64::min);
    match load {
        NormalLoad::Approach(d) | NormalLoad::Compliant { approach: d, .. } => {
            if h.iter().all(|&v| v - d >= 0.0) {
                // No interpenetration anywhere: no contact, zero pressure (not an error; with a
                // compliance the force is then zero and δ = δ₀).
                let gap = h.iter().map(|&v| v - d).collect();
                return Ok(finish(k, vec![0.0; n], gap, d, 0, 0.0));
            }
        }
        NormalLoad::Force(f) => {
            if f == 0.0 {
                // Zero force: the bodies just touch at the lowest point (approach = min h).
                let gap = h.iter().map(|&v| v - hmin).collect();
                return Ok(finish(k, vec![0.0; n], gap, hmin, 0, 0.0));
            }
        }
    }
    let dself = k.tables.get(Block::B33, 0, 0);
    let force_ctrl = matches!(load, NormalLoad::Force(_));
    let target = match load {
        NormalLoad::Force(f) => f,
        _ => 0.0,
    };
    // c A of the compliance: the approach-controlled problem of D33 + c A 11ᵀ.
    let ca = load.compliance_area(area);
    let default_start = |p: &mut Vec<f64>| match load {
        // Uniform pressure over the area, scaled to the force (Polonsky & Keer's start).
        NormalLoad::Force(f) => p.iter_mut().for_each(|v| *v = f / (area * n as f64)),
        // The interpenetration, softened by the mutual loading of the nodes.
        NormalLoad::Approach(d) | NormalLoad::Compliant { approach: d, .. } => {
            let m = h.iter().filter(|&&v| v < d).count().max(1) as f64;
            for (v, &hq) in p.iter_mut().zip(h) {
                *v = (d - hq).max(0.0) / (dself * m.sqrt());
            }
        }
    };
    let mut p: Vec<f64> = vec![0.0; n];
    match initial {
        Some(p0) if p0.iter().any(|&v| v > 0.0) => {
            p.copy_from_slice(p0);
            if force_ctrl {
                let s = area * p.iter().sum::<f64>();
                // (a warm start so small that its force underflows carries no information)
                if (target / s).is_finite() {
                    p.iter_mut().for_each(|v| *v *= target / s);
                } else {
                    default_start(&mut p);
                }
            }
        }
        _ => default_start(&mut p),
    }
    let mut fw = (kind == ProductKind::Fft).then(|| k.fft.work());
    let mut u = vec![0.0; n];
    let mut e = vec![0.0; n];
    let mut t = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut g_old = 1.0;
    let mut conjugate = false;
    let mut residual = f64::INFINITY;
    let mut iterations = max_iter;
    for it in 0..max_iter {
        let mask: Vec<bool> = p.iter().map(|&v| v > 0.0).collect();
        let segs = Segments::from_mask(&k.mesh, &mask);
        match fw.as_mut() {
            Some(w) => {
                k.fft.normal(w, &p);
                for (q, v) in u.iter_mut().enumerate() {
                    *v = w.grid[0][k.fft.pos(q)];
                }
            }
            None => displacement(k, &segs, &p, &mut u),
        }
        let nc = mask.iter().filter(|&&c| c).count();
        let approach = match load.free_approach() {
            None => {
                let s: f64 = (0..n).filter(|&q| mask[q]).map(|q| u[q] + h[q]).sum();
                s / nc.max(1) as f64
            }
            Some(d) if ca == 0.0 => d,
            Some(d) => d - ca * p.iter().sum::<f64>(),
        };
        for q in 0..n {
            e[q] = u[q] + h[q] - approach;
        }
        let pmax = p.iter().copied().fold(0.0, f64::max);
        residual = if pmax > 0.0 {
            (0..n)
                .map(|q| p[q].min(e[q] / dself).abs())
                .fold(0.0, f64::max)
                / pmax
        } else {
            f64::INFINITY
        };
        if residual <= tol {
            return Ok(finish(k, p, e, approach, it, residual));
        }
        if nc == 0 {
            default_start(&mut p);
            conjugate = false;
            continue;
        }
        // Conjugate-gradient step on the contact set.
        let gg: f64 = (0..n).filter(|&q| mask[q]).map(|q| e[q] * e[q]).sum();
        let beta = if conjugate { gg / g_old } else { 0.0 };
        for q in 0..n {
            t[q] = if mask[q] { e[q] + beta * t[q] } else { 0.0 };
        }
        g_old = gg;
        let tab = &k.tables.data[Block::B33 as usize];
        let mut rbar = 0.0;
        let on: Vec<usize> = (0..n).filter(|&q| mask[q]).collect();
        let rt = match fw.as_mut() {
            Some(w) => {
                k.fft.normal(w, &t);
                on.iter().map(|&q| w.grid[0][k.fft.pos(q)]).collect()
            }
            None => apply_many(&k.mesh, tab, &k.tables, &segs, &t, &on),
        };
        for (&q, v) in on.iter().zip(rt) {
            r[q] = v;
            rbar += v;
        }
        if force_ctrl {
            rbar /= nc as f64;
            for q in 0..n {
                if mask[q] {
                    r[q] -= rbar;
                }
            }
        } else if ca != 0.0 {
            // (D33 + c A 11ᵀ) t: t is zero off the contact set
            let ct = ca * on.iter().map(|&q| t[q]).sum::<f64>();
            for &q in &on {
                r[q] += ct;
            }
        }
        let num: f64 = (0..n).filter(|&q| mask[q]).map(|q| e[q] * t[q]).sum();
        let den: f64 = (0..n).filter(|&q| mask[q]).map(|q| r[q] * t[q]).sum();
        // The CG has nothing left to do on the contact set when its gradient is far below the
        // tolerance: a warm start that is the solution on too small a set (e = 0 there to
        // rounding; the step below would be 0/0 and never admit the nodes that penetrate), or
        // one node carrying a prescribed force. Likewise a direction that rounding made
        // degenerate.
        // (norms, not their squares: those overflow for forces beyond ~1e150 N)
        let settled = gg.sqrt() <= (nc as f64).sqrt() * 1e-3 * tol * dself * pmax;
        if settled || den <= 0.0 || !den.is_finite() {
            // Restart the CG with the penetrating nodes admitted at their local stiffness.
            let was_conjugate = conjugate;
            conjugate = false;
            g_old = 1.0;
            let mut added = false;
            for q in 0..n {
                if !mask[q] && e[q] < 0.0 {
                    p[q] = -e[q] / dself;
                    added = true;
                }
            }
            if !added {
                if was_conjugate && !settled {
                    continue; // a conjugate direction spoilt by rounding: steepest descent next
                }
                iterations = it + 1;
                break; // nothing left to change: not converged (the residual says by how much)
            }
            if force_ctrl {
                let s = area * p.iter().sum::<f64>();
                p.iter_mut().for_each(|v| *v *= target / s);
            }
            continue;
        }
        let tau = num / den;
        for q in 0..n {
            if mask[q] {
                p[q] = (p[q] - tau * t[q]).max(0.0);
            }
        }
        let mut overlap = false;
        for q in 0..n {
            if p[q] == 0.0 && e[q] < 0.0 {
                p[q] = -tau.abs() * e[q];
                overlap = true;
            }
        }
        conjugate = !overlap;
        if force_ctrl {
            let s = area * p.iter().sum::<f64>();
            if s > 0.0 {
                p.iter_mut().for_each(|v| *v *= target / s);
            } else {
                default_start(&mut p);
                conjugate = false;
            }
        }
    }
    Err(KernelError::Convergence {
        solver: "normal contact (Polonsky-Keer CG)".into(),
        iterations,
        residual,
        tolerance: tol,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use faer::linalg::solvers::Solve;

    /// The paper's wheel on rail at l = 1 mm (R_x = 0.5 m, R_y = 0.3 m; 12 × 9 mm potential
    /// area, E = 210 GPa, ν = 0.28) and its undeformed distance h = x²/(2R_x) + y²/(2R_y), m.
    pub(crate) fn wheel_on_rail() -> (Kernel, Vec<f64>) {
        let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
        let m = &k.mesh;
        let h = (0..m.n())
            .map(|q| m.x[q].powi(2) / 1.0 + m.y[q].powi(2) / 0.6)
            .collect();
        (k, h)
    }

    #[test]
    fn a_warm_start_too_small_to_carry_a_force_is_replaced_by_the_default_start() {
        // Σ p0 underflows (5e-324 Pa per node): rescaling it to the force gave inf, then NaN.
        let (k, h) = wheel_on_rail();
        let m = &k.mesh;
        let cold = solve_normal(&k, &h, NormalLoad::Force(1e5), None, 1e-10, 1000).unwrap();
        let mut p0 = vec![0.0; m.n()];
        p0[m.n() / 2] = 5e-324;
        for p0 in [p0, vec![5e-324; m.n()]] {
            let r = solve_normal(&k, &h, NormalLoad::Force(1e5), Some(&p0), 1e-10, 1000).unwrap();
            assert!((r.normal_force / 1e5 - 1.0).abs() < 1e-12);
            assert!((r.max_pressure / cold.max_pressure - 1.0).abs() < 1e-8);
        }
    }

    #[test]
    fn a_warm_start_exact_on_too_small_a_contact_set_converges() {
        // What the transient stepper hands its fallback: the solution on its contact set, exact
        // to rounding (e = 0 there), with a node outside that penetrates. The CG step on the
        // set is then 0/0; the solver must admit the node, not stall (it used to restart on
        // the degenerate direction for all its iterations, keeping the warm start's residual).
        let (k, h) = wheel_on_rail();
        let m = &k.mesh;
        let f = 100e3;
        let full = solve_normal(&k, &h, NormalLoad::Force(f), None, 1e-12, 1000).unwrap();
        let d0 = full.approach;
        for (rank, by_force) in [
            (0, true),
            (1, true),
            (2, true),
            (3, true),
            (0, false),
            (2, false),
        ] {
            // Drop one of the least-loaded contact nodes; solve exactly on the others (dense
            // Cholesky, p = δ z1 − z2 with z1 = D⁻¹1, z2 = D⁻¹h; force prescribed: 1ᵀp = F/A
            // fixes δ; approach prescribed: that of the full solution).
            let mut c: Vec<usize> = (0..m.n()).filter(|&q| full.contact[q]).collect();
            c.sort_by(|&a, &b| full.pressure[a].total_cmp(&full.pressure[b]));
            let drop = c.remove(rank);
            let nc = c.len();
            let d = faer::Mat::<f64>::from_fn(nc, nc, |a, b| {
                let ((ia, ja), (ib, jb)) = (m.index[c[a]], m.index[c[b]]);
                k.tables.get(Block::B33, ia - ib, ja - jb)
            });
            let llt = d.llt(faer::Side::Lower).unwrap();
            let z1 = llt.solve(faer::Mat::<f64>::from_fn(nc, 1, |_, _| 1.0));
            let z2 = llt.solve(faer::Mat::<f64>::from_fn(nc, 1, |a, _| h[c[a]]));
            let (s1, s2): (f64, f64) = (0..nc)
                .map(|a| (z1[(a, 0)], z2[(a, 0)]))
                .fold((0.0, 0.0), |(x, y), (u, v)| (x + u, y + v));
            let (load, delta) = if by_force {
                (NormalLoad::Force(f), (f / m.node_area() + s2) / s1)
            } else {
                (NormalLoad::Approach(d0), d0)
            };
            let mut p0 = vec![0.0; m.n()];
            for (a, &q) in c.iter().enumerate() {
                p0[q] = delta * z1[(a, 0)] - z2[(a, 0)];
            }
            assert!(p0.iter().all(|&v| v >= 0.0), "the premise: p0 >= 0");
            let r = solve_normal(&k, &h, load, Some(&p0), 1e-9, 500).unwrap();
            assert!(r.contact[drop], "node {drop} must be admitted");
            let dp = (0..m.n())
                .map(|q| (r.pressure[q] - full.pressure[q]).abs())
                .fold(0.0, f64::max)
                / full.max_pressure;
            assert!(
                dp < 1e-7,
                "{load:?}, rank {rank}: {dp:e} from the cold solution"
            );
            assert!(
                r.iterations < 100,
                "rank {rank}: {} iterations",
                r.iterations
            );
        }
    }

    #[test]
    fn a_series_compliance_is_the_force_controlled_solve_at_the_force_it_finds() {
        // δ₀ = 120 µm through c = 1e-10 m/N (≈ 10 µm at 100 kN): the solution carries Fn with
        // δ + c Fn = δ₀, and the force-controlled solve at that Fn gives the same pressure and
        // approach; c = 0 is the plain approach-controlled solve, bit for bit.
        let (k, h) = wheel_on_rail();
        let tol = 1e-11;
        let (d0, c) = (1.2e-4, 1e-10);
        let load = NormalLoad::Compliant {
            approach: d0,
            compliance: c,
        };
        let r = solve_normal(&k, &h, load, None, tol, 2000).unwrap();
        assert!(
            r.residual <= tol && r.normal_force > 50e3,
            "{}",
            r.normal_force
        );
        let loop_error = (r.approach + c * r.normal_force - d0).abs() / d0;
        assert!(loop_error < 1e-12, "δ + c F − δ₀ = {loop_error:e} δ₀");
        assert!(
            d0 - r.approach > 5e-6,
            "the compliance took up {:e} m",
            d0 - r.approach
        );
        let f = solve_normal(&k, &h, NormalLoad::Force(r.normal_force), None, tol, 2000).unwrap();
        assert!(
            (f.approach - r.approach).abs() < 1e-9 * d0,
            "{} vs {}",
            f.approach,
            r.approach
        );
        let dp = (0..k.mesh.n())
            .map(|q| (f.pressure[q] - r.pressure[q]).abs())
            .fold(0.0, f64::max);
        assert!(dp < 1e-8 * r.max_pressure, "{dp:e}");
        // The gap reported is that of the effective approach.
        let dself = k.tables.get(Block::B33, 0, 0);
        for q in 0..k.mesh.n() {
            assert!((r.gap[q] - f.gap[q]).abs() < 1e-8 * dself * r.max_pressure);
        }
        let zero = NormalLoad::Compliant {
            approach: d0,
            compliance: 0.0,
        };
        let a = solve_normal(&k, &h, zero, None, tol, 2000).unwrap();
        let b = solve_normal(&k, &h, NormalLoad::Approach(d0), None, tol, 2000).unwrap();
        assert_eq!((a.pressure, a.approach), (b.pressure, b.approach));
        // No interpenetration: no force, δ = δ₀.
        let none = NormalLoad::Compliant {
            approach: -1e-6,
            compliance: c,
        };
        let n0 = solve_normal(&k, &h, none, None, tol, 10).unwrap();
        assert_eq!((n0.normal_force, n0.approach), (0.0, -1e-6));
    }

    #[test]
    fn a_bad_compliance_is_a_named_error() {
        let (k, h) = wheel_on_rail();
        for c in [-1e-10, f64::NAN, f64::INFINITY] {
            let load = NormalLoad::Compliant {
                approach: 1e-4,
                compliance: c,
            };
            let e = solve_normal(&k, &h, load, None, 1e-10, 100).unwrap_err();
            assert_eq!(e.field(), Some("compliance_m_N"), "c = {c}");
        }
        let load = NormalLoad::Compliant {
            approach: f64::NAN,
            compliance: 1e-10,
        };
        let e = solve_normal(&k, &h, load, None, 1e-10, 100).unwrap_err();
        assert_eq!(e.field(), Some("approach_m"));
    }
}
