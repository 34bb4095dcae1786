//! Hertz with a series compliance and non-steady FASTSIM, ported operation by operation from
//! `python/railcorr/contact/fastsim.py` (`HertzNormal.solve`, `TransientFastsim.step`: the
//! element-averaged Hertz pressure, each element's time in contact, a history value from before
//! the material entered taken as the stick ramp's extension; docs/fastsim.md); signs and units
//! of `railcorr.contact` (tractions on the wheel, ξ > 0 gives F_x < 0).
use crate::error::{KernelError, Result};

/// Hertz's ellipse of fixed shape: F = (δ/δ₁)^{3/2}, a = a₁F^{1/3}, b = b₁F^{1/3}.
#[derive(Debug, Clone, Copy)]
pub struct HertzNormal {
    /// Semi-axes and approach at 1 N.
    pub a1: f64,
    pub b1: f64,
    pub d1: f64,
}

/// One step's ellipse: force (N), effective approach (m), semi-axes (m), p0 (Pa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzState {
    pub force: f64,
    pub approach: f64,
    pub a: f64,
    pub b: f64,
    pub p0: f64,
}

impl HertzNormal {
    pub fn state(&self, force: f64) -> HertzState {
        let f = force.max(0.0);
        let s = f.powf(1.0 / 3.0);
        let (a, b) = (self.a1 * s, self.b1 * s);
        let p0 = if f > 0.0 {
            1.5 * f / (std::f64::consts::PI * a * b)
        } else {
            0.0
        };
        HertzState {
            force: f,
            approach: self.d1 * s * s,
            a,
            b,
            p0,
        }
    }

    /// The force for a rigid approach δ₀ through a series compliance c: δ = δ₀ − c F,
    /// F = (δ/δ₁)^{3/2}, by Newton from δ = δ₀ (`HertzNormal.solve`); δ₀ ≤ 0: no contact.
    pub fn solve(&self, d0: f64, c: f64) -> Result<HertzState> {
        if !(d0.is_finite() && c.is_finite() && c >= 0.0) {
            return Err(KernelError::config(
                "approach_m/compliance_m_N",
                format!("bad values {d0}, {c}"),
            ));
        }
        if d0 <= 0.0 {
            return Ok(self.state(0.0));
        }
        let mut d = d0;
        for _ in 0..60 {
            let r = d / self.d1;
            let f = d + c * r.powf(1.5) - d0;
            let df = 1.0 + 1.5 * c * r.sqrt() / self.d1;
            let step = f / df;
            d -= step;
            if step.abs() <= 1e-15 * d0 {
                break;
            }
        }
        let force = (d.max(0.0) / self.d1).powf(1.5);
        let st = self.state(force);
        Ok(HertzState {
            approach: d.max(0.0),
            ..st
        })
    }
}

/// Python's `format(v, ".3g")`: 3 significant digits, trailing zeros dropped, the exponent form
/// outside 1e-4 ≤ |v| < 1e3.
pub fn fmt_g3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let sci = format!("{v:.2e}");
    let (mant, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let strip = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (-4..3).contains(&exp) {
        strip(format!("{v:.*}", (2 - exp) as usize))
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mant.to_string()), exp.abs())
    }
}

/// a_j of the transported difference per order (BDF1 = the paper's, BDF2, BDF3).
const BDF: [&[f64]; 3] = [
    &[1.0, -1.0],
    &[1.5, -2.0, 0.5],
    &[11.0 / 6.0, -3.0, 1.5, -1.0 / 3.0],
];

/// One FASTSIM step's results (arrays over the grid, (ny, nx) row-major).
#[derive(Debug, Clone, Default)]
pub struct FastsimOut {
    pub force_x: f64,
    pub force_y: f64,
    pub spin_moment: f64,
    pub slip_fraction: f64,
}

/// Non-steady FASTSIM on a contact-fixed grid: element centres x (nx, spacing dx = the rolling
/// step), y (ny); the state is the traction history (up to the scheme's order).
#[derive(Debug, Clone)]
pub struct TransientFastsim {
    nx: usize,
    ny: usize,
    dx: f64,
    da: f64,
    friction: f64,
    /// The scheme's order (1 paper, 2 bdf2, 3 bdf3).
    order: usize,
    ratio_ab: f64,
    /// L_i / a (1/Pa): Kalker's flexibilities per unit semi-axis.
    l_per_a: [f64; 3],
    /// (p_x, p_y) of the last steps, newest first.
    history: Vec<(Vec<f64>, Vec<f64>)>,
    /// Which elements were in contact over the whole of those steps.
    in_hist: Vec<Vec<bool>>,
    /// Element centres along x and across (for the averaged pressure), and the strip width.
    xs: Vec<f64>,
    ys: Vec<f64>,
    dy: f64,
    inside: Vec<bool>,
    steps: usize,
    // the step's arrays
    pub pn: Vec<f64>,
    pub px: Vec<f64>,
    pub py: Vec<f64>,
    pub sx: Vec<f64>,
    pub sy: Vec<f64>,
}

