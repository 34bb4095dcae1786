//! Steady rolling: the stationary limit of transient steps.
use super::{
    assemble, project, scale_slip, transient_core, validate, Rolling, Scheme, TangentialResult,
};
use crate::contact::influence::{apply_tangential_at, Block, Segments};
use crate::contact::Kernel;
use crate::error::{check_array, KernelError, Result};
use crate::linalg::Anderson;

/// Steady rolling as the stationary limit of transient steps with the transport `scheme`,
/// solved inexactly: pseudo-time steps of Δx = l, each carrying the tractions of the earlier
/// pseudo-steps (the scheme's k levels; u′ of eq 8 for the paper's) and warm-started from the
/// last, each solved only to a tolerance of a tenth of the change of the previous step (inexact
/// Picard iteration; the final steps to 0.1·`tol`), the map on the k levels Anderson-
/// accelerated. The fixed point is exactly the steady solution, all levels equal:
/// S = W + Σ_{j=0..k} a_j D^{(j)} p (D^{(j)} the coefficients shifted by j nodes; the paper's
/// S = W + (D − D′) p). Converged when the natural residual of that steady problem, computed
/// on the returned tractions, is at most `tol` — checked once a step changes p by at most
/// `tol`·max g and was itself solved to `tol`. `init`: a starting traction state (default:
/// rest; all levels start from it). `max_iter` bounds the steps and the sweeps of each step;
/// `iterations` sums all sweeps; `residual` is that steady residual (S and the stick flags
/// reported are the steady ones too).
///
/// (Two direct alternatives were tried and diverge on this lattice: point Gauss–Seidel on
/// S = W + (D − D′)p with D′ implicit, and one sweep per pseudo-step with D′ lagged: a node is
/// coupled to its neighbours in the adjacent rows as strongly as to itself.)
pub fn solve_steady_pseudo_time(
    k: &Kernel,
    pz: &[f64],
    roll: &Rolling,
    init: Option<(&[f64], &[f64])>,
    scheme: Scheme,
    tol: f64,
    max_iter: usize,
) -> Result<TangentialResult> {
    validate(k, pz, roll, tol, max_iter)?;
    let n = k.mesh.n();
    if let Some((ix, iy)) = init {
        check_array("initial_tx", ix, n)?;
        check_array("initial_ty", iy, n)?;
    }
    let nl = scheme.order();
    let a = scheme.coefficients(nl);
    let gmax = pz.iter().copied().fold(0.0, f64::max) * roll.friction;
    // The pseudo-time state: the k levels (x then y per level), most recent first.
    let mut x: Vec<f64> = Vec::with_capacity(2 * n * nl);
    for _ in 0..nl {
        x.extend_from_slice(init.map_or(&vec![0.0; n][..], |p| p.0));
        x.extend_from_slice(init.map_or(&vec![0.0; n][..], |p| p.1));
    }
    let mut sweeps = 0;
    let mut change = f64::INFINITY;
    let mut inner_tol = 1e-2_f64.max(0.1 * tol);
    let g: Vec<f64> = pz.iter().map(|&v| roll.friction * v).collect();
    let mut anderson = Anderson::new(2 * n * nl, ANDERSON_DEPTH);
    let mut steady_residual = f64::INFINITY;
    let contact: Vec<bool> = pz.iter().map(|&v| v > 0.0).collect();
    // (off the contact g = 0: the projection gives zero there)
    let project_levels = |x: &mut [f64]| {
        for lv in x.chunks_mut(2 * n) {
            let (px, py) = lv.split_at_mut(n);
            for q in 0..n {
                (px[q], py[q]) = project(px[q], py[q], g[q]);
            }
        }
    };
    if init.is_some() {
        // A start that is already the solution (a converged state handed back) is returned as
        // it is: a pseudo-step solved to the first, loose inner tolerance could spoil it.
        for lv in x.chunks_mut(2 * n) {
            let (px, py) = lv.split_at_mut(n);
            for q in 0..n {
                (px[q], py[q]) = if contact[q] {
                    project(px[q], py[q], g[q])
                } else {
                    (0.0, 0.0)
                };
            }
        }
        let (px, py) = x[..2 * n].split_at(n);
        let (sx, sy, r) = steady_slip(k, roll, px, py, &contact, &g, gmax, a);
        if r <= tol {
            let mut res = assemble(k, px.to_vec(), py.to_vec(), sx, sy, &contact, &g, 0, r);
            scale_slip(&mut res, a[0]);
            return Ok(res);
        }
    }
    for _ in 0..max_iter {
        let levels: Vec<(&[f64], &[f64])> = x.chunks(2 * n).map(|lv| lv.split_at(n)).collect();
        let s = transient_core(
            k,
            pz,
            roll,
            &levels,
            Some(levels[0]),
            scheme,
            inner_tol,
            max_iter,
        )
        // Report the steady solve's totals and the caller's tolerance, not the inner step's.
        .map_err(|e| match e {
            KernelError::Convergence {
                iterations,
                residual,
                ..
            } => KernelError::Convergence {
                solver: "steady rolling (an inner transient step)".into(),
                iterations: sweeps + iterations,
                residual,
                tolerance: tol,
            },
            other => other,
        })?;
        sweeps += s.iterations;
        let (px, py) = levels[0];
        change = if gmax > 0.0 {
            (0..n)
                .map(|q| ((s.tx[q] - px[q]).powi(2) + (s.ty[q] - py[q]).powi(2)).sqrt())
                .fold(0.0, f64::max)
                / gmax
        } else {
            0.0
        };
        if change <= tol && s.residual <= tol {
            // The step's own residual is that of the transient problem from the previous
            // tractions; the steady one, all levels equal, differs by D′Δp (and was larger):
            // check it on the returned state.
            let (sx, sy, r) = steady_slip(k, roll, &s.tx, &s.ty, &contact, &g, gmax, a);
            steady_residual = r;
            if r <= tol {
                let mut res = assemble(k, s.tx, s.ty, sx, sy, &contact, &g, sweeps, r);
                scale_slip(&mut res, a[0]);
                return Ok(res);
            }
        }
        // Anderson acceleration of the pseudo-time map on the levels, (p, p_1, …, p_{k−1}) ->
        // (G(p, …), p, …, p_{k−2}), projected onto the discs.
        let mut gk: Vec<f64> = Vec::with_capacity(x.len());
        gk.extend_from_slice(&s.tx);
        gk.extend_from_slice(&s.ty);
        gk.extend_from_slice(&x[..2 * n * (nl - 1)]);
        let next = anderson.step(&x, &gk);
        x = next;
        project_levels(&mut x);
        // Lower bound kept below the upper one for any tol (clamp panics otherwise).
        inner_tol = (0.1 * change).clamp((0.1 * tol).min(1e-2), 1e-2);
    }
    Err(KernelError::Convergence {
        solver: "steady rolling (stationary limit of transient steps)".into(),
        iterations: sweeps,
        // (the steady residual where it was computed, else the last change, which bounds it
        // from below up to the inner residual)
        residual: if steady_residual.is_finite() {
            steady_residual
        } else {
            change
        },
        tolerance: tol,
    })
}

