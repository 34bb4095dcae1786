//! The track in the loop (`TrackDynamics`: its trapezoidal step and `contact_maps`), stepped in
//! the basis where it is block diagonal (`TrackDynamics.blocks`, docs/interaction.md):
//! d̃ = [q₀, q₁, Fᵀu₀, Fᵀu₁], the rail modes as they are and each rail's seat displacements in
//! the sleepers' real Fourier basis F, numbered so that each block is a consecutive run.
//!
//! Per rail r at the contact position x: the generalised force of a unit contact force
//! g_r(x) = [w_n(x) on rail r's modes] − k_p E_rᵀ α, α = A R(x − x_s) (with the static
//! correction, A = (I + k_p R_ss)⁻¹; E_r d = Φ_s q_r − u_r the pad compressions), which is
//! also the row of the rail deflection under the contact, w_r = g_r·d − c_p α·E_r v + c_ff F_r;
//! the new displacements per newton U_r = S⁻¹ g_r; ψ̇_r = ψ_r(x)·v_rail r + c_ψ F_r. In the
//! block basis E_rᵀα = [Φ̂ᵀα̂ on rail r's modes; −α̂ on its seat coordinates] with α̂ = Fᵀα
//! and Φ̂ = FᵀΦ_s, which has one entry per mode: the products are O(n) but for A ρ and Fᵀα.
use super::dense::{dot, Dense};
use super::newmark::Newmark;
use crate::error::{KernelError, Result};

/// What the static correction adds (the truncated modes under the load and at the pads).
#[derive(Debug, Clone)]
pub struct Correction {
    /// Sleeper positions, m (ns).
    pub sleeper_x: Vec<f64>,
    /// R tabulated on [0, L] (uniform grid, interpolated linearly as `np.interp`).
    pub r_grid: Vec<f64>,
    pub r_table: Vec<f64>,
    /// A = (I + k_p R_ss)⁻¹ (ns × ns).
    pub pad_a: Dense,
    /// Fᵀ (ns × ns): a seat vector's coordinates in the sleepers' Fourier basis.
    pub basis_t: Dense,
    /// Φ̂ = FᵀΦ_s by mode (CSR: pointers (m + 1), basis columns, values).
    pub phi_ptr: Vec<usize>,
    pub phi_col: Vec<usize>,
    pub phi_val: Vec<f64>,
    pub kp: f64,
    pub cp: f64,
    /// R(0), m/N.
    pub r0: f64,
}

/// The data of the maps, from `TrackDynamics`.
#[derive(Debug, Clone)]
pub struct TrackMapsData {
    pub n_dof: usize,
    pub length: f64,
    /// Per mode (m per rail): wavenumber, phase, deflection and rotation amplitudes.
    pub k_rad: Vec<f64>,
    pub phase: Vec<f64>,
    pub w_amp: Vec<f64>,
    pub psi_amp: Vec<f64>,
    /// Internal index of each coordinate of d̃ = [q₀, q₁, Fᵀu₀, Fᵀu₁]
    /// (`TrackBlocks.position`).
    pub position: Vec<usize>,
    /// ψ̇ under the load per newton of it, the truncated modes' rotation carried along
    /// (`TrackDynamics.c_psi`, −V Q′(0); 0 without the correction).
    pub c_psi: f64,
    pub correction: Option<Correction>,
}

/// The maps of one step, over the internal coordinates (see the module doc).
#[derive(Debug, Clone)]
pub struct ContactMaps {
    pub u: [Vec<f64>; 2],
    /// g_r: the generalised force of a unit contact force and the deflection row on d.
    pub row_d: [Vec<f64>; 2],
    /// The deflection row on v (the pad damper's share, −c_p E_rᵀα).
    pub row_v: [Vec<f64>; 2],
    /// ψ_n(x) on rail r's modes.
    pub psi_row: [Vec<f64>; 2],
    pub c_ff: f64,
    rho: Vec<f64>,
    alpha: Vec<f64>,
    alpha_hat: Vec<f64>,
}

/// `np.interp(x, xp, fp)` for increasing xp, operation by operation.
pub fn interp(x: f64, xp: &[f64], fp: &[f64]) -> f64 {
    interp_near(x, xp, fp, 0.0)
}

