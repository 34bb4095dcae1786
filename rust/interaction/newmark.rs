//! The trapezoidal rule (Newmark γ = ½, β = ¼) by blocks (`python/railcorr/interaction/
//! newmark.py`, `block_propagator`):
//!
//! x*_{n+1} = P [x_n; v_n; a_n] with P = S⁻¹ [4/Δt² M + 2/Δt C, 4/Δt M + C, M],
//! S = K + 2/Δt C + 4/Δt² M; x_{n+1} = x* + S⁻¹ f_{n+1};
//! v_{n+1} = 2/Δt (x_{n+1} − x_n) − v_n, a_{n+1} = 4/Δt² (x_{n+1} − x_n) − 4/Δt v_n − a_n.
//!
//! In a basis where M, C and K are block diagonal (the coordinates numbered so that each block
//! is a consecutive run), P and S⁻¹ are too: a step is one small dense product per block. The
//! blocks' P_b and S_b⁻¹ come from the Python side (the dense `Newmark`'s construction on each
//! block), so the two engines differ only by round-off; a system without structure is one
//! block.
use crate::error::{KernelError, Result};

#[derive(Debug, Clone)]
pub struct Newmark {
    pub n: usize,
    pub dt: f64,
    /// First coordinate of each block, and n at the end (n_blocks + 1 entries).
    starts: Vec<usize>,
    /// Offsets of each block's P_b (n_b × 3n_b) in `p` and of its S_b⁻¹ (n_b × n_b) in
    /// `s_inv`, row-major (n_blocks + 1 entries each).
    p_at: Vec<usize>,
    s_at: Vec<usize>,
    p: Vec<f64>,
    s_inv: Vec<f64>,
    buf: Vec<f64>,
}

impl Newmark {
    /// The propagator of blocks of `sizes` (Σ = n) for a step `dt` (s): `p` holds every block's
    /// P_b and `s_inv` its S_b⁻¹, row-major, concatenated in block order; `field` names them
    /// in an error.
    pub fn new(
        field: &str,
        sizes: &[usize],
        dt: f64,
        p: Vec<f64>,
        s_inv: Vec<f64>,
    ) -> Result<Self> {
        crate::error::check_positive("dt_s", dt)?;
        if sizes.contains(&0) {
            return Err(KernelError::config(field, "a block of size 0"));
        }
        let (mut starts, mut p_at, mut s_at) = (vec![0], vec![0], vec![0]);
        for &nb in sizes {
            starts.push(starts.last().unwrap() + nb);
            p_at.push(p_at.last().unwrap() + 3 * nb * nb);
            s_at.push(s_at.last().unwrap() + nb * nb);
        }
        let n = *starts.last().unwrap();
        if p.len() != *p_at.last().unwrap() || s_inv.len() != *s_at.last().unwrap() {
            return Err(KernelError::config(
                field,
                format!(
                    "blocks of {n} coordinates need {} entries of P and {} of S⁻¹, got {} and {}",
                    p_at.last().unwrap(),
                    s_at.last().unwrap(),
                    p.len(),
                    s_inv.len()
                ),
            ));
        }
        if p.iter().chain(&s_inv).any(|v| !v.is_finite()) {
            return Err(KernelError::config(field, "must be finite"));
        }
        let widest = sizes.iter().max().copied().unwrap_or(0);
        Ok(Newmark {
            n,
            dt,
            starts,
            p_at,
            s_at,
            p,
            s_inv,
            buf: vec![0.0; 3 * widest],
        })
    }

    /// One dense block: P (n × 3n) and S⁻¹ (n × n), row-major.
    pub fn dense(field: &str, n: usize, dt: f64, p: Vec<f64>, s_inv: Vec<f64>) -> Result<Self> {
        Newmark::new(field, &[n], dt, p, s_inv)
    }

    pub fn n_blocks(&self) -> usize {
        self.starts.len() - 1
    }

    /// x*: the new displacements without the new step's force.
    pub fn predict(&mut self, x: &[f64], v: &[f64], a: &[f64], out: &mut [f64]) {
        for b in 0..self.n_blocks() {
            let (lo, hi) = (self.starts[b], self.starts[b + 1]);
            let nb = hi - lo;
            let buf = &mut self.buf[..3 * nb];
            buf[..nb].copy_from_slice(&x[lo..hi]);
            buf[nb..2 * nb].copy_from_slice(&v[lo..hi]);
            buf[2 * nb..].copy_from_slice(&a[lo..hi]);
            let pb = &self.p[self.p_at[b]..self.p_at[b + 1]];
            for (o, row) in out[lo..hi].iter_mut().zip(pb.chunks_exact(3 * nb)) {
                *o = dot(row, buf);
            }
        }
    }