/// The steady slip at the contact nodes, divided by the scheme's a₀ (the solvers' S′, see
/// `scale_slip`): S = W + Σ_j a_j D^{(j)} p (eqs 8–11 with every earlier level equal to p;
/// D^{(j)} the coefficients j nodes ahead; the paper's S = W + (D − D′) p), and its natural
/// residual max_I |p_I − Π_I(p_I − S′_I/d)| / max g (infinite if not finite). m, dimensionless.
#[allow(clippy::too_many_arguments)]
fn steady_slip(
    k: &Kernel,
    roll: &Rolling,
    tx: &[f64],
    ty: &[f64],
    contact: &[bool],
    g: &[f64],
    gmax: f64,
    a: &[f64],
) -> (Vec<f64>, Vec<f64>, f64) {
    let mesh = &k.mesh;
    let n = mesh.n();
    let l = mesh.l;
    let d = k.tables.get(Block::B11, 0, 0);
    let segs = Segments::from_mask(mesh, contact);
    let (mut sx, mut sy) = (vec![0.0; n], vec![0.0; n]);
    let mut r: f64 = 0.0;
    let mut finite = true;
    for q in (0..n).filter(|&q| contact[q]) {
        let (mut vx, mut vy) = (
            l * (roll.creep_x - mesh.y[q] * roll.spin),
            l * (roll.creep_y + mesh.x[q] * roll.spin),
        );
        for (j, &aj) in a.iter().enumerate() {
            let (ux, uy) = apply_tangential_at(mesh, &k.tables, &segs, tx, ty, q, j as i64);
            vx += aj * ux;
            vy += aj * uy;
        }
        (sx[q], sy[q]) = (vx / a[0], vy / a[0]);
        let (px, py) = project(tx[q] - sx[q] / d, ty[q] - sy[q] / d, g[q]);
        let rq = ((tx[q] - px).powi(2) + (ty[q] - py).powi(2)).sqrt();
        finite &= rq.is_finite();
        r = r.max(rq);
    }
    let r = if !finite {
        f64::INFINITY
    } else if gmax > 0.0 {
        r / gmax
    } else {
        0.0
    };
    (sx, sy, r)
}