/// [`interp`] with the interval first guessed as ⌊x · inv_step⌋ (a uniform grid from 0: the
/// search then takes a step or two; 0: bisection). The same interval, so the same number.
#[inline]
pub fn interp_near(x: f64, xp: &[f64], fp: &[f64], inv_step: f64) -> f64 {
    let last = xp.len() - 1;
    if x >= xp[last] {
        return fp[last];
    }
    if x < xp[0] {
        return fp[0];
    }
    // the largest j with xp[j] <= x (< xp[last])
    let guess = (x * inv_step) as usize;
    let j = if inv_step > 0.0 && guess < last && xp[guess] <= x {
        let mut j = guess;
        while xp[j + 1] <= x {
            j += 1;
        }
        j
    } else {
        xp.partition_point(|&v| v <= x) - 1
    };
    if xp[j] == x {
        return fp[j];
    }
    let slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    slope * (x - xp[j]) + fp[j]
}

/// Python's float `%` (and `np.mod`) for a positive divisor: the result in [0, L).
#[inline]
pub fn pymod(x: f64, l: f64) -> f64 {
    let r = x % l;
    if r != 0.0 && r < 0.0 {
        r + l
    } else {
        r
    }
}

impl TrackMapsData {
    pub fn n_modes(&self) -> usize {
        self.k_rad.len()
    }

    fn n_sleepers(&self) -> usize {
        self.correction.as_ref().map_or(0, |c| c.sleeper_x.len())
    }

    /// Checks the sizes against each other (names of the Python side's arrays).
    pub fn validate(&self) -> Result<()> {
        let m = self.n_modes();
        let n = self.n_dof;
        for (name, v) in [
            ("track.phase_rad", &self.phase),
            ("track.W", &self.w_amp),
            ("track.Psi", &self.psi_amp),
        ] {
            if v.len() != m {
                return Err(KernelError::config(
                    name,
                    format!("expected {m} modes, got {}", v.len()),
                ));
            }
        }
        if 2 * m > n {
            return Err(KernelError::config(
                "track.n_dof",
                format!("{n} DOFs cannot hold 2 x {m} rail modes"),
            ));
        }
        let mut seen = vec![false; n];
        if self.position.len() != n || self.position.iter().any(|&p| p >= n) {
            return Err(KernelError::config(
                "track.position",
                format!("expected a permutation of 0..{n}"),
            ));
        }
        for &p in &self.position {
            if std::mem::replace(&mut seen[p], true) {
                return Err(KernelError::config(
                    "track.position",
                    format!("expected a permutation of 0..{n}, {p} twice"),
                ));
            }
        }
        if let Some(c) = &self.correction {
            let ns = c.sleeper_x.len();
            if 2 * m + 2 * ns != n {
                return Err(KernelError::config(
                    "track.sleeper_x",
                    format!("{n} DOFs are not 2 x {m} modes and 2 x {ns} seats"),
                ));
            }
            for (name, d) in [("track.pad_a", &c.pad_a), ("track.basis_t", &c.basis_t)] {
                if d.rows != ns || d.cols != ns {
                    return Err(KernelError::config(name, "expected ns x ns"));
                }
            }
            if c.phi_ptr.len() != m + 1
                || c.phi_ptr[0] != 0
                || c.phi_ptr.windows(2).any(|w| w[1] < w[0])
                || c.phi_ptr[m] != c.phi_col.len()
                || c.phi_col.len() != c.phi_val.len()
                || c.phi_col.iter().any(|&k| k >= ns)
            {
                return Err(KernelError::config(
                    "track.phi_hat",
                    format!("expected CSR over {m} modes of columns < {ns}"),
                ));
            }
            if c.r_grid.len() < 2 || c.r_grid.len() != c.r_table.len() {
                return Err(KernelError::config(
                    "track.r_table",
                    "the residual-flexibility table needs >= 2 points on its grid",
                ));
            }
        }
        Ok(())
    }

    /// Buffers for [`TrackMapsData::maps`] (the rows' entries outside rail r's coordinates stay
    /// zero).
    pub fn new_maps(&self) -> ContactMaps {
        let n = self.n_dof;
        let ns = self.n_sleepers();
        let z = || [vec![0.0; n], vec![0.0; n]];
        ContactMaps {
            u: z(),
            row_d: z(),
            row_v: z(),
            psi_row: z(),
            c_ff: 0.0,
            rho: vec![0.0; ns],
            alpha: vec![0.0; ns],
            alpha_hat: vec![0.0; ns],
        }
    }

