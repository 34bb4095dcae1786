//! Influence coefficients of pyramidal elements (paper eq 4) and their lattice tables.
//!
//! A unit pyramid at the origin is the piecewise-linear "hat" on the hexagon of the six lattice
//! triangles around the node: height 1 at the node, 0 at its six neighbours. Its displacement
//! difference at a field point P is ∫∫ A(P − q) λ(q) dA, with the Boussinesq–Cerruti kernels of
//! two quasi-identical half-spaces (physics-notes §3.1, combined modulus G):
//!
//! * A33 = (1−ν)/(πG r)
//! * A11 = [(1−ν) + ν cos²θ]/(πG r), A22 = [(1−ν) + ν sin²θ]/(πG r), A12 = ν cosθ sinθ/(πG r)
//!
//! (A13 = 0 for identical materials, so the normal and tangential problems decouple.)
//!
//! **Exact integration** (physics-notes §3.3): each of the six triangles is split into three
//! signed sub-triangles with apex at P. In a sub-triangle (P, A, B) with far edge at distance h in
//! direction θn, R(θ) = h / cos(θ − θn), and the load is linear, λ = λ_P + g·(q − P), so the
//! radial integral is closed-form:
//! ∫∫ f(θ)/r · λ dA = ∫ f(θ) [λ_P R(θ) + (g·e_θ) R(θ)²/2] dθ.
//! The remaining θ-integrand is analytic on the interval, with its nearest poles at
//! φ = θ − θn = ±π/2. It is integrated by 16-point Gauss–Legendre on panels whose half-width is at
//! most a third of the distance of the panel centre to the pole (the Bernstein-ellipse parameter
//! ρ ≥ 3 + √8, so the error is below ρ^−32 ≈ 1e-24 relative: machine precision). Degenerate
//! sub-triangles (P on the line of an edge) have zero area and are skipped.
//!
//! **Lattice tables.** On the lattice every coefficient depends only on the index offset
//! (Δi, Δj) = (i_I − i_J, j_I − j_J); one table per block (33, 11, 22, 12) over the offsets
//! spanned by the area (Δi extended by one for the shifted coefficients of eq 8) is O(N) storage.
//! Entries are stored with Δi *descending* inside a row of constant Δj, so that the coefficients
//! of node I against a row of load nodes J (i_J ascending) are one contiguous slice: the product
//! D·p is a sequence of contiguous dot products (see `docs/contact-kernel.md`).
use crate::mesh::{position, Mesh};
use std::f64::consts::PI;

/// Small fixed-size geometry of the lattice (vertices, normals, field points): nalgebra.
type V2 = nalgebra::Vector2<f64>;

