//! One wheel on Kalker's variational theory in the loop (`KalkerWheel`): the undeformed
//! distance at node I is the wheel–rail geometry minus the rail's height z(x_c + x_I, y_I),
//! read bilinearly from the rail grid with a stencil fixed by the mesh (`SurfaceSampler`), and
//! one step of the compiled active-set [`Stepper`] (owned by the Python `TransientStepper`,
//! borrowed for the loop).
//!
//! The transport scheme of the local shift (eq 8) is the stepper's: the wheel holds the one its
//! set-up named and refuses a stepper of another (its history would be read with the wrong
//! weights).
//!
//! The normal load of the loop is the free approach δ₀ through the series compliance c of the
//! structures, δ = δ₀ − c F_n, solved within the kernel's step (`NormalLoad::Compliant`).
use super::fastsim::Outcome;
use crate::contact::{Kernel, NormalLoad, Rolling, Scheme, Stepper};
use crate::error::{KernelError, Result};

/// The rail heights under the nodes for a centre at rail node ic (`SurfaceSampler`).
#[derive(Debug, Clone)]
pub struct SurfaceSampler {
    /// Per node: x offset in rail nodes, its weight, the two lateral rows' flat offsets
    /// (row × nx) and the lateral weight.
    pub i0: Vec<i64>,
    pub wx: Vec<f64>,
    pub r0: Vec<usize>,
    pub r1: Vec<usize>,
    pub wy: Vec<f64>,
}

#[derive(Debug, Clone)]
pub struct KalkerWheel {
    /// x²/(2R_x) + y²/(2R_y) at the nodes, m.
    pub h_geo: Vec<f64>,
    pub sampler: SurfaceSampler,
    /// The rail surface z (ny × nx, row-major), m.
    pub z: Vec<f64>,
    pub nx: usize,
    pub friction: f64,
    pub tol: f64,
    pub max_iter: usize,
    /// Archard's k_w/H, 1/Pa.
    pub kw: f64,
    /// The message of the potential area's overrun (`PotentialAreaError`).
    pub area_message: String,
    /// The transport scheme the set-up named (default BDF3, the stepper's default); the
    /// stepper of every step must have it.
    pub scheme: Scheme,
    h: Vec<f64>,
}

pub const AREA_FIELD: &str = "mesh.half_length_m/half_width_m";

