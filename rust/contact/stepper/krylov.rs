//! The stepper's Krylov mode, for large areas: each step the normal problem by Polonsky–Keer CG
//! and the tangential one by TangCG-type conjugate gradients (`tangential/krylov.rs`), both on
//! FFT products and warm-started from the last step. The displacements D p of the last steps
//! stay on the FFT grid, where the transport of the next steps reads them ahead of each node
//! (eq 8): the history costs no product.
use super::{Level, Stepper, StepperMode};
use crate::contact::influence::Segments;
use crate::contact::normal::{solve_normal_with, NormalLoad, NormalResult};
use crate::contact::tangential::{
    assemble, finish_krylov, solve_transient, transient_cg, validate, ProductKind, Rolling,
    TangentialResult, MAX_ORDER,
};
use crate::contact::Kernel;
use crate::error::{KernelError, Result};

/// One earlier step in Krylov mode: its tractions and D p on the FFT grid (x, y; empty for a
/// step without traction).
#[derive(Debug, Clone)]
pub(super) struct GridLevel {
    tx: Vec<f64>,
    ty: Vec<f64>,
    u: [Vec<f64>; 2],
}

impl Stepper {
    /// One step in Krylov mode (see the module doc); the same results as the active-set mode
    /// to the tolerance.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step_krylov(
        &mut self,
        k: &Kernel,
        h: &[f64],
        load: NormalLoad,
        roll: &Rolling,
        tol: f64,
        max_iter: usize,
        want_gap: bool,
    ) -> Result<(NormalResult, TangentialResult)> {
        let t0 = std::time::Instant::now();
        let nr = self.normal_krylov(k, h, load, tol, max_iter, want_gap)?;
        let t1 = std::time::Instant::now();
        let pz = &nr.pressure;
        validate(k, pz, roll, tol, max_iter)?;
        let n = self.n;
        let mesh = &k.mesh;
        let contact: Vec<bool> = pz.iter().map(|&v| v > 0.0).collect();
        let g: Vec<f64> = pz.iter().map(|&v| roll.friction * v).collect();
        let clist: Vec<usize> = (0..n).filter(|&q| contact[q]).collect();
        let a = self.scheme.coefficients(self.grid_levels.len());
        let (tr, level) = if clist.is_empty() {
            let z = vec![0.0; n];
            let r = assemble(k, z.clone(), z.clone(), z.clone(), z, &contact, &g, 0, 0.0);
            (r, None)
        } else {
            // b′ = W/a₀ + Σ_j (a_j/a₀) u_{n+1−j}(x + j l), read on the grid
            let l = mesh.l;
            let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
            for &q in &clist {
                bx[q] = l * (roll.creep_x - mesh.y[q] * roll.spin) / a[0];
                by[q] = l * (roll.creep_y + mesh.x[q] * roll.spin) / a[0];
            }
            let used = (a.len() - 1).min(self.grid_levels.len());
            for (j, lv) in self.grid_levels[..used].iter().enumerate() {
                if lv.u[0].is_empty() {
                    continue;
                }
                let c = a[j + 1] / a[0];
                for &q in &clist {
                    let at = k.fft.pos(q) + j + 1;
                    bx[q] += c * lv.u[0][at];
                    by[q] += c * lv.u[1][at];
                }
            }
            // The start: the last step's tractions, extrapolated linearly from the two last
            // once there are two (the tractions evolve smoothly from step to step; measured at
            // a/20 in the start-up from rest: 38.5 products a step against 45.3 from the last
            // step's tractions alone). The CG projects the start onto the discs.
            let (sx0, sy0): (Vec<f64>, Vec<f64>) = match &self.grid_levels[..] {
                [l0, l1, ..] => (
                    (0..n).map(|q| 2.0 * l0.tx[q] - l1.tx[q]).collect(),
                    (0..n).map(|q| 2.0 * l0.ty[q] - l1.ty[q]).collect(),
                ),
                [l0] => (l0.tx.clone(), l0.ty.clone()),
                [] => (vec![0.0; n], vec![0.0; n]),
            };
            let start = (&sx0[..], &sy0[..]);
            let mut o = transient_cg(
                k,
                ProductKind::Fft,
                &clist,
                &g,
                &bx,
                &by,
                start,
                tol,
                max_iter.min(self.max_products),
            );
            self.stats.tangential_passes += o.products;
            let u = o.grid.take().unwrap_or_default();
            let cg = finish_krylov(
                k,
                o,
                &contact,
                &g,
                a[0],
                "tangential contact (conjugate gradients, stepper)",
                tol,
            );
            match cg {
                Ok(r) => (r, Some(u)),
                // Not converged within `max_iter` products: projected Gauss–Seidel from the
                // same start and history (like the active-set mode's fallback), and its
                // displacements by one product.
                Err(KernelError::Convergence { .. }) => {
                    self.stats.tangential_fallbacks += 1;
                    let hist: Vec<(&[f64], &[f64])> = self
                        .grid_levels
                        .iter()
                        .map(|lv| (&lv.tx[..], &lv.ty[..]))
                        .collect();
                    let r = solve_transient(
                        k,
                        pz,
                        roll,
                        &hist,
                        Some(start),
                        self.scheme,
                        tol,
                        max_iter,
                    )?;
                    let mut w = k.fft.work();
                    k.fft.tangential(&mut w, &r.tx, &r.ty);
                    (r, Some(w.grid))
                }
                Err(e) => return Err(e),
            }
        };
        let lv = GridLevel {
            tx: tr.tx.clone(),
            ty: tr.ty.clone(),
            u: level.unwrap_or_default(),
        };
        self.grid_levels.insert(0, lv);
        self.grid_levels
            .truncate(self.scheme.order().min(MAX_ORDER));
        self.count_step(t0, t1);
        Ok((nr, tr))
    }

    /// The normal problem of a Krylov-mode step: Polonsky–Keer CG on FFT products, started
    /// from the last step's pressure (`gap` emptied unless `want_gap`).
    pub(super) fn normal_krylov(
        &mut self,
        k: &Kernel,
        h: &[f64],
        load: NormalLoad,
        tol: f64,
        max_iter: usize,
        want_gap: bool,
    ) -> Result<NormalResult> {
        let warm = self.pressure.iter().any(|&v| v > 0.0);
        let init = warm.then(|| self.pressure.clone());
        let mut nr =
            solve_normal_with(k, h, load, init.as_deref(), tol, max_iter, ProductKind::Fft)?;
        self.stats.normal_passes += nr.iterations;
        self.pressure.copy_from_slice(&nr.pressure);
        if !want_gap {
            nr.gap = Vec::new();
        }
        Ok(nr)
    }

    /// From Krylov mode to active sets, warm: the transport's levels read off the grid, and
    /// the slip set and directions from the last tractions (slip where a traction is on its
    /// bound μ p_z); the stick set and both factors are then built by the next step's
    /// active-set passes (a cold normal solve and one stick factorisation).
    pub(super) fn hand_over_to_active_sets(&mut self, k: &Kernel, friction: f64) {
        self.mode = StepperMode::ActiveSet;
        self.levels_from_grid(k);
        if let Some(last) = self.grid_levels.first() {
            for q in 0..self.n {
                let g = friction * self.pressure[q];
                let m = last.tx[q].hypot(last.ty[q]);
                (self.dir_x[q], self.dir_y[q]) = if g > 0.0 && m >= g * (1.0 - 1e-9) {
                    (last.tx[q] / m, last.ty[q] / m)
                } else {
                    (0.0, 0.0)
                };
            }
        }
        self.grid_levels.clear();
    }

    /// The active-set mode's levels from the Krylov mode's: tractions, and D p at every node
    /// (the grid holds it everywhere, so each node counts as read).
    pub(super) fn levels_from_grid(&mut self, k: &Kernel) {
        let n = self.n;
        self.levels = self
            .grid_levels
            .iter()
            .map(|lv| {
                let known = !lv.u[0].is_empty();
                let at = |c: usize| -> Vec<f64> {
                    if known {
                        (0..n).map(|q| lv.u[c][k.fft.pos(q)]).collect()
                    } else {
                        vec![0.0; n]
                    }
                };
                let nonzero: Vec<bool> =
                    (0..n).map(|q| lv.tx[q] != 0.0 || lv.ty[q] != 0.0).collect();
                Level {
                    tx: lv.tx.clone(),
                    ty: lv.ty.clone(),
                    ux: at(0),
                    uy: at(1),
                    contact: vec![known; n],
                    segs: Segments::from_mask(&k.mesh, &nonzero),
                }
            })
            .collect();
    }
}