impl TransientFastsim {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        x: &[f64],
        y: &[f64],
        dx: f64,
        da: f64,
        friction: f64,
        order: usize,
        ratio_ab: f64,
        l_per_a: [f64; 3],
    ) -> Result<Self> {
        crate::error::check_positive("contact.friction", friction)?;
        crate::error::check_positive("run.step_m", dx)?;
        crate::error::check_positive("fastsim.element_area_m2", da)?;
        crate::error::check_positive("ratio_ab", ratio_ab)?;
        if !(1..=3).contains(&order) {
            return Err(KernelError::config(
                "contact.scheme",
                format!("order must be 1, 2 or 3, got {order}"),
            ));
        }
        if x.is_empty() || y.is_empty() {
            return Err(KernelError::config("fastsim.grid", "empty grid"));
        }
        let (nx, ny) = (x.len(), y.len());
        let z = vec![0.0; nx * ny];
        Ok(TransientFastsim {
            nx,
            ny,
            dx,
            da,
            friction,
            order,
            ratio_ab,
            l_per_a,
            history: Vec::new(),
            in_hist: Vec::new(),
            xs: x.to_vec(),
            ys: y.to_vec(),
            dy: if ny > 1 { y[1] - y[0] } else { da / dx },
            inside: vec![false; nx * ny],
            steps: 0,
            pn: z.clone(),
            px: z.clone(),
            py: z.clone(),
            sx: z.clone(),
            sy: z,
        })
    }

    /// Steps rolled since rest.
    pub fn steps(&self) -> usize {
        self.steps
    }

    pub fn n_elements(&self) -> usize {
        self.nx * self.ny
    }

    /// The state of a grid that has already rolled `steps` steps with the tractions `history`
    /// (newest first, each (ny, nx) row-major): the Python wheel's pre-roll carried over.
    pub fn set_state(
        &mut self,
        history: Vec<(Vec<f64>, Vec<f64>)>,
        inside: Vec<Vec<bool>>,
        steps: usize,
    ) -> Result<()> {
        let ne = self.n_elements();
        if history.len() > 3 || history.iter().any(|(x, y)| x.len() != ne || y.len() != ne) {
            return Err(KernelError::config(
                "fastsim.history",
                format!("at most 3 pairs of {ne} tractions"),
            ));
        }
        if inside.len() != history.len() || inside.iter().any(|v| v.len() != ne) {
            return Err(KernelError::config(
                "fastsim.history",
                "one contact mask per traction pair",
            ));
        }
        self.in_hist = inside;
        self.history = history;
        self.steps = steps;
        Ok(())
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.history.clear();
        self.in_hist.clear();
        self.steps = 0;
    }

    /// The elliptic Hertz pressure averaged over each element (`TransientFastsim.pressure`):
    /// strip j holds p_j √(1 − x²/a_j²) on |x| < a_j = a √(1 − y_j²/b²); its average over an
    /// element is the exact integral between the element's edges over dx; Σ p dA = F_n.
    fn averaged_pressure(&mut self, hz: &HertzState) -> Result<()> {
        let (a, b) = (hz.a, hz.b);
        let (nx, dx) = (self.nx, self.dx);
        let half_x = self.xs[nx - 1] + 0.5 * dx;
        let half_y = self.ys.iter().fold(0.0f64, |m, v| m.max(v.abs())) + 0.5 * self.dy;
        if a > half_x || b > half_y {
            return Err(KernelError::config(
                "contact.margin",
                format!(
                    "the Hertz ellipse ({} × {} mm) outgrows the FASTSIM grid (±{} × ±{} mm, \
                     sized for the static load): raise contact.margin",
                    fmt_g3(a * 1e3),
                    fmt_g3(b * 1e3),
                    fmt_g3(half_x * 1e3),
                    fmt_g3(half_y * 1e3)
                ),
            ));
        }
        let mut total = 0.0;
        for iy in 0..self.ny {
            let yb = self.ys[iy] / b;
            let rho = 1.0 - yb * yb;
            let row = &mut self.pn[iy * nx..(iy + 1) * nx];
            if rho <= 0.0 {
                row.fill(0.0);
                continue;
            }
            let aj = a * rho.sqrt();
            let f = |edge: f64| {
                let t = (edge / aj).clamp(-1.0, 1.0);
                0.5 * aj * (t * (1.0 - t * t).sqrt() + t.asin())
            };
            let c = rho.sqrt() / dx;
            let mut lo = f(self.xs[0] - 0.5 * dx);
            for (ix, p) in row.iter_mut().enumerate() {
                let hi = f(if ix + 1 < nx {
                    self.xs[ix + 1] - 0.5 * dx
                } else {
                    self.xs[nx - 1] + 0.5 * dx
                });
                *p = c * (hi - lo);
                total += *p;
                lo = hi;
            }
        }
        let total = total * self.da;
        if total > 0.0 {
            let s = hz.force / total;
            self.pn.iter_mut().for_each(|v| *v *= s);
        }
        Ok(())
    }

    /// Roll one element for the ellipse `hz` and the creepages (`TransientFastsim.step`).
    pub fn step(&mut self, hz: &HertzState, cx: f64, cy: f64, spin: f64) -> Result<FastsimOut> {
        let nx = self.nx;
        let (dx, da) = (self.dx, self.da);
        if hz.force <= 0.0 {
            // no contact: no traction; the wheel leaves the rail, so it rolls on from rest
            self.reset();
            for v in [
                &mut self.pn,
                &mut self.px,
                &mut self.py,
                &mut self.sx,
                &mut self.sy,
            ] {
                v.fill(0.0);
            }
            return Ok(FastsimOut::default());
        }
        self.averaged_pressure(hz)?;
        let a = hz.a;
        let l = [
            a * self.l_per_a[0],
            a * self.l_per_a[1],
            a * self.l_per_a[2],
        ];
        let order = self.order.min(self.steps + 1);
        let coef = BDF[order - 1];
        let a0 = coef[0];
        let mu = self.friction;
        let (mut fx, mut fy, mut mz) = (0.0, 0.0, 0.0);
        let (mut n_in, mut n_slip) = (0usize, 0usize);
        for iy in 0..self.ny {
            let yv = self.ys[iy];
            let t = self.ratio_ab * yv / a;
            let x_le = a * (1.0 - t * t).max(0.0).sqrt();
            for ix in 0..nx {
                let e = iy * nx + ix;
                let xe = self.xs[ix];
                // rigid shift per step in traction units, w = W/L (eq 9)
                let wx = dx * (cx / l[0] - spin * yv / l[2]);
                let wy = dx * (cy / l[1] + spin * xe / l[2]);
                let tau = (x_le - xe) / dx;
                // T: the element's time in contact (half a step for one that entered this step)
                let tt = if tau >= 0.5 { tau } else { 0.5 * (tau + 0.5) };
                let inside = self.pn[e] > 0.0;
                // in contact over the whole step: its traction is history for the next ones
                self.inside[e] = inside && tau >= 0.5;
                let mut hx = -wx / a0;
                let mut hy = -wy / a0;
                for (j, &aj) in coef.iter().enumerate().skip(1) {
                    // a value from before the material entered: the stick ramp's extension
                    let before = if tau - j as f64 >= 0.5 {
                        0.0
                    } else {
                        j as f64 - tt
                    };
                    let mut ext_x = before * wx;
                    let mut ext_y = before * wy;
                    if j <= self.history.len() && ix + j < nx && self.in_hist[j - 1][e + j] {
                        ext_x = self.history[j - 1].0[e + j];
                        ext_y = self.history[j - 1].1[e + j];
                    }
                    hx -= (aj / a0) * ext_x;
                    hy -= (aj / a0) * ext_y;
                }
                if !inside {
                    self.px[e] = 0.0;
                    self.py[e] = 0.0;
                    self.sx[e] = 0.0;
                    self.sy[e] = 0.0;
                    continue;
                }
                let g = mu * self.pn[e];
                let mag = (hx * hx + hy * hy).sqrt();
                let slip = mag > g;
                let scale = if slip {
                    g / if mag > 0.0 { mag } else { 1.0 }
                } else {
                    1.0
                };
                let (px, py) = (hx * scale, hy * scale);
                self.px[e] = px;
                self.py[e] = py;
                self.sx[e] = (a0 * l[0]) * (px - hx);
                self.sy[e] = (a0 * l[1]) * (py - hy);
                n_in += 1;
                n_slip += usize::from(slip);
                fx += px;
                fy += py;
                mz += xe * py - yv * px;
            }
        }
        self.push_history(order);
        let mask = if self.in_hist.len() >= order.max(1) {
            let mut m = self.in_hist.pop().unwrap_or_default();
            m.clear();
            m.extend_from_slice(&self.inside);
            m
        } else {
            self.inside.clone()
        };
        self.in_hist.insert(0, mask);
        self.in_hist.truncate(order);
        self.steps += 1;
        Ok(FastsimOut {
            force_x: fx * da,
            force_y: fy * da,
            spin_moment: mz * da,
            slip_fraction: if n_in > 0 {
                n_slip as f64 / n_in as f64
            } else {
                0.0
            },
        })
    }

    /// The step's tractions become the newest history entry; `keep` entries are kept.
    fn push_history(&mut self, keep: usize) {
        let entry = if self.history.len() >= keep.max(1) {
            // reuse the oldest buffers
            let mut old = self.history.pop().unwrap_or_default();
            old.0.clear();
            old.0.extend_from_slice(&self.px);
            old.1.clear();
            old.1.extend_from_slice(&self.py);
            old
        } else {
            (self.px.clone(), self.py.clone())
        };
        self.history.insert(0, entry);
        self.history.truncate(keep);
    }
}

