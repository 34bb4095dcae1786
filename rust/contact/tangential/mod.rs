//! The tangential contact problem (paper eqs 8–11): one transient step, and steady rolling as
//! its stationary limit.
//!
//! With the pressure p_z known (identical materials: decoupled), find tangential tractions p_I in
//! the discs |p_I| ≤ g_I = μ p_zI such that, with the local shift (eq 8)
//! S_I = W_I + (D p)_I − u′_I,
//! S_I = 0 where |p_I| < g_I (stick) and p_I = −g_I S_I/|S_I| where S_I ≠ 0 (slip, eq 11).
//! W is the rigid shift of eq 9 over Δx = l; u′_I is the displacement, at the previous time, of
//! the material particle now at node I: it was one node further in +x, so
//! u′_I = Σ_J D(x_I + l − x_J) p_prev,J — the shifted coefficients, exact on the lattice.
//!
//! These are the optimality conditions of the convex problem
//! min ½ pᵀDp + (W − u′)ᵀp over the product of discs (D symmetric positive definite), solved by
//! projected block Gauss–Seidel (Vollebregt's ConvexGS): on the lattice
//! the 2×2 self-block is d·I (hexagonal symmetry: D11 = D22, D12 = 0 at the node), so the exact
//! block minimisation is the projection of −(S_I − d p_I)/d onto the disc. Nodes are swept row by
//! row from the leading edge (+x) to the trailing edge, the direction in which information
//! travels with the material.
//!
//! **Residual** (dimensionless): r = max_I |p_I − Π_I(p_I − S_I/d)| / max_I g_I, the natural
//! residual of the variational inequality (zero iff eq 11 holds), Π_I the projection onto disc I.
//!
//! * [`transient`]: one step, from the tractions of the previous step;
//! * [`steady`]: steady rolling, the stationary limit of those steps.
mod krylov;
mod scheme;
mod steady;
mod transient;

pub use krylov::ProductKind;
pub(crate) use krylov::{steady_gmres, transient_cg, KrylovOutcome};
pub use scheme::{Scheme, MAX_ORDER};
pub use steady::solve_steady_pseudo_time;
pub use transient::solve_transient;
pub(crate) use transient::transient_core;
pub use transient::History;

use crate::contact::influence::Block;
use crate::contact::Kernel;
use crate::error::{check_array, check_finite, check_positive, KernelError, Result};

/// Rolling data of a tangential solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rolling {
    /// Longitudinal creepage ξ.
    pub creep_x: f64,
    /// Lateral creepage η.
    pub creep_y: f64,
    /// Spin φ, 1/m.
    pub spin: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
}

/// Solution of the tangential problem.
#[derive(Debug, Clone)]
pub struct TangentialResult {
    pub tx: Vec<f64>,
    pub ty: Vec<f64>,
    pub sx: Vec<f64>,
    pub sy: Vec<f64>,
    pub stick: Vec<bool>,
    pub force_x: f64,
    pub force_y: f64,
    pub spin_moment: f64,
    pub stick_fraction: f64,
    pub iterations: usize,
    pub residual: f64,
}

pub(crate) fn project(px: f64, py: f64, g: f64) -> (f64, f64) {
    // hypot: no overflow for huge tractions (a silent inf would pass the convergence test).
    let m = px.hypot(py);
    if m <= g {
        (px, py)
    } else if m > 0.0 {
        // (g / m first: px·g overflows for |p|·g > 1.8e308)
        (px * (g / m), py * (g / m))
    } else {
        (0.0, 0.0)
    }
}

pub(crate) fn validate(
    k: &Kernel,
    pz: &[f64],
    roll: &Rolling,
    tol: f64,
    max_iter: usize,
) -> Result<()> {
    let n = k.mesh.n();
    check_array("pressure", pz, n)?;
    if let Some(q) = pz.iter().position(|&v| v < 0.0) {
        return Err(KernelError::config(
            "pressure",
            format!("entry {q} is negative ({}); pressures are >= 0", pz[q]),
        ));
    }
    validate_rolling(roll)?;
    // (an infinite traction bound would make every relative change zero: "converged" at once)
    let pmax = pz.iter().copied().fold(0.0, f64::max);
    if !(roll.friction * pmax).is_finite() {
        return Err(KernelError::config(
            "friction",
            format!(
                "the traction bound mu * p_max = {} * {pmax} is not finite; for full stick \
                 use a large but finite coefficient",
                roll.friction
            ),
        ));
    }
    check_positive("tol", tol)?;
    if max_iter == 0 {
        return Err(KernelError::config("max_iter", "must be >= 1, got 0"));
    }
    Ok(())
}