    /// The maps with both contacts at x (m); `nm` the track's propagator (for U = S⁻¹ g).
    pub fn maps(&self, x: f64, nm: &Newmark, out: &mut ContactMaps) {
        let m = self.n_modes();
        let pos = &self.position;
        for q in 0..m {
            let (s, c) = (self.k_rad[q] * x - self.phase[q]).sin_cos();
            let (w, psi) = (self.w_amp[q] * c, self.psi_amp[q] * s);
            for r in 0..2 {
                out.row_d[r][pos[r * m + q]] = w;
                out.psi_row[r][pos[r * m + q]] = psi;
            }
        }
        out.c_ff = 0.0;
        if let Some(c) = &self.correction {
            let ns = c.sleeper_x.len();
            let inv_step = (c.r_grid.len() - 1) as f64 / self.length;
            for s in 0..ns {
                // x and x_s in [0, L): np.mod's result, x − x_s + L where negative
                let dx = x - c.sleeper_x[s];
                let dx = if dx < 0.0 { pymod(dx, self.length) } else { dx };
                out.rho[s] = interp_near(dx, &c.r_grid, &c.r_table, inv_step);
            }
            c.pad_a.mul_vec(&out.rho, &mut out.alpha);
            out.c_ff = c.r0 - c.kp * dot(&out.rho, &out.alpha);
            c.basis_t.mul_vec(&out.alpha, &mut out.alpha_hat);
            let ah = &out.alpha_hat;
            for q in 0..m {
                let mut pa = 0.0;
                for e in c.phi_ptr[q]..c.phi_ptr[q + 1] {
                    pa += c.phi_val[e] * ah[c.phi_col[e]];
                }
                for r in 0..2 {
                    let i = pos[r * m + q];
                    out.row_d[r][i] -= c.kp * pa;
                    out.row_v[r][i] = -c.cp * pa;
                }
            }
            for (k, &a) in ah.iter().enumerate() {
                for r in 0..2 {
                    let i = pos[2 * m + r * ns + k];
                    out.row_d[r][i] = c.kp * a;
                    out.row_v[r][i] = c.cp * a;
                }
            }
        }
        for r in 0..2 {
            nm.solve(&out.row_d[r], &mut out.u[r]);
        }
    }
}

/// What the track's prediction gives the contacts: per rail the deflection w* and rotation
/// rate ψ̇* under the contact without the new forces, and their compliances within the step
/// C_t[r][r'] (deflection of rail r per newton on rail r') and C_ψ.
#[derive(Debug, Clone, Copy, Default)]
pub struct TrackPrediction {
    pub w_star: [f64; 2],
    pub psid_star: [f64; 2],
    pub ct: [[f64; 2]; 2],
    pub cpsi: [[f64; 2]; 2],
}

/// The track's state and its step in the loop (internal coordinates; velocities and
/// accelerations from rest at the start).
#[derive(Debug, Clone)]
pub struct TrackLoop {
    pub nm: Newmark,
    pub data: TrackMapsData,
    pub d: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    d_star: Vec<f64>,
    v_star: Vec<f64>,
    pub maps: ContactMaps,
}

impl TrackLoop {
    /// The track at rest in the displacements `d` (internal coordinates).
    pub fn new(nm: Newmark, data: TrackMapsData, d: Vec<f64>) -> Result<Self> {
        data.validate()?;
        let n = nm.n;
        if data.n_dof != n || d.len() != n {
            return Err(KernelError::config(
                "track",
                format!("the propagator, the maps and the state disagree on {n} DOFs"),
            ));
        }
        Ok(TrackLoop {
            maps: data.new_maps(),
            nm,
            data,
            d,
            v: vec![0.0; n],
            a: vec![0.0; n],
            d_star: vec![0.0; n],
            v_star: vec![0.0; n],
        })
    }