/// Hertz at the contact centre (the rail height there adds to the approach) + FASTSIM
/// (`HertzFastsimWheel`).
#[derive(Debug, Clone)]
pub struct HertzFastsimWheel {
    pub hertz: HertzNormal,
    pub fastsim: TransientFastsim,
    /// Archard's k_w/H, 1/Pa.
    pub kw: f64,
    /// The rail's centre-line heights z(x, 0) on its nodes (spacing s), m.
    pub z_centre: Vec<f64>,
    pub spacing: f64,
}

/// One wheel's contact after a step (forces on the wheel).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outcome {
    pub normal_force: f64,
    pub force_x: f64,
    pub force_y: f64,
    pub spin_moment: f64,
    pub approach: f64,
    pub area: f64,
    /// x of the normal force's centre relative to the contact centre, m (Hertz: 0).
    pub pressure_centroid: f64,
}

impl HertzFastsimWheel {
    /// z(x, 0), linear between the rail nodes, periodic (`centre_height`).
    pub fn centre_height(&self, x: f64) -> f64 {
        let s = x / self.spacing;
        let i0 = s.floor();
        let t = s - i0;
        let nx = self.z_centre.len() as i64;
        let i = i0 as i64;
        let (j0, j1) = (i.rem_euclid(nx) as usize, (i + 1).rem_euclid(nx) as usize);
        (1.0 - t) * self.z_centre[j0] + t * self.z_centre[j1]
    }