/// 16-point Gauss–Legendre nodes and weights on [−1, 1] (Newton on P16, done once per table).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for k in 0..n {
        let mut z = (PI * (k as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for m in 2..=n {
                let p2 = ((2 * m - 1) as f64 * z * p1 - (m - 1) as f64 * p0) / m as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[k] = z;
        w[k] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// Elastic constants and quadrature rule used by the coefficient integration.
pub struct Integrator {
    nu: f64,
    scale: f64, // 1/(πG)
    gx: Vec<f64>,
    gw: Vec<f64>,
    fx: Vec<f64>,
    fw: Vec<f64>,
}

/// Distance, in element sides, from which the far-field rule is used.
pub const FAR: f64 = 5.0;

/// Distance, in element sides, from which a pyramid is its point load (to rounding).
const POINT_LOAD: f64 = 1e100;

/// The four coefficient blocks [D33, D11, D22, D12] at one offset, m/Pa.
pub type Coeffs = [f64; 4];

impl Integrator {
    pub fn new(shear_modulus: f64, nu: f64) -> Self {
        let (gx, gw) = gauss_legendre(16);
        let (fx, fw) = gauss_legendre(16);
        Integrator {
            nu,
            scale: 1.0 / (PI * shear_modulus),
            gx,
            gw,
            fx,
            fw,
        }
    }

    /// Coefficients of a unit pyramid of side `l` centred at the origin, at field point (px, py).
    ///
    /// Near the pyramid (|P| < `FAR`·l) the exact radial integration; farther away its signed
    /// sub-triangles cancel ((|P|/l)³ of the digits would be lost), and the integrand is smooth
    /// on the hexagon, so a collapsed 16×16 Gauss rule per triangle is used instead (its error is
    /// below 1e-13 relative from |P| = 5 l on; the two agree there to 2e-12, see the tests).
    ///
    /// Integrated on the unit lattice and scaled by l (D is homogeneous of degree 1 in length:
    /// ∫λ/r dA over the pyramid ∝ l²/l), so that no intermediate — the sub-triangles' cross
    /// products ∝ l², r² — under- or overflows for extreme l (l = 1e-170 or 1e160 gave NaN).
    /// Beyond `POINT_LOAD`·l the pyramid is its point load V·A(P) (V = √3/2 l²; relative error
    /// (l/|P|)²/16 < 1e-200, below rounding; r² of the Gauss rule would overflow from ~1e154 l
    /// on), and an offset beyond the float range in units of l contributes zero.
    pub fn pyramid(&self, l: f64, px: f64, py: f64) -> Coeffs {
        let (ux, uy) = (px / l, py / l);
        let r = ux.hypot(uy);
        let c = if !r.is_finite() {
            [0.0; 4]
        } else if r >= POINT_LOAD {
            let (c, s) = (ux / r, uy / r);
            let nu = self.nu;
            let f = 0.5 * 3f64.sqrt() / r * self.scale;
            [
                f * (1.0 - nu),
                f * ((1.0 - nu) + nu * c * c),
                f * ((1.0 - nu) + nu * s * s),
                f * nu * c * s,
            ]
        } else if r >= FAR {
            self.pyramid_far(1.0, ux, uy)
        } else {
            self.pyramid_exact(1.0, ux, uy)
        };
        c.map(|v| v * l)
    }

    /// Far-field rule: collapsed (Duffy) tensor Gauss–Legendre on each of the six triangles.
    pub fn pyramid_far(&self, l: f64, px: f64, py: f64) -> Coeffs {
        let nu = self.nu;
        let area = 0.25 * 3f64.sqrt() * l * l;
        let mut s = [0.0; 4];
        for k in 0..6 {
            let (a0, a1) = (k as f64 * PI / 3.0, (k + 1) as f64 * PI / 3.0);
            let (ax, ay) = (l * a0.cos(), l * a0.sin());
            let (bx, by) = (l * a1.cos(), l * a1.sin());
            for (xu, wu) in self.fx.iter().zip(&self.fw) {
                let u = 0.5 * (xu + 1.0);
                for (xv, wv) in self.fx.iter().zip(&self.fw) {
                    let v = 0.5 * (xv + 1.0);
                    let (r1, r2) = (u * (1.0 - v), u * v);
                    let (qx, qy) = (r1 * ax + r2 * bx, r1 * ay + r2 * by);
                    let lam = 1.0 - r1 - r2; // barycentric coordinate of the centre
                    let wt = wu * wv * 0.25 * u * 2.0 * area * lam;
                    let (dx, dy) = (px - qx, py - qy);
                    let r2d = dx * dx + dy * dy; // (|P| ≤ POINT_LOAD l here: no overflow)
                    let r = r2d.sqrt();
                    let f = wt / r;
                    let (cc, ss, cs) = (dx * dx / r2d, dy * dy / r2d, dx * dy / r2d);
                    s[0] += f;
                    s[1] += f * ((1.0 - nu) + nu * cc);
                    s[2] += f * ((1.0 - nu) + nu * ss);
                    s[3] += f * nu * cs;
                }
            }
        }
        [
            s[0] * (1.0 - nu) * self.scale,
            s[1] * self.scale,
            s[2] * self.scale,
            s[3] * self.scale,
        ]
    }

    /// Exact radial integration over the signed sub-triangles with apex at P (notes §3.3).
    pub fn pyramid_exact(&self, l: f64, px: f64, py: f64) -> Coeffs {
        let h0 = 0.5 * 3f64.sqrt() * l; // distance of the centre to the hexagon's edges
        let p = V2::new(px, py);
        let v: [V2; 6] = std::array::from_fn(|k| {
            let a = k as f64 * PI / 3.0;
            V2::new(l * a.cos(), l * a.sin())
        });
        let mut s = [0.0; 4];
        for k in 0..6 {
            let (a, b) = (v[k], v[(k + 1) % 6]);
            // Load on this triangle: 1 at the centre, 0 on the edge a-b: λ = 1 − n·q/h0.
            let na = (k as f64 + 0.5) * PI / 3.0;
            let n = V2::new(na.cos(), na.sin());
            let lam_p = 1.0 - n.dot(&p) / h0;
            let g = -n / h0;
            let tri = [V2::zeros(), a, b];
            for e in 0..3 {
                let (q1, q2) = (tri[e], tri[(e + 1) % 3]);
                let (da, db) = (q1 - p, q2 - p);
                let cross = da.perp(&db); // twice the signed area of (P, q1, q2)
                let h = cross.abs() / (q2 - q1).norm();
                if h <= 1e-12 * l {
                    continue; // P on the line of this edge: degenerate, zero area
                }
                self.sub_triangle(da, db, h, lam_p, g, cross.signum(), &mut s);
            }
        }
        [
            s[0] * (1.0 - self.nu) * self.scale,
            s[1] * self.scale,
            s[2] * self.scale,
            s[3] * self.scale,
        ]
    }

    /// ∫ f(θ)[λ_P R + (g·e_θ) R²/2] dθ over the sub-triangle with apex P and far vertices
    /// P + `a`, P + `b` at distance h from P; accumulated with `sign` into
    /// s = [∫1, ∫((1−ν)+ν c²), ∫((1−ν)+ν s²), ∫ν c s] (times the common bracket).
    #[allow(clippy::too_many_arguments)]
    fn sub_triangle(&self, a: V2, b: V2, h: f64, lam_p: f64, g: V2, sign: f64, s: &mut [f64; 4]) {
        // Foot of the perpendicular from P on the line AB.
        let e = b - a;
        let t = -a.dot(&e) / e.norm_squared();
        let foot = a + e * t;
        let thn = foot.y.atan2(foot.x);
        let wrap = |ang: f64| -> f64 {
            let mut d = ang - thn;
            while d > PI {
                d -= 2.0 * PI;
            }
            while d < -PI {
                d += 2.0 * PI;
            }
            d
        };
        let p1 = wrap(a.y.atan2(a.x));
        let p2 = wrap(b.y.atan2(b.x));
        let (lo, hi) = if p1 < p2 { (p1, p2) } else { (p2, p1) };
        self.panel(lo, hi, thn, h, lam_p, g, sign, s);
    }

    #[allow(clippy::too_many_arguments)]
    fn panel(
        &self,
        lo: f64,
        hi: f64,
        thn: f64,
        h: f64,
        lam_p: f64,
        g: V2,
        sign: f64,
        s: &mut [f64; 4],
    ) {
        let mid = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo);
        if 3.0 * half > 0.5 * PI - mid.abs() && half > 1e-14 {
            self.panel(lo, mid, thn, h, lam_p, g, sign, s);
            self.panel(mid, hi, thn, h, lam_p, g, sign, s);
            return;
        }
        let nu = self.nu;
        let mut acc = [0.0; 4];
        for (x, w) in self.gx.iter().zip(&self.gw) {
            let phi = mid + half * x;
            let r = h / phi.cos();
            let (sn, cs) = (thn + phi).sin_cos();
            let bracket = lam_p * r + (g.x * cs + g.y * sn) * r * r * 0.5;
            let wb = w * bracket;
            acc[0] += wb;
            acc[1] += wb * ((1.0 - nu) + nu * cs * cs);
            acc[2] += wb * ((1.0 - nu) + nu * sn * sn);
            acc[3] += wb * nu * cs * sn;
        }
        for k in 0..4 {
            s[k] += sign * half * acc[k];
        }
    }
}

/// Block of the influence coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    B33 = 0,
    B11 = 1,
    B22 = 2,
    B12 = 3,
}

/// The four coefficient tables over the lattice offsets spanned by the area.
#[derive(Debug, Clone)]
pub struct Tables {
    /// |Δi| ≤ mi (one more than the area spans, for the shifted coefficients).
    pub mi: i64,
    /// |Δj| ≤ mj.
    pub mj: i64,
    /// Entries per row of constant Δj: 2 mi + 1.
    pub stride: usize,
    /// [D33, D11, D22, D12], each stride·(2 mj + 1) entries, index (Δj + mj)·stride + (mi − Δi).
    pub data: [Vec<f64>; 4],
    /// The CPU has AVX2 and FMA (detected at run time): the products use a build for them.
    pub avx2_fma: bool,
}

impl Tables {
    /// Build the tables for `mesh` (all offsets between two inner nodes, Δi one wider).
    pub fn new(mesh: &Mesh, integ: &Integrator) -> Self {
        let (imin, imax, jmin, jmax) = mesh.bounds();
        let mi = imax - imin + 1;
        let mj = jmax - jmin;
        let stride = (2 * mi + 1) as usize;
        let rows = (2 * mj + 1) as usize;
        let mut data = [
            vec![0.0; stride * rows],
            vec![0.0; stride * rows],
            vec![0.0; stride * rows],
            vec![0.0; stride * rows],
        ];
        let idx = |di: i64, dj: i64| ((dj + mj) as usize) * stride + (mi - di) as usize;
        // Every kernel is even, A(−r) = A(r): compute half of the offsets, mirror the rest.
        for dj in 0..=mj {
            let di_start = if dj == 0 { 0 } else { -mi };
            for di in di_start..=mi {
                let (px, py) = position(mesh.l, di, dj);
                let c = integ.pyramid(mesh.l, px, py);
                let (a, b) = (idx(di, dj), idx(-di, -dj));
                for k in 0..4 {
                    data[k][a] = c[k];
                    data[k][b] = c[k];
                }
            }
        }
        #[cfg(target_arch = "x86_64")]
        let avx2_fma = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2_fma = false;
        Tables {
            mi,
            mj,
            stride,
            data,
            avx2_fma,
        }
    }

    /// Coefficient of `block` at lattice offset (Δi, Δj) (field node minus load node).
    pub fn get(&self, block: Block, di: i64, dj: i64) -> f64 {
        self.data[block as usize][((dj + self.mj) as usize) * self.stride + (self.mi - di) as usize]
    }

    /// Start index, in the tables, of the coefficients of field node (i, j) (shifted by `shift`
    /// nodes in +x) against the load nodes (i0.., j0) of one row: entries ascending with i.
    #[inline]
    pub fn row_start(&self, i: i64, j: i64, shift: i64, i0: i64, j0: i64) -> usize {
        ((j - j0 + self.mj) as usize) * self.stride + (self.mi - (i + shift - i0)) as usize
    }
}

/// Σ a_k b_k (hand-vectorised where the CPU has AVX2 + FMA; see [`crate::simd`]).
pub use crate::simd::dot;

/// A set of load nodes as row segments: (row index, first node in row, count).
#[derive(Debug, Clone, Default)]
pub struct Segments {
    pub segs: Vec<(usize, usize, usize)>,
}

impl Segments {
    /// Per row, the smallest segment covering the nodes with `active[k]` true.
    pub fn from_mask(mesh: &Mesh, active: &[bool]) -> Self {
        let mut segs = Vec::new();
        for (r, row) in mesh.rows.iter().enumerate() {
            let s = &active[row.start..row.start + row.n];
            if let Some(first) = s.iter().position(|&a| a) {
                let last = s.iter().rposition(|&a| a).unwrap_or(first);
                segs.push((r, first, last - first + 1));
            }
        }
        Segments { segs }
    }
    /// Per segment: the index of its first node in node-indexed arrays, the table index where
    /// the coefficients of each field node of `ks` against the segment's nodes start (no
    /// shift; see [`Tables::row_start`]), and its length.
    #[inline(always)]
    pub fn rows4<'a>(
        &'a self,
        mesh: &'a Mesh,
        tables: &'a Tables,
        ks: [usize; 4],
    ) -> impl Iterator<Item = (usize, [usize; 4], usize)> + 'a {
        let ij = ks.map(|k| mesh.index[k]);
        self.segs.iter().map(move |&(r, first, n)| {
            let row = mesh.rows[r];
            let (i0, j0) = (row.i0 + first as i64, row.j);
            let b = ij.map(|(i, j)| tables.row_start(i, j, 0, i0, j0));
            (row.start + first, b, n)
        })
    }

    /// Number of load nodes covered.
    pub fn len(&self) -> usize {
        self.segs.iter().map(|s| s.2).sum()
    }
    pub fn is_empty(&self) -> bool {
        self.segs.is_empty()
    }
}

