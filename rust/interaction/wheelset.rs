//! The wheelset in the loop (`WheelsetDynamics` with its `Newmark`): M q̈ + C q̇ + K q = f₀ + B F,
//! advanced by the trapezoidal rule; the contact points' displacements u = Φ q and the convective
//! velocity ΩΦ_θ q (zero for the rigid model). The coordinates are numbered in the propagator's
//! internal order (its blocks consecutive; `Passage.ws_blocks`): q_const, the rows of S_w⁻¹ B
//! and the columns of Φ, ΩΦ_θ come permuted alike.
use super::dense::Dense;
use super::newmark::Newmark;
use crate::error::{KernelError, Result};

#[derive(Debug, Clone)]
pub struct WheelsetData {
    pub nm: Newmark,
    /// S_w⁻¹ (f₀ + balancing loads): the constant loads' share of every step (n).
    pub q_const: Vec<f64>,
    /// S_w⁻¹ B (n × 6): new coordinates per unit contact force.
    pub uw: Dense,
    /// Φ S_w⁻¹ B (6 × 6): contact displacements per unit contact force.
    pub cw: Dense,
    /// Φ and ΩΦ_θ at the contact points (6 × n).
    pub phi: Dense,
    pub phi_conv: Dense,
}

impl WheelsetData {
    pub fn validate(&self) -> Result<()> {
        let n = self.nm.n;
        let bad = |f: &str, what: String| Err(KernelError::config(f, what));
        if self.q_const.len() != n {
            return bad("wheelset.q_const", format!("expected {n} entries"));
        }
        if self.uw.rows != n || self.uw.cols != 6 {
            return bad("wheelset.Uw", format!("expected {n} x 6"));
        }
        if self.cw.rows != 6 || self.cw.cols != 6 {
            return bad("wheelset.Cw", "expected 6 x 6".into());
        }
        for (f, m) in [
            ("wheelset.Phi", &self.phi),
            ("wheelset.Phi_conv", &self.phi_conv),
        ] {
            if m.rows != 6 || m.cols != n {
                return bad(f, format!("expected 6 x {n}"));
            }
        }
        Ok(())
    }

    /// q* = P [q; q̇; q̈] + q_const.
    pub fn predict(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], out: &mut [f64]) {
        self.nm.predict(q, qd, qdd, out);
        for (o, c) in out.iter_mut().zip(&self.q_const) {
            *o += c;
        }
    }

    /// out = base + S_w⁻¹ B F.
    pub fn respond(&self, base: &[f64], f: &[f64; 6], out: &mut [f64]) {
        self.uw.mul_vec(f, out);
        for (o, b) in out.iter_mut().zip(base) {
            *o += b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::newmark::tests::propagator;
    use super::*;

    #[test]
    fn a_rigid_wheelset_under_constant_forces_follows_the_parabola() {
        // Bounce z and roll θ (m, J), contacts at y = ∓0.75 m, forces constant: the trapezoidal
        // rule integrates a constant acceleration exactly, z = ½ (ΣF_z/m) t², θ = ½ (Σ y F_z/J) t².
        let (m, j, y) = (1500.0, 400.0, 0.75);
        let dt = 1e-3;
        let mm = [m, 0.0, 0.0, j];
        let (p, s_inv) = propagator(2, &mm, &[0.0; 4], &[0.0; 4], dt);
        // B (2 × 6): Q_z = F_z0 + F_z1, Q_θ = −y F_z0 + y F_z1 (+ r0 F_y, here 0)
        let mut b = [0.0; 12];
        b[2] = 1.0;
        b[5] = 1.0;
        b[6 + 2] = -y;
        b[6 + 5] = y;
        let mut uw = vec![0.0; 12];
        for i in 0..2 {
            for c in 0..6 {
                uw[i * 6 + c] = s_inv[i * 2] * b[c] + s_inv[i * 2 + 1] * b[6 + c];
            }
        }
        let mut ws = WheelsetData {
            nm: Newmark::dense("P", 2, dt, p, s_inv.clone()).unwrap(),
            q_const: vec![0.0; 2],
            uw: Dense::new(2, 6, uw),
            cw: Dense::zeros(6, 6),
            phi: Dense::zeros(6, 2),
            phi_conv: Dense::zeros(6, 2),
        };
        ws.validate().unwrap();
        let f = [0.0, 0.0, 700.0, 0.0, 0.0, 200.0];
        let acc = [(f[2] + f[5]) / m, y * (f[5] - f[2]) / j];
        let (mut q, mut qd, mut qdd) = (vec![0.0; 2], vec![0.0; 2], acc.to_vec());
        let (mut qs, mut qn) = (vec![0.0; 2], vec![0.0; 2]);
        for step in 1..=500 {
            ws.predict(&q, &qd, &qdd, &mut qs);
            ws.respond(&qs, &f, &mut qn);
            ws.nm.finish(&qn, &q, &mut qd, &mut qdd);
            q.copy_from_slice(&qn);
            let t = step as f64 * dt;
            for i in 0..2 {
                let e = 0.5 * acc[i] * t * t;
                assert!((q[i] - e).abs() <= 1e-10 * e.abs(), "step {step}: {q:?}");
                assert!((qd[i] - acc[i] * t).abs() <= 1e-10 * (acc[i] * t).abs());
            }
        }
    }
}