    /// The step's prediction with both contacts at x (`Passage.run`'s step 1 for the track).
    pub fn predict(&mut self, x: f64) -> TrackPrediction {
        self.nm.predict(&self.d, &self.v, &self.a, &mut self.d_star);
        self.data.maps(x, &self.nm, &mut self.maps);
        let mp = &self.maps;
        let c2 = 2.0 / self.nm.dt;
        for q in 0..self.d.len() {
            self.v_star[q] = c2 * (self.d_star[q] - self.d[q]) - self.v[q];
        }
        let mut p = TrackPrediction::default();
        for r in 0..2 {
            p.w_star[r] = dot(&mp.row_d[r], &self.d_star) + dot(&mp.row_v[r], &self.v_star);
            p.psid_star[r] = dot(&mp.psi_row[r], &self.v_star);
            for rp in 0..2 {
                // with Uv = (2/Δt) U: C_t = row_d Uᵀ + row_v Uvᵀ + c_ff I, C_ψ = ψ_row Uvᵀ + c_ψ I
                let own = r == rp;
                p.ct[r][rp] = dot(&mp.row_d[r], &mp.u[rp])
                    + c2 * dot(&mp.row_v[r], &mp.u[rp])
                    + if own { mp.c_ff } else { 0.0 };
                p.cpsi[r][rp] =
                    c2 * dot(&mp.psi_row[r], &mp.u[rp]) + if own { self.data.c_psi } else { 0.0 };
            }
        }
        p
    }