/// History depth of the Anderson acceleration of the steady pseudo-time iteration.
const ANDERSON_DEPTH: usize = 6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_steady_residual_is_that_of_the_steady_problem_on_the_returned_state() {
        // S = W + Σ_j a_j D^{(j)} p summed node by node from the tables (D^{(j)}: the load node
        // j elements behind the field node's material point, i.e. offset (Δi + j, Δj); the
        // paper's S = W + (D − D′) p), and its natural residual with S′ = S/a₀: the reported
        // one, and ≤ tol; the slip reported is S itself.
        use super::{project, solve_steady_pseudo_time as solve_steady, Rolling};
        use crate::{solve_normal, NormalLoad};
        let (k, h) = crate::contact::normal::tests::wheel_on_rail();
        let m = &k.mesh;
        let pz = solve_normal(&k, &h, NormalLoad::Force(100e3), None, 1e-12, 1000)
            .unwrap()
            .pressure;
        let roll = Rolling {
            creep_x: 1e-3,
            creep_y: 2e-4,
            spin: 0.3,
            friction: 0.3,
        };
        let d = k.tables.get(Block::B11, 0, 0);
        let gmax = 0.3 * pz.iter().copied().fold(0.0, f64::max);
        let c: Vec<usize> = (0..m.n()).filter(|&q| pz[q] > 0.0).collect();
        for (scheme, tol) in [
            (Scheme::Paper, 1e-4),
            (Scheme::Paper, 1e-9),
            (Scheme::Bdf3, 1e-9),
            (Scheme::Bdf2, 1e-6),
        ] {
            let a = scheme.coefficients(3);
            let r = solve_steady(&k, &pz, &roll, None, scheme, tol, 3000).unwrap();
            let mut res: f64 = 0.0;
            let mut ds: f64 = 0.0;
            for &i in &c {
                let (ii, ji) = m.index[i];
                let (mut sx, mut sy) = (
                    m.l * (roll.creep_x - m.y[i] * roll.spin),
                    m.l * (roll.creep_y + m.x[i] * roll.spin),
                );
                for &j in &c {
                    let (ij, jj) = m.index[j];
                    let (di, dj) = (ii - ij, ji - jj);
                    let dd = |b: Block| -> f64 {
                        a.iter()
                            .enumerate()
                            .map(|(s, aj)| aj * k.tables.get(b, di + s as i64, dj))
                            .sum()
                    };
                    sx += dd(Block::B11) * r.tx[j] + dd(Block::B12) * r.ty[j];
                    sy += dd(Block::B12) * r.tx[j] + dd(Block::B22) * r.ty[j];
                }
                let g = 0.3 * pz[i];
                let (px, py) = project(r.tx[i] - sx / (a[0] * d), r.ty[i] - sy / (a[0] * d), g);
                res = res.max((r.tx[i] - px).hypot(r.ty[i] - py) / gmax);
                if !r.stick[i] {
                    ds = ds.max((r.sx[i] - sx).hypot(r.sy[i] - sy) / (d * gmax));
                }
            }
            assert!(
                ds <= 1e-9,
                "{scheme:?}: reported slip off by {ds:e} d g_max"
            );
            // (the sums in another order: rounding, far below the 1e-6 tol of the next check)
            assert!(
                res <= tol * (1.0 + 1e-6),
                "tol {tol:e}: steady residual {res:e}"
            );
            assert!(
                (res - r.residual).abs() <= 1e-6 * tol,
                "tol {tol:e}: reported {:e}, recomputed {res:e}",
                r.residual
            );
            // A converged state handed back as the start is the solution: no sweep (it used
            // to take a pseudo-step, and could not succeed with max_iter = 1).
            let again = solve_steady(&k, &pz, &roll, Some((&r.tx, &r.ty)), scheme, tol, 1).unwrap();
            assert_eq!(again.iterations, 0);
            assert!(
                (again.residual - r.residual).abs() <= 1e-3 * tol,
                "{:e}",
                again.residual
            );
            // (its tractions on the bound projected once more: rounding)
            let dt = (0..m.n())
                .map(|q| (again.tx[q] - r.tx[q]).hypot(again.ty[q] - r.ty[q]))
                .fold(0.0, f64::max);
            assert!(dt <= 1e-12 * gmax, "{dt:e}");
        }
    }
}