    /// One step at x with the free approach and the series compliance; `wear` receives the
    /// elements' Archard depths (eq 18) when given.
    pub fn step(
        &mut self,
        x: f64,
        approach: f64,
        compliance: f64,
        roll: [f64; 3],
        wear: Option<&mut [f64]>,
    ) -> Result<Outcome> {
        let zc = self.centre_height(x);
        let hz = self.hertz.solve(approach + zc, compliance)?;
        let fs = self.fastsim.step(&hz, roll[0], roll[1], roll[2])?;
        if let Some(dz) = wear {
            let f = &self.fastsim;
            for (e, d) in dz.iter_mut().enumerate() {
                let (sx, sy) = (f.sx[e], f.sy[e]);
                *d = self.kw * f.pn[e] * (sx * sx + sy * sy).sqrt();
            }
        }
        Ok(Outcome {
            normal_force: hz.force,
            force_x: fs.force_x,
            force_y: fs.force_y,
            spin_moment: fs.spin_moment,
            // the rigid approach of the nominal surfaces (the rail height is not part of it)
            approach: hz.approach - zc,
            area: std::f64::consts::PI * hz.a * hz.b,
            // Hertz's ellipse sits at the contact centre
            pressure_centroid: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The values of `python/railcorr/contact/fastsim.py` for the same sequence, recorded from
    /// `HertzNormal.solve` and `TransientFastsim.step` (the paper's radii 0.5/0.3 m, E = 210 GPa,
    /// ν = 0.3, μ = 0.35, BDF3, a grid of 1 mm × 8 strips): (δ₀, c, ξ, η, φ) → (F_n, δ, F_x,
    /// F_y, M_z, Σ p_n |S|, slip fraction). The sequence ramps the order (BDF1, BDF2, BDF3), has
    /// a step without contact (the wheel then rolls on from rest) and large creepages.
    const PYTHON: [[f64; 12]; 8] = [
        [
            0.00012,
            1.6e-10,
            0.002,
            0.0,
            0.0,
            101697.15415393747,
            0.00010372845533537,
            -4818.15038757518,
            0.0,
            -8.23843327319217e-16,
            0.9281040385849542,
            0.05128205128205128,
        ],
        [
            0.00012,
            1.6e-10,
            0.002,
            0.0,
            0.0,
            101697.15415393747,
            0.00010372845533537,
            -9074.701547300821,
            0.0,
            0.0,
            405.7974652320479,
            0.07692307692307693,
        ],
        [
            0.000115,
            1.6e-10,
            0.001,
            0.0005,
            0.1,
            95792.14665421308,
            9.967325653532592e-05,
            -11308.98239875965,
            -646.3944474807389,
            -3.5303269027541395,
            2079.3025467870625,
            0.08108108108108109,
        ],
        [
            -1.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ],
        [
            0.00012,
            1.5e-10,
            -0.003,
            0.001,
            -0.2,
            102924.45829498136,
            0.0001045613312557528,
            7211.235130301623,
            -2272.3376407765572,
            12.341846001286477,
            192.70349285710168,
            0.05128205128205128,
        ],
        [
            0.000125,
            1.5e-10,
            0.01,
            0.0,
            0.0,
            109016.38848210349,
            0.00010864754172768447,
            -7775.377146607653,
            -2513.9797380942423,
            14.914192357190888,
            567.3910971956193,
            0.13953488372093023,
        ],
        [
            0.00012,
            1.5e-10,
            0.002,
            0.0,
            0.5,
            102924.45829498136,
            0.0001045613312557528,
            -18474.10729567784,
            -1855.7462338622277,
            -3.365279854799326,
            15614.891225822288,
            0.1794871794871795,
        ],
        [
            0.00012,
            1.5e-10,
            0.002,
            0.0,
            0.5,
            102924.45829498136,
            0.0001045613312557528,
            -23060.293365015434,
            -2018.699817339479,
            -23.786305625040644,
            32282.206507523595,
            0.21794871794871795,
        ],
    ];

    #[test]
    fn hertz_and_fastsim_reproduce_the_python_steps() {
        let hertz = HertzNormal {
            a1: 0.00016067617820399692,
            b1: 0.00011434813405617073,
            d1: 4.760932717912249e-08,
        };
        let (dx, dy) = (0.001, 0.0017691900739319302);
        let x: Vec<f64> = (-11..=11).map(|i| i as f64 * dx).collect();
        let y: Vec<f64> = (-4..4).map(|j| (j as f64 + 0.5) * dy).collect();
        let l_per_a = [
            7.031138216784672e-12,
            7.73405612522649e-12,
            5.855904139565494e-12,
        ];
        let mut fs =
            TransientFastsim::new(&x, &y, dx, dx * dy, 0.35, 3, 1.4051491047949123, l_per_a)
                .unwrap();
        let close = |a: f64, b: f64, scale: f64, what: &str, i: usize| {
            assert!(
                (a - b).abs() <= 1e-12 * scale,
                "step {i} {what}: {a:e} vs Python {b:e}"
            );
        };
        for (i, p) in PYTHON.iter().enumerate() {
            let hz = hertz.solve(p[0], p[1]).unwrap();
            close(hz.force, p[5], 1e5, "F_n", i);
            close(hz.approach, p[6], 1e-4, "approach", i);
            let o = fs.step(&hz, p[2], p[3], p[4]).unwrap();
            close(o.force_x, p[7], 1e5, "F_x", i);
            close(o.force_y, p[8], 1e5, "F_y", i);
            close(o.spin_moment, p[9], 1e2, "M_z", i);
            let chk: f64 = (0..fs.n_elements())
                .map(|e| fs.pn[e] * fs.sx[e].hypot(fs.sy[e]))
                .sum();
            close(chk, p[10], 1e4, "Σ p|S|", i);
            assert_eq!(o.slip_fraction, p[11], "step {i}: slip fraction");
        }
    }

    #[test]
    fn bad_approaches_and_schemes_are_named_errors() {
        let h = HertzNormal {
            a1: 1e-4,
            b1: 1e-4,
            d1: 5e-8,
        };
        for (d0, c) in [(f64::NAN, 0.0), (1e-4, -1.0), (1e-4, f64::INFINITY)] {
            assert_eq!(
                h.solve(d0, c).unwrap_err().field(),
                Some("approach_m/compliance_m_N")
            );
        }
        assert_eq!(h.solve(-1e-6, 1e-10).unwrap().force, 0.0);
        let e = TransientFastsim::new(&[0.0], &[0.0], 1e-3, 1e-6, 0.3, 4, 1.0, [1.0; 3]);
        assert_eq!(e.unwrap_err().field(), Some("contact.scheme"));
    }
}