/// Creepages and spin finite, friction coefficient > 0.
pub(crate) fn validate_rolling(roll: &Rolling) -> Result<()> {
    check_finite("creepage_x", roll.creep_x)?;
    check_finite("creepage_y", roll.creep_y)?;
    check_finite("spin_per_m", roll.spin)?;
    check_positive("friction", roll.friction)
}

/// The local shift reported, S = a₀ S′: the solvers work with S′ = S/a₀ (the BDF scheme's
/// leading coefficient divided out, so that the step is the paper's problem with the matrix D,
/// S′ = W/a₀ + D p + Σ_j (a_j/a₀) u_{n+1−j}(x + j l)); the stick/slip conditions are the same for
/// S and S′.
pub(crate) fn scale_slip(r: &mut TangentialResult, a0: f64) {
    if a0 != 1.0 {
        r.sx.iter_mut()
            .chain(r.sy.iter_mut())
            .for_each(|v| *v *= a0);
    }
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn assemble(
    k: &Kernel,
    tx: Vec<f64>,
    ty: Vec<f64>,
    mut sx: Vec<f64>,
    mut sy: Vec<f64>,
    contact: &[bool],
    g: &[f64],
    iterations: usize,
    residual: f64,
) -> TangentialResult {
    let mesh = &k.mesh;
    let a = mesh.node_area();
    let n = mesh.n();
    // Slip where the trial traction p − S/d lies outside the traction bound (its projection
    // moves it): at the solution exactly the nodes with S = −λ p, λ > 0 (eq 11), and the
    // solvers' own test. Not |p| < g alone: within the tolerance a node may sit just inside
    // its bound with a large slip antiparallel to p (the natural residual is then g − |p|),
    // and calling it stick would drop its slip, and its wear. In stick S is zero to the
    // tolerance; it is reported as exactly zero.
    let d = k.tables.get(Block::B11, 0, 0);
    let stick: Vec<bool> = (0..n)
        .map(|q| {
            let (vx, vy) = (tx[q] - sx[q] / d, ty[q] - sy[q] / d);
            // (squares, not hypot, on this hot path: both are ~1e18 at most)
            contact[q] && vx * vx + vy * vy <= (g[q] * (1.0 + 1e-9)).powi(2)
        })
        .collect();
    for q in 0..n {
        if stick[q] || !contact[q] {
            sx[q] = 0.0;
            sy[q] = 0.0;
        }
    }
    let nc = contact.iter().filter(|&&c| c).count();
    let ns = stick.iter().filter(|&&s| s).count();
    TangentialResult {
        force_x: a * tx.iter().sum::<f64>(),
        force_y: a * ty.iter().sum::<f64>(),
        spin_moment: a
            * (0..n)
                .map(|q| mesh.x[q] * ty[q] - mesh.y[q] * tx[q])
                .sum::<f64>(),
        stick_fraction: if nc > 0 { ns as f64 / nc as f64 } else { 0.0 },
        tx,
        ty,
        sx,
        sy,
        stick,
        iterations,
        residual,
    }
}

/// One transient step like [`solve_transient`], solved by TangCG-type conjugate gradients on
/// FFT or table products (`krylov.rs`) instead of Gauss–Seidel: the same problem, the same
/// natural residual. `max_iter` bounds the products.
#[allow(clippy::too_many_arguments)]
pub fn solve_transient_krylov(
    k: &Kernel,
    pz: &[f64],
    roll: &Rolling,
    history: &History<'_>,
    init: Option<(&[f64], &[f64])>,
    scheme: Scheme,
    tol: f64,
    max_iter: usize,
    kind: ProductKind,
) -> Result<TangentialResult> {
    validate(k, pz, roll, tol, max_iter)?;
    let n = k.mesh.n();
    check_history(n, history)?;
    if let Some((x, y)) = init {
        check_array("initial_tx", x, n)?;
        check_array("initial_ty", y, n)?;
    }
    let contact: Vec<bool> = pz.iter().map(|&v| v > 0.0).collect();
    let g: Vec<f64> = pz.iter().map(|&v| roll.friction * v).collect();
    let clist: Vec<usize> = (0..n).filter(|&q| contact[q]).collect();
    if clist.is_empty() {
        let z = vec![0.0; n];
        return Ok(assemble(
            k,
            z.clone(),
            z.clone(),
            z.clone(),
            z,
            &contact,
            &g,
            0,
            0.0,
        ));
    }
    let a = scheme.coefficients(history.len());
    let used = &history[..(a.len() - 1).min(history.len())];
    let (bx, by) = match kind {
        ProductKind::Fft => krylov::carried_rhs_fft(k, roll, &contact, used, a),
        ProductKind::Tables => transient::carried_rhs(k, roll, &contact, used, a),
    };
    let zero = vec![0.0; n];
    let start = init.or(history.first().copied()).unwrap_or((&zero, &zero));
    let o = transient_cg(k, kind, &clist, &g, &bx, &by, start, tol, max_iter);
    finish_krylov(
        k,
        o,
        &contact,
        &g,
        a[0],
        "tangential contact (conjugate gradients)",
        tol,
    )
}

/// Steady rolling, S = W + Σ_j a_j D^{(j)} p (the stationary limit of the transient steps):
/// active-set Newton steps with GMRES on FFT products ([`solve_steady_krylov`]), and the
/// pseudo-time solver ([`solve_steady_pseudo_time`]) only if those do not converge within
/// `max_iter` products. The Newton–GMRES solve took 1/18 to 1/34 of the pseudo-time solver's
/// time at a/5 … a/20 and the FFT products no more than the tables at any size from 179 nodes
/// (docs/benchmarks.md, "CONTACT-class solvers"). The result meets the same steady natural
/// residual; `iterations` counts the products (or, after a fallback, the sweeps).
pub fn solve_steady(
    k: &Kernel,
    pz: &[f64],
    roll: &Rolling,
    init: Option<(&[f64], &[f64])>,
    scheme: Scheme,
    tol: f64,
    max_iter: usize,
) -> Result<TangentialResult> {
    match solve_steady_krylov(k, pz, roll, init, scheme, tol, max_iter, ProductKind::Fft) {
        Err(KernelError::Convergence { .. }) => {
            solve_steady_pseudo_time(k, pz, roll, init, scheme, tol, max_iter)
        }
        r => r,
    }
}

/// Steady rolling like [`solve_steady`] (the same fixed point S = W + Σ_j a_j D^{(j)} p, the same
/// steady natural residual), solved by active-set Newton steps with GMRES on FFT or table
/// products (`krylov.rs`). `max_iter` bounds the products.
#[allow(clippy::too_many_arguments)]
pub fn solve_steady_krylov(
    k: &Kernel,
    pz: &[f64],
    roll: &Rolling,
    init: Option<(&[f64], &[f64])>,
    scheme: Scheme,
    tol: f64,
    max_iter: usize,
    kind: ProductKind,
) -> Result<TangentialResult> {
    validate(k, pz, roll, tol, max_iter)?;
    let mesh = &k.mesh;
    let n = mesh.n();
    if let Some((x, y)) = init {
        check_array("initial_tx", x, n)?;
        check_array("initial_ty", y, n)?;
    }
    let contact: Vec<bool> = pz.iter().map(|&v| v > 0.0).collect();
    let g: Vec<f64> = pz.iter().map(|&v| roll.friction * v).collect();
    let clist: Vec<usize> = (0..n).filter(|&q| contact[q]).collect();
    let a = scheme.coefficients(scheme.order());
    if clist.is_empty() {
        let z = vec![0.0; n];
        return Ok(assemble(
            k,
            z.clone(),
            z.clone(),
            z.clone(),
            z,
            &contact,
            &g,
            0,
            0.0,
        ));
    }
    let l = mesh.l;
    let (mut wx, mut wy) = (vec![0.0; n], vec![0.0; n]);
    for &q in &clist {
        wx[q] = l * (roll.creep_x - mesh.y[q] * roll.spin) / a[0];
        wy[q] = l * (roll.creep_y + mesh.x[q] * roll.spin) / a[0];
    }
    let c: Vec<f64> = a.iter().map(|v| v / a[0]).collect();
    let guess = if init.is_none() {
        Some(strip_guess(k, &clist, &g, &wx, &wy, &c))
    } else {
        None
    };
    let start = init.unwrap_or_else(|| {
        let (x, y) = guess.as_ref().expect("the guess");
        (&x[..], &y[..])
    });
    let o = steady_gmres(
        k,
        kind,
        &clist,
        &g,
        &wx,
        &wy,
        &c,
        start,
        tol,
        max_iter,
        STEADY_RESTART,
    );
    finish_krylov(
        k,
        o,
        &contact,
        &g,
        a[0],
        "steady rolling (Newton-GMRES)",
        tol,
    )
}

/// A start for steady rolling from rest: the simplified theory (Kalker's FASTSIM) on the lattice
/// rows, S′ = W′ + L Σ_j c_j p(x + j l) with the local flexibility L = 8a/(3 G C₁₁) (a the
/// half-length of the patch in x, C₁₁ ≈ 4.5): each row marched from the leading edge, the stick
/// traction p = −W′/L − Σ_{j≥1} c_j p(x + j l), projected onto the disc. It places the stick and
/// slip zones about where they are, which saves the Newton iteration most of its set changes.
fn strip_guess(
    k: &Kernel,
    clist: &[usize],
    g: &[f64],
    wx: &[f64],
    wy: &[f64],
    c: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let mesh = &k.mesh;
    let n = mesh.n();
    let (xmin, xmax) = clist
        .iter()
        .map(|&q| mesh.x[q])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let half = 0.5 * (xmax - xmin + mesh.l);
    let flex = 8.0 * half / (3.0 * k.shear_modulus * 4.5);
    let (mut px, mut py) = (vec![0.0; n], vec![0.0; n]);
    let mut in_c = vec![false; n];
    for &q in clist {
        in_c[q] = true;
    }
    for row in &mesh.rows {
        for m in (0..row.n).rev() {
            let q = row.start + m;
            if !in_c[q] {
                continue;
            }
            let (mut vx, mut vy) = (-wx[q] / flex, -wy[q] / flex);
            for (s, &cs) in c.iter().enumerate().skip(1) {
                if m + s < row.n {
                    vx -= cs * px[q + s];
                    vy -= cs * py[q + s];
                }
            }
            (px[q], py[q]) = project(vx, vy, g[q]);
        }
    }
    (px, py)
}

/// Krylov dimension of the steady solver's GMRES between two checks of the sets.
const STEADY_RESTART: usize = 30;

fn check_history(n: usize, history: &History<'_>) -> Result<()> {
    if history.len() > MAX_ORDER {
        return Err(KernelError::config(
            "older_tx",
            format!(
                "at most {} older steps (BDF3 reads the last {MAX_ORDER}), got {}",
                MAX_ORDER - 1,
                history.len() - 1
            ),
        ));
    }
    for (j, &(x, y)) in history.iter().enumerate() {
        let (nx, ny) = if j == 0 {
            ("previous_tx".to_string(), "previous_ty".to_string())
        } else {
            (
                format!("older_tx[{}]", j - 1),
                format!("older_ty[{}]", j - 1),
            )
        };
        check_array(&nx, x, n)?;
        check_array(&ny, y, n)?;
    }
    Ok(())
}

pub(crate) fn finish_krylov(
    k: &Kernel,
    o: KrylovOutcome,
    contact: &[bool],
    g: &[f64],
    a0: f64,
    solver: &str,
    tol: f64,
) -> Result<TangentialResult> {
    let finite =
        o.tx.iter()
            .chain(&o.ty)
            .chain(&o.sx)
            .chain(&o.sy)
            .all(|v| v.is_finite());
    if !o.converged || !finite {
        return Err(KernelError::Convergence {
            solver: solver.into(),
            iterations: o.products,
            residual: if finite { o.residual } else { f64::NAN },
            tolerance: tol,
        });
    }
    let mut r = assemble(
        k, o.tx, o.ty, o.sx, o.sy, contact, g, o.products, o.residual,
    );
    scale_slip(&mut r, a0);
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::assemble;
    use crate::contact::influence::Block;
    use crate::contact::Kernel;

    #[test]
    fn stick_and_slip_are_told_by_the_trial_traction() {
        // Four contact nodes with g = 1 (traction bound), d the self-coefficient:
        //   0: |p| = g (1 − 1e-4), S = 3 d g antiparallel to p: slips (within tol 1e-4 of its
        //      bound; by |p| < g alone it would be called stick and lose its slip);
        //   1: |p| = g/2, S = 1e-12 d g: sticks, its S reported as zero;
        //   2: |p| = g, S = 0.5 d g antiparallel: slips;
        //   3: |p| = g, S = 0 (a stick traction put on its bound): sticks.
        let k = Kernel::new(2e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
        let n = k.mesh.n();
        let d = k.tables.get(Block::B11, 0, 0);
        let (c, sn) = (0.6f64, 0.8f64); // a direction
        let mut tx = vec![0.0; n];
        let mut ty = vec![0.0; n];
        let mut sx = vec![0.0; n];
        let mut sy = vec![0.0; n];
        let mut contact = vec![false; n];
        let mut g = vec![0.0; n];
        let nodes = [(1.0 - 1e-4, -3.0), (0.5, 1e-12), (1.0, -0.5), (1.0, 0.0)];
        for (q, &(m, s)) in nodes.iter().enumerate() {
            (tx[q], ty[q]) = (m * c, m * sn);
            (sx[q], sy[q]) = (s * d * c, s * d * sn);
            contact[q] = true;
            g[q] = 1.0;
        }
        let r = assemble(&k, tx, ty, sx, sy, &contact, &g, 1, 1e-4);
        assert_eq!(&r.stick[..4], &[false, true, false, true]);
        assert!(
            (r.sx[0] + 3.0 * d * c).abs() < 1e-12 * d,
            "slip kept at node 0"
        );
        assert_eq!((r.sx[1], r.sy[1], r.sx[3], r.sy[3]), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(r.stick_fraction, 0.5);
    }
}