    /// out = S⁻¹ f: the new displacements per unit of the force vector f.
    pub fn solve(&self, f: &[f64], out: &mut [f64]) {
        for b in 0..self.n_blocks() {
            let (lo, hi) = (self.starts[b], self.starts[b + 1]);
            let sb = &self.s_inv[self.s_at[b]..self.s_at[b + 1]];
            for (o, row) in out[lo..hi].iter_mut().zip(sb.chunks_exact(hi - lo)) {
                *o = dot(row, &f[lo..hi]);
            }
        }
    }

    /// (v, a) ← (v_{n+1}, a_{n+1}) from the new displacements (the arithmetic of
    /// `Newmark.finish`, operation by operation).
    pub fn finish(&self, x_new: &[f64], x: &[f64], v: &mut [f64], a: &mut [f64]) {
        let dt = self.dt;
        let (c2, c4, c4v) = (2.0 / dt, 4.0 / (dt * dt), 4.0 / dt);
        for q in 0..self.n {
            let dx = x_new[q] - x[q];
            let vq = v[q];
            v[q] = c2 * dx - vq;
            a[q] = c4 * dx - c4v * vq - a[q];
        }
    }
}

/// Σ a_k b_k in order (the blocks are short: a few to a few tens of entries).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// P and S⁻¹ of M, C, K (n × n row-major) for a step dt (the Python construction).
    pub(crate) fn propagator(
        n: usize,
        m: &[f64],
        c: &[f64],
        k: &[f64],
        dt: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let s = faer::Mat::<f64>::from_fn(n, n, |i, j| {
            k[i * n + j] + 2.0 / dt * c[i * n + j] + 4.0 / (dt * dt) * m[i * n + j]
        });
        use faer::linalg::solvers::DenseSolveCore;
        let inv = s.partial_piv_lu().inverse();
        let mut p = vec![0.0; 3 * n * n];
        for i in 0..n {
            for j in 0..n {
                let (mut ax, mut av, mut am) = (0.0, 0.0, 0.0);
                for l in 0..n {
                    let (ml, cl) = (m[l * n + j], c[l * n + j]);
                    ax += inv[(i, l)] * (4.0 / (dt * dt) * ml + 2.0 / dt * cl);
                    av += inv[(i, l)] * (4.0 / dt * ml + cl);
                    am += inv[(i, l)] * ml;
                }
                p[i * 3 * n + j] = ax;
                p[i * 3 * n + n + j] = av;
                p[i * 3 * n + 2 * n + j] = am;
            }
        }
        let s_inv = (0..n * n).map(|q| inv[(q / n, q % n)]).collect();
        (p, s_inv)
    }

    /// The dense propagator of M, C, K (n × n row-major).
    pub(crate) fn dense(n: usize, m: &[f64], c: &[f64], k: &[f64], dt: f64) -> Newmark {
        let (p, s_inv) = propagator(n, m, c, k, dt);
        Newmark::dense("P", n, dt, p, s_inv).unwrap()
    }

    #[test]
    fn two_dof_free_vibration_is_the_closed_form_trapezoidal_recursion() {
        // Two masses on springs, undamped: in each mode the trapezoidal rule is the Cayley
        // transform of the oscillator, a rotation by θ with tan(θ/2) = ωΔt/2, so from rest at
        // x0 in mode i, x_n = φ_i cos(n θ_i) exactly (v_n = −ω_i φ_i sin(n θ_i)).
        let (m1, m2, k1, k2): (f64, f64, f64, f64) = (2.0, 1.0, 300.0, 200.0);
        let m = [m1, 0.0, 0.0, m2];
        let k = [k1 + k2, -k2, -k2, k2];
        let c = [0.0; 4];
        let dt = 0.013;
        // generalised eigenproblem K φ = ω² M φ
        let (a, b, cc) = (
            m1 * m2,
            -((k1 + k2) * m2 + k2 * m1),
            (k1 + k2) * k2 - k2 * k2,
        );
        for sign in [-1.0, 1.0] {
            let w2 = (-b + sign * (b * b - 4.0 * a * cc).sqrt()) / (2.0 * a);
            let phi = [1.0, (k1 + k2 - w2 * m1) / k2];
            let w = w2.sqrt();
            let theta = 2.0 * (w * dt / 2.0).atan();
            let mut nm = dense(2, &m, &c, &k, dt);
            let mut x = phi.to_vec();
            let mut v = vec![0.0; 2];
            // consistent start: M a = −K x
            let mut acc = vec![
                -(k[0] * x[0] + k[1] * x[1]) / m1,
                -(k[2] * x[0] + k[3] * x[1]) / m2,
            ];
            let mut xn = vec![0.0; 2];
            for step in 1..=2000 {
                nm.predict(&x, &v, &acc, &mut xn);
                nm.finish(&xn, &x, &mut v, &mut acc);
                x.copy_from_slice(&xn);
                let cs = (step as f64 * theta).cos();
                let sn = (step as f64 * theta).sin();
                for q in 0..2 {
                    assert!((x[q] - phi[q] * cs).abs() < 1e-11, "x, step {step}");
                    assert!((v[q] + w * phi[q] * sn).abs() < 1e-10 * w, "v, step {step}");
                }
            }
        }
    }

    #[test]
    fn a_constant_force_settles_on_the_static_deflection() {
        // Damped 2-DOF under a constant force: x_{n+1} = x* + S⁻¹ f tends to K⁻¹ f.
        let m = [2.0, 0.0, 0.0, 1.0];
        let k = [500.0, -200.0, -200.0, 200.0];
        let c = [3.0, -1.0, -1.0, 2.0];
        let dt = 0.01;
        let mut nm = dense(2, &m, &c, &k, dt);
        let f = [1.0, 2.0];
        let mut resp = [0.0; 2];
        nm.solve(&f, &mut resp);
        let (mut x, mut v, mut a) = (vec![0.0; 2], vec![0.0; 2], vec![f[0] / 2.0, f[1]]);
        let mut xn = vec![0.0; 2];
        for _ in 0..20000 {
            nm.predict(&x, &v, &a, &mut xn);
            xn[0] += resp[0];
            xn[1] += resp[1];
            nm.finish(&xn, &x, &mut v, &mut a);
            x.copy_from_slice(&xn);
        }
        let det = k[0] * k[3] - k[1] * k[2];
        let xs = [
            (k[3] * f[0] - k[1] * f[1]) / det,
            (k[0] * f[1] - k[2] * f[0]) / det,
        ];
        for q in 0..2 {
            assert!((x[q] / xs[q] - 1.0).abs() < 1e-10, "{x:?} vs {xs:?}");
        }
    }

    #[test]
    fn blocks_step_as_the_dense_propagator_of_the_whole() {
        // A 2-DOF system and an uncoupled 1-DOF one: by blocks (2 + 1, numbered in that order)
        // and as one dense 3-DOF system, the same states step after step.
        let (m2, c2, k2) = (
            [2.0, 0.0, 0.0, 1.0],
            [3.0, -1.0, -1.0, 2.0],
            [500.0, -200.0, -200.0, 200.0],
        );
        let (m1, c1, k1) = (0.5, 0.2, 80.0);
        let mut m3 = [0.0; 9];
        let mut c3 = [0.0; 9];
        let mut k3 = [0.0; 9];
        for i in 0..2 {
            for j in 0..2 {
                m3[i * 3 + j] = m2[i * 2 + j];
                c3[i * 3 + j] = c2[i * 2 + j];
                k3[i * 3 + j] = k2[i * 2 + j];
            }
        }
        (m3[8], c3[8], k3[8]) = (m1, c1, k1);
        let dt = 0.01;
        let mut whole = dense(3, &m3, &c3, &k3, dt);
        let (pa, sa) = propagator(2, &m2, &c2, &k2, dt);
        let (pb, sb) = propagator(1, &[m1], &[c1], &[k1], dt);
        let mut blocks =
            Newmark::new("P", &[2, 1], dt, [pa, pb].concat(), [sa, sb].concat()).unwrap();
        assert_eq!(blocks.n_blocks(), 2);
        let mut st = [vec![1e-3, -2e-3, 5e-4], vec![0.0; 3], vec![0.0; 3]];
        let mut sd = st.clone();
        let (mut xs, mut xd, mut r1, mut r2) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 3], [0.0; 3]);
        for step in 0..300 {
            let t = step as f64 * dt;
            let f = [(7.0 * t).sin(), 2.0 * (3.0 * t).cos(), -(5.0 * t).sin()];
            blocks.predict(&st[0], &st[1], &st[2], &mut xs);
            whole.predict(&sd[0], &sd[1], &sd[2], &mut xd);
            blocks.solve(&f, &mut r1);
            whole.solve(&f, &mut r2);
            for q in 0..3 {
                xs[q] += r1[q];
                xd[q] += r2[q];
            }
            let [x, v, a] = &mut st;
            blocks.finish(&xs, x, v, a);
            x.copy_from_slice(&xs);
            let [x, v, a] = &mut sd;
            whole.finish(&xd, x, v, a);
            x.copy_from_slice(&xd);
            for q in 0..3 {
                assert!((st[0][q] - sd[0][q]).abs() <= 1e-14 * (1e-3 + sd[0][q].abs()));
            }
        }
    }

    #[test]
    fn a_propagator_of_the_wrong_size_is_refused() {
        let e = Newmark::dense("track.P", 2, 0.01, vec![0.0; 11], vec![0.0; 4]).unwrap_err();
        assert_eq!(e.field(), Some("track.P"));
        assert!(Newmark::dense("P", 1, 0.01, vec![f64::NAN, 0.0, 0.0], vec![1.0]).is_err());
        assert!(Newmark::new("P", &[1, 0], 0.01, vec![0.0; 3], vec![0.0]).is_err());
    }
}