impl KalkerWheel {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        h_geo: Vec<f64>,
        sampler: SurfaceSampler,
        z: Vec<f64>,
        nx: usize,
        friction: f64,
        tol: f64,
        max_iter: usize,
        kw: f64,
        area_message: String,
    ) -> Result<Self> {
        let n = h_geo.len();
        let s = &sampler;
        if [s.i0.len(), s.wx.len(), s.r0.len(), s.r1.len(), s.wy.len()]
            .iter()
            .any(|&l| l != n)
        {
            return Err(KernelError::config(
                "kalker.sampler",
                format!("the stencil must have one entry per node ({n})"),
            ));
        }
        if nx == 0 || z.len() % nx != 0 || s.r0.iter().chain(&s.r1).any(|&r| r + nx > z.len()) {
            return Err(KernelError::config(
                "kalker.surface",
                "the stencil's rows fall outside the rail grid",
            ));
        }
        Ok(KalkerWheel {
            h: vec![0.0; n],
            h_geo,
            sampler,
            z,
            nx,
            friction,
            tol,
            max_iter,
            kw,
            area_message,
            scheme: Scheme::default(),
        })
    }

    pub fn n_nodes(&self) -> usize {
        self.h_geo.len()
    }

    /// h at the nodes for the centre at rail node `ic`.
    fn undeformed_distance(&mut self, ic: usize) {
        let nx = self.nx as i64;
        let s = &self.sampler;
        for q in 0..self.h.len() {
            let i0 = (s.i0[q] + ic as i64).rem_euclid(nx) as usize;
            let i1 = (i0 + 1) % self.nx;
            let wx = s.wx[q];
            let row0 = (1.0 - wx) * self.z[s.r0[q] + i0] + wx * self.z[s.r0[q] + i1];
            let row1 = (1.0 - wx) * self.z[s.r1[q] + i0] + wx * self.z[s.r1[q] + i1];
            self.h[q] = self.h_geo[q] - ((1.0 - s.wy[q]) * row0 + s.wy[q] * row1);
        }
    }

    /// One step at rail node `ic`; `wear` receives the nodes' Archard depths when given.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        kernel: &Kernel,
        stepper: &mut Stepper,
        ic: usize,
        approach: f64,
        compliance: f64,
        roll: [f64; 3],
        wear: Option<&mut [f64]>,
    ) -> Result<Outcome> {
        if stepper.scheme() != self.scheme {
            return Err(KernelError::config(
                "scheme",
                format!(
                    "the wheel's is {:?}, its stepper's {:?}",
                    self.scheme.name(),
                    stepper.scheme().name()
                ),
            ));
        }
        self.undeformed_distance(ic);
        // δ = δ₀ − c F_n with the step's own force: solved exactly within the kernel's step
        let load = NormalLoad::Compliant {
            approach,
            compliance,
        };
        let rolling = Rolling {
            creep_x: roll[0],
            creep_y: roll[1],
            spin: roll[2],
            friction: self.friction,
        };
        let (nr, tr) = stepper.step(
            kernel,
            &self.h,
            load,
            &rolling,
            self.tol,
            self.max_iter,
            false,
        )?;
        if nr.touches_boundary {
            return Err(KernelError::config(AREA_FIELD, self.area_message.clone()));
        }
        if let Some(dz) = wear {
            for (q, d) in dz.iter_mut().enumerate() {
                *d = self.kw * nr.pressure[q] * tr.sx[q].hypot(tr.sy[q]);
            }
        }
        // where the non-Hertzian patch carries its load: it shifts over a corrugated rail
        let x = &kernel.mesh().x;
        let (total, moment) = nr
            .pressure
            .iter()
            .zip(x)
            .fold((0.0, 0.0), |(t, m), (&p, &xq)| (t + p, m + p * xq));
        Ok(Outcome {
            normal_force: nr.normal_force,
            force_x: tr.force_x,
            force_y: tr.force_y,
            spin_moment: tr.spin_moment,
            approach: nr.approach,
            area: nr.contact_area,
            pressure_centroid: if total > 0.0 { moment / total } else { 0.0 },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's wheel on a flat rail at l = 1 mm (R_x = 0.5 m, R_y = 0.3 m), a potential
    /// area of half-sizes (L, W).
    fn wheel(half_length: f64, half_width: f64) -> (Kernel, KalkerWheel) {
        let k = Kernel::new(1e-3, half_length, half_width, 210e9, 0.28).unwrap();
        let m = k.mesh();
        let n = m.n();
        let h_geo = (0..n)
            .map(|q| m.x[q].powi(2) / 1.0 + m.y[q].powi(2) / 0.6)
            .collect();
        let nx = 10;
        let sampler = SurfaceSampler {
            i0: vec![0; n],
            wx: vec![0.0; n],
            r0: vec![0; n],
            r1: vec![nx; n],
            wy: vec![0.0; n],
        };
        let w = KalkerWheel::new(
            h_geo,
            sampler,
            vec![0.0; 2 * nx],
            nx,
            0.35,
            1e-10,
            1000,
            1e-13,
            "too small".into(),
        )
        .unwrap();
        (k, w)
    }

    #[test]
    fn the_contact_takes_the_approach_its_force_leaves_through_the_compliance() {
        // δ = δ₀ − c F_n within the step: the approach the contact was solved with plus c times
        // its force is the free approach (to the normal tolerance), and a stiffer series
        // spring (smaller c) carries more force.
        let (k, mut w) = wheel(12e-3, 9e-3);
        let mut st = Stepper::new(&k);
        let d0 = 1.2e-4;
        let mut last = 0.0;
        for c in [3e-10, 1.6e-10, 0.5e-10] {
            st.reset();
            let mut dz = vec![0.0; w.n_nodes()];
            let o = w
                .step(&k, &mut st, 3, d0, c, [0.002, 0.0, 0.0], Some(&mut dz))
                .unwrap();
            assert!(o.normal_force > 1e4, "c = {c:e}: F_n = {}", o.normal_force);
            assert!(
                (o.approach + c * o.normal_force - d0).abs() < 1e-9 * d0,
                "c = {c:e}: {} + c {} vs {d0}",
                o.approach,
                o.normal_force
            );
            assert!(o.normal_force > last, "a stiffer spring carries more");
            last = o.normal_force;
            assert!(dz.iter().any(|&v| v > 0.0) && dz.iter().all(|&v| v >= 0.0));
            assert!(o.force_x < 0.0, "ξ > 0 gives F_x < 0");
        }
        // no interpenetration: no force, not an error
        let o = w
            .step(&k, &mut st, 0, -1e-6, 1e-10, [0.0; 3], None)
            .unwrap();
        assert_eq!(o.normal_force, 0.0);
    }

    #[test]
    fn a_stepper_of_another_scheme_is_refused_by_name() {
        let (k, mut w) = wheel(12e-3, 9e-3);
        w.scheme = Scheme::Paper;
        let mut st = Stepper::new(&k);
        let e = w
            .step(&k, &mut st, 0, 1e-4, 1e-10, [0.002, 0.0, 0.0], None)
            .unwrap_err();
        assert_eq!(e.field(), Some("scheme"));
        let mut st = Stepper::with_scheme(&k, Scheme::Paper);
        let o = w
            .step(&k, &mut st, 0, 1e-4, 1e-10, [0.002, 0.0, 0.0], None)
            .unwrap();
        assert!(o.normal_force > 0.0);
    }

    #[test]
    fn a_patch_reaching_the_edge_of_the_area_is_the_named_error() {
        let (k, mut w) = wheel(3e-3, 3e-3);
        let mut st = Stepper::new(&k);
        let e = w
            .step(&k, &mut st, 0, 2e-4, 1e-10, [0.0; 3], None)
            .unwrap_err();
        assert_eq!(e.field(), Some(AREA_FIELD));
        assert!(e.to_string().contains("too small"));
    }
}