/// (D_b p)_I at four field nodes `ks` (repeats allowed), summed over the load nodes in `segs`,
/// shifted by `shift`: per lattice row of loads one contiguous dot product (the tables are stored
/// so that a row of load nodes is a contiguous run of coefficients), one sweep over each segment
/// of `p` for all four nodes (the gap checks of the normal problem visit a ring of ~N_c field
/// nodes, each against the ~√N_c short row segments of the contact set: per-segment overhead,
/// not arithmetic, was their cost when they were taken one node at a time).
#[inline]
pub fn apply_at4(
    mesh: &Mesh,
    tab: &[f64],
    tables: &Tables,
    segs: &Segments,
    p: &[f64],
    ks: [usize; 4],
    shift: i64,
) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        if tables.avx2_fma {
            // SAFETY: `avx2_fma` is set only after run-time detection of both features.
            return unsafe { apply4_avx2(mesh, tab, tables, segs, p, ks, shift) };
        }
    }
    apply4_with(
        mesh,
        tab,
        tables,
        segs,
        p,
        ks,
        shift,
        crate::simd::generic::dot4,
    )
}

/// (D_b p)_I (shift 0) at each field node of `qs`, four per sweep over the segments
/// ([`apply_at4`]; the last group padded with its first node).
pub fn apply_many(
    mesh: &Mesh,
    tab: &[f64],
    tables: &Tables,
    segs: &Segments,
    p: &[f64],
    qs: &[usize],
) -> Vec<f64> {
    let mut out = Vec::with_capacity(qs.len() + 3);
    for g in qs.chunks(4) {
        let ks = [0, 1, 2, 3].map(|i| g.get(i).copied().unwrap_or(g[0]));
        out.extend(apply_at4(mesh, tab, tables, segs, p, ks, 0));
    }
    out.truncate(qs.len());
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn apply4_avx2(
    mesh: &Mesh,
    tab: &[f64],
    tables: &Tables,
    segs: &Segments,
    p: &[f64],
    ks: [usize; 4],
    shift: i64,
) -> [f64; 4] {
    // SAFETY (closure): inside this function the features are enabled.
    apply4_with(mesh, tab, tables, segs, p, ks, shift, |r, x| unsafe {
        crate::simd::dot4_avx2(r, x)
    })
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn apply4_with(
    mesh: &Mesh,
    tab: &[f64],
    tables: &Tables,
    segs: &Segments,
    p: &[f64],
    ks: [usize; 4],
    shift: i64,
    dot4: impl Fn([&[f64]; 4], &[f64]) -> [f64; 4],
) -> [f64; 4] {
    let ij = ks.map(|k| mesh.index[k]);
    let mut s = [0.0; 4];
    for &(r, first, n) in &segs.segs {
        let row = mesh.rows[r];
        let a = row.start + first;
        let (i0, j0) = (row.i0 + first as i64, row.j);
        let b = ij.map(|(i, j)| tables.row_start(i, j, shift, i0, j0));
        let d = dot4(
            [
                &tab[b[0]..b[0] + n],
                &tab[b[1]..b[1] + n],
                &tab[b[2]..b[2] + n],
                &tab[b[3]..b[3] + n],
            ],
            &p[a..a + n],
        );
        for (acc, v) in s.iter_mut().zip(d) {
            *acc += v;
        }
    }
    s
}

/// Tangential (u_x, u_y) at field node `k` due to (p_x, p_y) on `segs` (blocks 11, 12, 22),
/// one fused 2×2-block row product per lattice row.
#[inline]
pub fn apply_tangential_at(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    px: &[f64],
    py: &[f64],
    k: usize,
    shift: i64,
) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if tables.avx2_fma {
            // SAFETY: `avx2_fma` is set only after run-time detection of both features.
            return unsafe { tangential_avx2(mesh, tables, segs, px, py, k, shift) };
        }
    }
    tangential_with(
        mesh,
        tables,
        segs,
        px,
        py,
        k,
        shift,
        crate::simd::generic::dot_tangential,
    )
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn tangential_avx2(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    px: &[f64],
    py: &[f64],
    k: usize,
    shift: i64,
) -> (f64, f64) {
    // SAFETY (closure): inside this function the features are enabled.
    tangential_with(
        mesh,
        tables,
        segs,
        px,
        py,
        k,
        shift,
        |a11, a12, a22, x, y| unsafe { crate::simd::dot_tangential_avx2(a11, a12, a22, x, y) },
    )
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tangential_with(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    px: &[f64],
    py: &[f64],
    k: usize,
    shift: i64,
    prod: impl Fn(&[f64], &[f64], &[f64], &[f64], &[f64]) -> (f64, f64),
) -> (f64, f64) {
    let (i, j) = mesh.index[k];
    let (t11, t22, t12) = (&tables.data[1], &tables.data[2], &tables.data[3]);
    let (mut ux, mut uy) = (0.0, 0.0);
    for &(r, first, n) in &segs.segs {
        let row = mesh.rows[r];
        let a = row.start + first;
        let b0 = tables.row_start(i, j, shift, row.i0 + first as i64, row.j);
        let (a11, a22, a12) = (&t11[b0..b0 + n], &t22[b0..b0 + n], &t12[b0..b0 + n]);
        let (lx, ly) = prod(a11, a12, a22, &px[a..a + n], &py[a..a + n]);
        ux += lx;
        uy += ly;
    }
    (ux, uy)
}

/// Tangential displacements at four field nodes `ks` (repeats allowed) due to (p_x, p_y) on
/// `segs` (node-indexed arrays; blocks 11, 12, 22; no shift): [u_x0, u_y0, u_x1, …, u_y3].
/// One sweep over each segment serves all four nodes, the sums staying in registers across
/// the segments: the slip shifts of the active-set stepper, S = b + D p, where the gathered
/// rows of the slip nodes (24 N_c bytes each) would stream from beyond the L2 cache, the lattice
/// tables (a few hundred kB) stay in it.
pub fn apply_tangential4(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    px: &[f64],
    py: &[f64],
    ks: [usize; 4],
) -> [f64; 8] {
    check_segments(mesh, segs, px.len().min(py.len()));
    #[cfg(target_arch = "x86_64")]
    {
        if tables.avx2_fma {
            // SAFETY: `avx2_fma` is set only after run-time detection of both features; the
            // segments lie inside the arrays (checked above), the table slices inside the
            // tables (checked per segment in the kernel).
            return unsafe { tangential4_avx2(mesh, tables, segs, px, py, ks) };
        }
    }
    let (t11, t22, t12) = (&tables.data[1], &tables.data[2], &tables.data[3]);
    let mut u = [0.0; 8];
    for (a, bs, n) in segs.rows4(mesh, tables, ks) {
        for (f, &b) in bs.iter().enumerate() {
            let (ux, uy) = crate::simd::generic::dot_tangential(
                &t11[b..b + n],
                &t12[b..b + n],
                &t22[b..b + n],
                &px[a..a + n],
                &py[a..a + n],
            );
            u[2 * f] += ux;
            u[2 * f + 1] += uy;
        }
    }
    u
}

/// a += D_{·,k} p_k over the nodes of `segs` for four load nodes `ks` with tractions `p`
/// (`[p_x, p_y]` each; a zero traction pads a group): by the symmetry of the kernels,
/// D(I − K) = D(K − I), the column of load node K over a lattice row is the table slice of
/// field node K against that row. The transpose product of [`apply_tangential4`].
pub fn scatter_tangential4(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    ks: [usize; 4],
    p: [[f64; 2]; 4],
    ax: &mut [f64],
    ay: &mut [f64],
) {
    check_segments(mesh, segs, ax.len().min(ay.len()));
    #[cfg(target_arch = "x86_64")]
    {
        if tables.avx2_fma {
            // SAFETY: as in `apply_tangential4`.
            unsafe { scatter4_avx2(mesh, tables, segs, ks, p, ax, ay) };
            return;
        }
    }
    let (t11, t22, t12) = (&tables.data[1], &tables.data[2], &tables.data[3]);
    for (a, bs, n) in segs.rows4(mesh, tables, ks) {
        for (f, &b) in bs.iter().enumerate() {
            crate::simd::generic::block_axpy(
                &mut ax[a..a + n],
                &mut ay[a..a + n],
                &t11[b..b + n],
                &t12[b..b + n],
                &t22[b..b + n],
                p[f][0],
                p[f][1],
            );
        }
    }
}

/// Panics (a bug, not bad input) if a segment runs past node-indexed arrays of length `len`.
fn check_segments(mesh: &Mesh, segs: &Segments, len: usize) {
    if let Some(&(r, first, n)) = segs.segs.last() {
        assert!(
            mesh.rows[r].start + first + n <= len && mesh.index.len() <= len,
            "segments beyond the node arrays"
        );
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tangential4_avx2(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    px: &[f64],
    py: &[f64],
    ks: [usize; 4],
) -> [f64; 8] {
    use crate::simd::load4;
    use std::arch::x86_64::*;
    let (t11, t22, t12) = (
        tables.data[1].as_ptr(),
        tables.data[2].as_ptr(),
        tables.data[3].as_ptr(),
    );
    let mut ux = [_mm256_setzero_pd(); 4];
    let mut uy = [_mm256_setzero_pd(); 4];
    let len = tables.data[1].len();
    for (a, b, n) in segs.rows4(mesh, tables, ks) {
        // (the raw loads below need the slices inside the tables: a bug otherwise, not input)
        assert!(b.iter().all(|&s| s + n <= len), "table slice out of range");
        let (x, y) = (px.as_ptr().add(a), py.as_ptr().add(a));
        let mut i = 0;
        while i < n {
            let ld = |p: *const f64| load4(p, i, n);
            let (xv, yv) = (ld(x), ld(y));
            for f in 0..4 {
                let (c11, c12, c22) = (ld(t11.add(b[f])), ld(t12.add(b[f])), ld(t22.add(b[f])));
                ux[f] = _mm256_fmadd_pd(c12, yv, _mm256_fmadd_pd(c11, xv, ux[f]));
                uy[f] = _mm256_fmadd_pd(c22, yv, _mm256_fmadd_pd(c12, xv, uy[f]));
            }
            i += 4;
        }
    }
    let mut u = [0.0; 8];
    for f in 0..4 {
        u[2 * f] = crate::simd::hsum(ux[f]);
        u[2 * f + 1] = crate::simd::hsum(uy[f]);
    }
    u
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn scatter4_avx2(
    mesh: &Mesh,
    tables: &Tables,
    segs: &Segments,
    ks: [usize; 4],
    p: [[f64; 2]; 4],
    ax: &mut [f64],
    ay: &mut [f64],
) {
    use crate::simd::{load4, store4};
    use std::arch::x86_64::*;
    let (t11, t22, t12) = (
        tables.data[1].as_ptr(),
        tables.data[2].as_ptr(),
        tables.data[3].as_ptr(),
    );
    let pxv = p.map(|v| _mm256_set1_pd(v[0]));
    let pyv = p.map(|v| _mm256_set1_pd(v[1]));
    let len = tables.data[1].len();
    for (a, b, n) in segs.rows4(mesh, tables, ks) {
        assert!(b.iter().all(|&s| s + n <= len), "table slice out of range");
        let (x, y) = (ax.as_mut_ptr().add(a), ay.as_mut_ptr().add(a));
        let mut i = 0;
        while i < n {
            let ld = |p: *const f64| load4(p, i, n);
            let (mut vx, mut vy) = (ld(x), ld(y));
            for f in 0..4 {
                let (c11, c12, c22) = (ld(t11.add(b[f])), ld(t12.add(b[f])), ld(t22.add(b[f])));
                vx = _mm256_fmadd_pd(c12, pyv[f], _mm256_fmadd_pd(c11, pxv[f], vx));
                vy = _mm256_fmadd_pd(c22, pyv[f], _mm256_fmadd_pd(c12, pxv[f], vy));
            }
            store4(x, i, n, vx);
            store4(y, i, n, vy);
            i += 4;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 80e9;
    const NU: f64 = 0.28;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let (x, w) = gauss_legendre(16);
        for deg in 0..32 {
            let num: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg)).sum();
            let exact = if deg % 2 == 1 {
                0.0
            } else {
                2.0 / (deg as f64 + 1.0)
            };
            assert!(
                (num - exact).abs() < 1e-14,
                "degree {deg}: {num} vs {exact}"
            );
        }
    }

    #[test]
    fn integrator_has_the_kernels_point_symmetries() {
        // Computed independently for P and its images (not read from a mirrored table): the
        // pyramid is symmetric under P -> -P and under y -> -y, and the kernels are even in x and y
        // except A12 = nu x y / r^3, odd in each. Both integration rules, off-lattice points.
        let integ = Integrator::new(G, NU);
        let l = 1e-3;
        for &(px, py) in &[
            (0.31e-3, 0.17e-3),
            (1.7e-3, -0.9e-3),
            (7.3e-3, 2.2e-3),
            (0.0, 0.6e-3),
        ] {
            let c = integ.pyramid(l, px, py);
            let minus = integ.pyramid(l, -px, -py);
            let mirror = integ.pyramid(l, px, -py);
            let scale = c.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for b in 0..4 {
                assert!(
                    (c[b] - minus[b]).abs() <= 1e-11 * scale,
                    "P -> -P, block {b}"
                );
                let sign = if b == 3 { -1.0 } else { 1.0 };
                assert!(
                    (c[b] - sign * mirror[b]).abs() <= 1e-11 * scale,
                    "y -> -y, block {b}"
                );
            }
        }
    }

    #[test]
    fn self_coefficient_matches_closed_form() {
        // physics-notes §3.3: D_II,33 = (1−ν)/(πG) · 3√3 ln√3 · l (derived there, exact).
        let integ = Integrator::new(G, NU);
        for &l in &[1e-3, 0.37e-3] {
            let c = integ.pyramid(l, 0.0, 0.0);
            let exact = (1.0 - NU) / (PI * G) * 3.0 * 3f64.sqrt() * 3f64.sqrt().ln() * l;
            assert!(
                ((c[0] - exact) / exact).abs() < 1e-10,
                "{} vs {}",
                c[0],
                exact
            );
            // Hexagonal symmetry: the angular second moments are isotropic, so D11 = D22 and
            // D12 = 0 at the node itself; D11 = (1 − ν/2)/(1 − ν) D33 there (mean of cos² = 1/2).
            assert!(((c[1] - c[2]) / c[1]).abs() < 1e-13);
            assert!(c[3].abs() < 1e-13 * c[1]);
            let d11 = (1.0 - 0.5 * NU) / (1.0 - NU) * exact;
            assert!(((c[1] - d11) / d11).abs() < 1e-10);
        }
    }

    /// Brute-force reference: the pyramid integral by a tensor Gauss rule on each triangle,
    /// with the triangle mapped from the square (Duffy), valid for field points away from it.
    fn brute_force(l: f64, px: f64, py: f64) -> Coeffs {
        let (x, w) = gauss_legendre(16);
        let mut s = [0.0; 4];
        let v: Vec<(f64, f64)> = (0..6)
            .map(|k| {
                let a = k as f64 * PI / 3.0;
                (l * a.cos(), l * a.sin())
            })
            .collect();
        // Subdivide each triangle into 4^3 sub-triangles for accuracy at moderate distance.
        fn tris(
            a: (f64, f64),
            b: (f64, f64),
            c: (f64, f64),
            d: u32,
            out: &mut Vec<[(f64, f64); 3]>,
        ) {
            if d == 0 {
                out.push([a, b, c]);
                return;
            }
            let m = |p: (f64, f64), q: (f64, f64)| (0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1));
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            tris(a, ab, ca, d - 1, out);
            tris(ab, b, bc, d - 1, out);
            tris(ca, bc, c, d - 1, out);
            tris(ab, bc, ca, d - 1, out);
        }
        for k in 0..6 {
            let (a, b) = (v[k], v[(k + 1) % 6]);
            let mut list = Vec::new();
            tris((0.0, 0.0), a, b, 3, &mut list);
            let na = (k as f64 + 0.5) * PI / 3.0;
            let h0 = 0.5 * 3f64.sqrt() * l;
            for t in list {
                let area = 0.5
                    * ((t[1].0 - t[0].0) * (t[2].1 - t[0].1)
                        - (t[2].0 - t[0].0) * (t[1].1 - t[0].1))
                        .abs();
                for (ui, wu) in x.iter().zip(&w) {
                    for (vi, wv) in x.iter().zip(&w) {
                        let (u, vv) = (0.5 * (ui + 1.0), 0.5 * (vi + 1.0));
                        // Duffy: (u, v) in the square -> (u, u v) in the reference triangle.
                        let (r1, r2) = (u * (1.0 - vv), u * vv);
                        let qx = t[0].0 + r1 * (t[1].0 - t[0].0) + r2 * (t[2].0 - t[0].0);
                        let qy = t[0].1 + r1 * (t[1].1 - t[0].1) + r2 * (t[2].1 - t[0].1);
                        let wt = wu * wv * 0.25 * u * 2.0 * area;
                        let lam = 1.0 - (na.cos() * qx + na.sin() * qy) / h0;
                        let (dx, dy) = (px - qx, py - qy);
                        let r = (dx * dx + dy * dy).sqrt();
                        let (c, sn) = (dx / r, dy / r);
                        let f = wt * lam / r;
                        s[0] += f * (1.0 - NU);
                        s[1] += f * ((1.0 - NU) + NU * c * c);
                        s[2] += f * ((1.0 - NU) + NU * sn * sn);
                        s[3] += f * NU * c * sn;
                    }
                }
            }
        }
        s.map(|v| v / (PI * G))
    }

    #[test]
    fn near_coefficients_equal_an_independent_polar_integration() {
        // Reference values: the pyramid integral in polar coordinates about the field point P,
        // exact along each ray (the load is piecewise linear along it), adaptive quadrature in
        // the angle (scipy `quad`, epsrel 1e-14) between the directions of the vertices — a
        // method independent of this module's sub-triangle formulas;
        // `tests/test_contact_influence.py` repeats the computation. G = 1, ν = 0.28, l = 1;
        // offsets as lattice indices (i, j) at ((i + j/2) l, j √3/2 l): the self-coefficient,
        // the first two rings (vertices and edges of the pyramids), and a point inside one of
        // its triangles, where the off-node formulas take the signed sub-triangles.
        const REF: [((f64, f64), Coeffs); 8] = [
            (
                (0.0, 0.0),
                [
                    6.541524355768515e-1,
                    7.813487424945728e-1,
                    7.813487424945725e-1,
                    0.0,
                ],
            ),
            (
                (1.0, 0.0),
                [
                    2.180508118589505e-1,
                    2.912593134899674e-1,
                    2.29639848173081e-1,
                    0.0,
                ],
            ),
            (
                (0.0, 1.0),
                [
                    2.180508118589504e-1,
                    2.450447145023026e-1,
                    2.758544471607458e-1,
                    2.668201116601882e-2,
                ],
            ),
            (
                (1.0, 1.0),
                [
                    1.171562542893385e-1,
                    1.503367256895767e-1,
                    1.295365484460652e-1,
                    1.801348189610001e-2,
                ],
            ),
            (
                (2.0, 0.0),
                [
                    1.00894557569612e-1,
                    1.388838324618865e-1,
                    1.021420550655199e-1,
                    0.0,
                ],
            ),
            (
                (-1.0, 2.0),
                [
                    1.171562542893386e-1,
                    1.191364598243095e-1,
                    1.607368143113327e-1,
                    0.0,
                ],
            ),
            (
                (2.0, 1.0),
                [
                    7.570972576937154e-2,
                    1.015781469634117e-1,
                    7.928397570786476e-2,
                    8.777689405225834e-3,
                ],
            ),
            (
                (0.3, 0.2),
                [
                    4.938458809145608e-1,
                    5.989083170614005e-1,
                    5.808346206789394e-1,
                    9.06515334366393e-3,
                ],
            ),
        ];
        let integ = Integrator::new(1.0, 0.28);
        for ((i, j), want) in REF {
            let (px, py) = (i + 0.5 * j, j * 0.5 * 3f64.sqrt());
            let got = integ.pyramid(1.0, px, py);
            for k in 0..4 {
                // relative to the self-coefficient D33(0) for the (near-)zero D12 entries
                let err = (got[k] - want[k]).abs() / want[k].abs().max(REF[0].1[0]);
                assert!(
                    err < 1e-12,
                    "({i}, {j}) block {k}: {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }

    #[test]
    fn extreme_element_sizes_and_offsets_stay_finite_and_scale_linearly() {
        // D is homogeneous of degree 1 in length; integrated on the unit lattice, the
        // coefficients are exact (to rounding) for any l in the float range, and an offset beyond
        // it contributes zero instead of NaN (once: l = 1e-170 or 1e160 gave NaN tables).
        let integ = Integrator::new(G, NU);
        let unit = integ.pyramid(1.0, 1.5, 0.866);
        for l in [1e-170, 1e-30, 1e-3, 1e30, 1e160] {
            let c = integ.pyramid(l, 1.5 * l, 0.866 * l);
            for k in 0..4 {
                assert!(
                    ((c[k] / l - unit[k]) / unit[1]).abs() < 1e-14,
                    "l = {l}, block {k}"
                );
            }
        }
        for (l, px) in [(1e-3, 1e160), (1e-3, 1e300), (1e-300, 1e300)] {
            let c = integ.pyramid(l, px, px);
            assert!(
                c.iter().all(|v| v.is_finite() && v.abs() <= unit[1]),
                "{c:?}"
            );
        }
        // Either side of the switch to the point load (|P| = 1e100 l): r·D equals the point
        // load's V·A(P)·r, V = √3/2 l², A33 = (1 − ν)/(πG r), A12 = ν c s/(πG r) — by the Gauss
        // rule just inside, by the formula just outside.
        let (c, s) = (0.6, 0.8);
        let v = 0.5 * 3f64.sqrt();
        let point = [
            v * (1.0 - NU),
            v * ((1.0 - NU) + NU * c * c),
            v * ((1.0 - NU) + NU * s * s),
            v * NU * c * s,
        ]
        .map(|x| x / (PI * G));
        for r in [0.99e100, 1.01e100] {
            let d = integ.pyramid(1.0, r * c, r * s);
            for k in 0..4 {
                assert!(
                    (d[k] * r / point[k] - 1.0).abs() < 1e-13,
                    "r = {r:e}, block {k}"
                );
            }
        }
    }

    #[test]
    fn agrees_with_brute_force_quadrature_off_the_pyramid() {
        let integ = Integrator::new(G, NU);
        let l = 1e-3;
        for &(px, py) in &[
            (2.0e-3, 0.0),
            (1.5e-3, 1.7e-3),
            (-0.4e-3, 2.9e-3),
            (5e-3, -3e-3),
        ] {
            let c = integ.pyramid(l, px, py);
            let b = brute_force(l, px, py);
            for k in 0..4 {
                let scale = c[1].abs();
                assert!(
                    (c[k] - b[k]).abs() < 1e-10 * scale,
                    "block {k} at ({px},{py}): {} vs {}",
                    c[k],
                    b[k]
                );
            }
        }
    }

    #[test]
    fn far_field_tends_to_point_load_with_second_moment_correction() {
        // D33(r) = V A33(r) [1 + (M2/(2V)) / r² + O(r⁻⁴)] with V = √3/2 l² the pyramid volume and
        // M2 = ∫x²λ dA = √3/16 l⁴ its (isotropic) second moment, since ∇²(1/r) = 1/r³ in the
        // plane. So (D/(V A) − 1)(r/l)² → 1/16. Richardson over r and 2r removes the r⁻⁴ term.
        let integ = Integrator::new(G, NU);
        let l = 1.0;
        let v = 0.5 * 3f64.sqrt() * l * l;
        let coef = |r: f64, ang: f64| {
            let (px, py) = (r * ang.cos(), r * ang.sin());
            let c = integ.pyramid(l, px, py);
            let a = (1.0 - NU) / (PI * G * r);
            (c[0] / (v * a) - 1.0) * r * r
        };
        for &ang in &[0.0, 0.3, PI / 6.0, 1.0] {
            let (c1, c2) = (coef(100.0, ang), coef(200.0, ang));
            // The relative difference falls as (l/r)²: the coefficient barely changes.
            assert!((c1 - 1.0 / 16.0).abs() < 1e-3);
            let extrap = (4.0 * c2 - c1) / 3.0;
            assert!((extrap - 1.0 / 16.0).abs() < 1e-6, "angle {ang}: {extrap}");
        }
    }

    #[test]
    fn near_and_far_rules_agree_at_the_switch() {
        let integ = Integrator::new(G, NU);
        let l = 1e-3;
        for &(di, dj) in &[(5i64, 0i64), (3, 3), (-6, 2), (1, -6), (3, 4)] {
            let (px, py) = position(l, di, dj);
            let (a, b) = (integ.pyramid_exact(l, px, py), integ.pyramid_far(l, px, py));
            for k in 0..4 {
                assert!(
                    (a[k] - b[k]).abs() < 2e-12 * a[1].abs(),
                    "({di},{dj}) block {k}: {} vs {}",
                    a[k],
                    b[k]
                );
            }
        }
    }

    #[test]
    fn lattice_tables_depend_only_on_the_offset_and_are_symmetric() {
        let mesh = Mesh::new(1e-3, 5e-3, 4e-3).unwrap();
        let integ = Integrator::new(G, NU);
        let t = Tables::new(&mesh, &integ);
        // Each table entry equals the direct integration at that offset for any node pair.
        for a in 0..mesh.n() {
            for b in (0..mesh.n()).step_by(7) {
                let (dx, dy) = (mesh.x[a] - mesh.x[b], mesh.y[a] - mesh.y[b]);
                let c = integ.pyramid(mesh.l, dx, dy);
                let (di, dj) = (
                    mesh.index[a].0 - mesh.index[b].0,
                    mesh.index[a].1 - mesh.index[b].1,
                );
                for (k, blk) in [Block::B33, Block::B11, Block::B22, Block::B12]
                    .iter()
                    .enumerate()
                {
                    let v = t.get(*blk, di, dj);
                    assert!(
                        (v - c[k]).abs() <= 1e-12 * c[1].abs(),
                        "{a} {b} {k}: {v} vs {}",
                        c[k]
                    );
                    // D_IJ = D_JI: the entry at the opposite offset.
                    assert_eq!(v, t.get(*blk, -di, -dj));
                }
            }
        }
    }

    #[test]
    fn four_node_products_equal_the_dense_sum() {
        let mesh = Mesh::new(1e-3, 6e-3, 4e-3).unwrap();
        let integ = Integrator::new(G, NU);
        let mut t = Tables::new(&mesh, &integ);
        let n = mesh.n();
        // Loads on a ragged set (gaps inside the row segments carry p = 0).
        let p: Vec<f64> = (0..n)
            .map(|q| {
                if q % 5 == 3 {
                    0.0
                } else {
                    1.0 + ((q * 37) % 11) as f64
                }
            })
            .collect();
        let active: Vec<bool> = p.iter().map(|&v| v > 0.0).collect();
        let segs = Segments::from_mask(&mesh, &active);
        let dense: Vec<f64> = (0..n)
            .map(|k| {
                (0..n)
                    .map(|q| {
                        let (di, dj) = (
                            mesh.index[k].0 - mesh.index[q].0,
                            mesh.index[k].1 - mesh.index[q].1,
                        );
                        t.get(Block::B33, di, dj) * p[q]
                    })
                    .sum()
            })
            .collect();
        let scale = dense[n / 2].abs();
        for portable in [false, true] {
            if portable {
                t.avx2_fma = false;
            }
            let tab = &t.data[Block::B33 as usize];
            // Groups with repeated nodes too (the last, padded group of a caller).
            for ks in [[0, 1, 2, 3], [n - 1, 7, n / 2, 7], [5, 5, 5, 5]] {
                let four = apply_at4(&mesh, tab, &t, &segs, &p, ks, 0);
                for (v, &k) in four.iter().zip(&ks) {
                    assert!(
                        (v - dense[k]).abs() <= 1e-12 * scale,
                        "node {k}: {v} vs dense"
                    );
                }
                // The grouped form, with a padded last group.
                let many = apply_many(&mesh, tab, &t, &segs, &p, &ks[..3]);
                assert_eq!(&many[..], &four[..3]);
            }
        }
    }

    #[test]
    fn four_node_tangential_products_equal_the_dense_sums() {
        // u = D p at four field nodes (apply_tangential4) and a += D_·K p_K for four load
        // nodes (scatter_tangential4), against the 2×2-block sums over every node pair, on a
        // ragged load set with segments of every length mod 4 (tail masks), on both paths.
        let mesh = Mesh::new(1e-3, 6e-3, 4e-3).unwrap();
        let integ = Integrator::new(G, NU);
        let t = Tables::new(&mesh, &integ);
        let mut t_portable = t.clone();
        t_portable.avx2_fma = false;
        let n = mesh.n();
        let wave = |q: usize, a: usize, b: usize| ((q * a) % b) as f64 - 0.5 * b as f64;
        let active: Vec<bool> = (0..n).map(|q| q % 7 != 2).collect();
        let px: Vec<f64> = (0..n)
            .map(|q| if active[q] { wave(q, 37, 11) } else { 0.0 })
            .collect();
        let py: Vec<f64> = (0..n)
            .map(|q| if active[q] { wave(q, 29, 13) } else { 0.0 })
            .collect();
        let segs = Segments::from_mask(&mesh, &active);
        let d = |blk: Block, a: usize, b: usize| {
            let ((ia, ja), (ib, jb)) = (mesh.index[a], mesh.index[b]);
            t.get(blk, ia - ib, ja - jb)
        };
        let u_dense = |k: usize| -> (f64, f64) {
            (0..n).fold((0.0, 0.0), |(ux, uy), q| {
                let (a, b, c) = (
                    d(Block::B11, k, q),
                    d(Block::B12, k, q),
                    d(Block::B22, k, q),
                );
                (ux + a * px[q] + b * py[q], uy + b * px[q] + c * py[q])
            })
        };
        let scale = t.get(Block::B11, 0, 0) * 13.0;
        let sources = [3, n / 2, n - 2, 3];
        let tr = [[1.5, -0.5], [-0.25, 2.0], [0.75, 0.125], [0.0, 0.0]];
        let in_segs: Vec<bool> = {
            let mut m = vec![false; n];
            for &(r, first, len) in &segs.segs {
                let a = mesh.rows[r].start + first;
                m[a..a + len].iter_mut().for_each(|v| *v = true);
            }
            m
        };
        for tab in [&t, &t_portable] {
            for ks in [[0, 1, 2, 3], [n - 1, 7, n / 2, 7], [5, 5, 5, 5]] {
                let u = apply_tangential4(&mesh, tab, &segs, &px, &py, ks);
                for (f, &k) in ks.iter().enumerate() {
                    let (ux, uy) = u_dense(k);
                    assert!((u[2 * f] - ux).abs() <= 1e-12 * scale, "u_x at {k}");
                    assert!((u[2 * f + 1] - uy).abs() <= 1e-12 * scale, "u_y at {k}");
                }
            }
            // (start values of the order of the sums: a += … must add, not overwrite)
            let (a0x, a0y) = (0.3 * scale, -0.2 * scale);
            let (mut ax, mut ay) = (vec![a0x; n], vec![a0y; n]);
            scatter_tangential4(&mesh, tab, &segs, sources, tr, &mut ax, &mut ay);
            for i in 0..n {
                let (mut ex, mut ey) = (a0x, a0y);
                if in_segs[i] {
                    for (&k, p) in sources.iter().zip(&tr) {
                        let (a, b, c) = (
                            d(Block::B11, i, k),
                            d(Block::B12, i, k),
                            d(Block::B22, i, k),
                        );
                        ex += a * p[0] + b * p[1];
                        ey += b * p[0] + c * p[1];
                    }
                }
                assert!((ax[i] - ex).abs() <= 1e-12 * scale, "a_x at {i}");
                assert!((ay[i] - ey).abs() <= 1e-12 * scale, "a_y at {i}");
            }
        }
    }
}