    /// The step corrected with the normal forces `nr` (rails 0, 1): the new state, and the
    /// deflection and rotation rate under the contacts.
    pub fn correct(&mut self, nr: [f64; 2], p: &TrackPrediction) -> ([f64; 2], [f64; 2]) {
        let mp = &self.maps;
        for q in 0..self.d_star.len() {
            self.d_star[q] += nr[0] * mp.u[0][q] + nr[1] * mp.u[1][q];
        }
        self.nm
            .finish(&self.d_star, &self.d, &mut self.v, &mut self.a);
        std::mem::swap(&mut self.d, &mut self.d_star);
        let mut w = [0.0; 2];
        let mut psid = [0.0; 2];
        for r in 0..2 {
            w[r] = p.w_star[r] + (p.ct[r][0] * nr[0] + p.ct[r][1] * nr[1]);
            psid[r] = p.psid_star[r] + (p.cpsi[r][0] * nr[0] + p.cpsi[r][1] * nr[1]);
        }
        (w, psid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::newmark::tests::dense;
    use super::*;

    #[test]
    fn interp_is_numpys() {
        let xp = [0.0, 1.0, 2.0, 4.0];
        let fp = [1.0, 3.0, 2.0, 6.0];
        assert_eq!(interp(-1.0, &xp, &fp), 1.0);
        assert_eq!(interp(0.5, &xp, &fp), 2.0);
        assert_eq!(interp(1.0, &xp, &fp), 3.0);
        assert_eq!(interp(3.0, &xp, &fp), 4.0);
        assert_eq!(interp(4.0, &xp, &fp), 6.0);
        assert_eq!(interp(9.0, &xp, &fp), 6.0);
        assert_eq!(pymod(-0.25, 2.0), 1.75);
        assert_eq!(pymod(4.5, 2.0), 0.5);
        assert_eq!(pymod(-2.0, 2.0), 0.0);
        // the guessed interval is the bisection's, on a uniform grid and off it
        let grid: Vec<f64> = (0..=3600).map(|i| i as f64 * (36.0 / 3600.0)).collect();
        let vals: Vec<f64> = grid.iter().map(|x| (3.0 * x).sin()).collect();
        for k in 0..20000 {
            let x = k as f64 * 0.0017999 + 0.5e-3 * (k % 3) as f64;
            let (a, b) = (interp(x, &grid, &vals), interp_near(x, &grid, &vals, 100.0));
            assert_eq!(a.to_bits(), b.to_bits(), "x = {x}");
            assert_eq!(
                interp(x, &xp, &fp),
                interp_near(x, &xp, &fp, 0.7),
                "x = {x}"
            );
        }
    }

    /// One mode per rail and one sleeper (n = 4: the two rail modes, then the two rails' seat
    /// coordinates), identity basis F = [1], Φ̂ = Φ_s = cos(1); S⁻¹ dense (one block).
    fn case(corr: bool) -> (TrackMapsData, Newmark) {
        let n = 4;
        let (kp, cp) = (10.0, 0.5);
        let mut k = vec![0.0; 16];
        let mut m = vec![0.0; 16];
        for i in 0..4 {
            k[i * 5] = 3.0 + i as f64;
            m[i * 5] = 1.0 + 0.25 * i as f64;
        }
        k[1] = 0.4;
        k[4] = 0.4;
        k[2 * 4 + 3] = -0.3;
        k[3 * 4 + 2] = -0.3;
        let nm = dense(n, &m, &[0.0; 16], &k, 0.1);
        let data = TrackMapsData {
            n_dof: n,
            length: 10.0,
            k_rad: vec![1.0],
            phase: vec![0.0],
            w_amp: vec![1.0],
            psi_amp: vec![2.0],
            position: vec![0, 1, 2, 3],
            c_psi: 0.0,
            correction: corr.then(|| Correction {
                sleeper_x: vec![1.0],
                r_grid: vec![0.0, 5.0, 10.0],
                r_table: vec![1e-3, 0.0, 1e-3],
                pad_a: Dense::new(1, 1, vec![0.8]),
                basis_t: Dense::new(1, 1, vec![1.0]),
                phi_ptr: vec![0, 1],
                phi_col: vec![0],
                phi_val: vec![1f64.cos()],
                kp,
                cp,
                r0: 1e-3,
            }),
        };
        (data, nm)
    }

    #[test]
    fn maps_of_a_one_mode_track_by_hand() {
        let x: f64 = 0.25;
        let (w, psi) = (x.cos(), 2.0 * x.sin());
        let (d, nm) = case(false);
        d.validate().unwrap();
        let mut mp = d.new_maps();
        d.maps(x, &nm, &mut mp);
        assert_eq!(mp.c_ff, 0.0);
        for r in 0..2 {
            let mut row = [0.0; 4];
            row[r] = w;
            assert_eq!(mp.row_d[r], row);
            assert_eq!(mp.row_v[r], [0.0; 4]);
            row[r] = psi;
            assert_eq!(mp.psi_row[r], row);
        }
        // with the correction: ρ = R(x − x_s mod L) = R(9.25) = 0.85e-3 (the table, linear),
        // α = A ρ, c_ff = R(0) − k_p ρ α, rows: φ − k_p α Φ_s on the mode, +k_p α on the seat
        let (d, nm) = case(true);
        d.validate().unwrap();
        let mut mp = d.new_maps();
        d.maps(x, &nm, &mut mp);
        let rho = 1e-3 * (9.25 - 5.0) / 5.0;
        let alpha = 0.8 * rho;
        assert!((mp.c_ff - (1e-3 - 10.0 * rho * alpha)).abs() < 1e-18);
        let c1 = 1f64.cos();
        for r in 0..2 {
            let mut g = [0.0; 4];
            g[r] = w - 10.0 * alpha * c1;
            g[2 + r] = 10.0 * alpha;
            let mut gv = [0.0; 4];
            gv[r] = -0.5 * alpha * c1;
            gv[2 + r] = 0.5 * alpha;
            for i in 0..4 {
                assert!((mp.row_d[r][i] - g[i]).abs() < 1e-15, "row_d[{r}][{i}]");
                assert!((mp.row_v[r][i] - gv[i]).abs() < 1e-15, "row_v[{r}][{i}]");
            }
            // U_r = S⁻¹ g_r
            let mut e = [0.0; 4];
            nm.solve(&g, &mut e);
            assert_eq!(mp.u[r], e);
        }
    }

    #[test]
    fn a_permuted_numbering_gives_the_same_maps() {
        // the same track with its coordinates numbered in reverse: the rows and U permuted
        let (d, nm) = case(true);
        let mut mp = d.new_maps();
        d.maps(0.7, &nm, &mut mp);
        let perm = [3, 2, 1, 0]; // internal index of coordinate i
        let (mut m4, mut k4) = (vec![0.0; 16], vec![0.0; 16]);
        // rebuild M, K of `case` permuted: M diagonal, K with (0,1) and (2,3) couplings
        let kk = |i: usize, j: usize| -> f64 {
            match (i.min(j), i.max(j)) {
                (a, b) if a == b => 3.0 + a as f64,
                (0, 1) => 0.4,
                (2, 3) => -0.3,
                _ => 0.0,
            }
        };
        for i in 0..4 {
            for j in 0..4 {
                k4[perm[i] * 4 + perm[j]] = kk(i, j);
            }
            m4[perm[i] * 5] = 1.0 + 0.25 * i as f64;
        }
        let nm2 = dense(4, &m4, &[0.0; 16], &k4, 0.1);
        let d2 = TrackMapsData {
            position: perm.to_vec(),
            ..d.clone()
        };
        let mut mp2 = d2.new_maps();
        d2.maps(0.7, &nm2, &mut mp2);
        for r in 0..2 {
            for i in 0..4 {
                assert_eq!(mp2.row_d[r][perm[i]], mp.row_d[r][i]);
                assert!((mp2.u[r][perm[i]] - mp.u[r][i]).abs() < 1e-15);
            }
        }
    }
}
