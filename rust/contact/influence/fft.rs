//! Products D·p by FFT: on the lattice every coefficient depends only on the index offset
//! (Δi, Δj), so D·p over the index box of the inner nodes is a discrete 2-D convolution.
//!
//! The box (n_i × n_j index points, ~80 % of them inner nodes: the hexagon's slanted sides follow
//! the lattice directions) is zero-padded to an m_i × m_j grid with m_i ≥ 2 (n_i + 2) + 1 and
//! m_j ≥ 2 n_j − 1, sizes with the factors 2, 3 and 5 only. The coefficients are placed
//! circularly over the offsets |Δi| ≤ n_i + 2, |Δj| ≤ n_j − 1 — symmetric, and every kernel is
//! even (A(−r) = A(r)), so their spectra are **real**. The circular convolution then equals the
//! linear one at every field point of the box and at the points up to [`MAX_SHIFT`] nodes ahead
//! of it in +x (the shifted coefficients of the transport, eq 8): there the offsets to the
//! loads stay inside the placed range and no wrapped term reaches them.
//!
//! A 2-D transform is a real-to-complex transform along each of the n_j loaded rows (the other
//! rows are zero), a transpose, and complex transforms along the columns (`realfft`/`rustfft`);
//! the inverse the same backwards, back-transforming only the n_j rows read. The spectra are
//! scaled by 1/(m_i m_j) so that the inverse needs no normalisation.
use std::fmt;
use std::sync::Arc;

use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use super::tables::{Block, Tables, MAX_SHIFT};
use crate::contact::mesh::Mesh;

type C64 = Complex<f64>;

/// Where the products come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProductKind {
    /// Zero-padded FFT convolution over the whole area: O(N log N) per product.
    Fft,
    /// The lattice tables over the contact set: O(N_c²) per product, cheaper on small areas.
    Tables,
}

/// The plans, the node-to-grid map and the kernel spectra of one potential area.
#[derive(Clone)]
pub struct Convolver {
    /// Padded grid: m_i points along i (rows of constant j), m_j rows.
    pub mi: usize,
    pub mj: usize,
    /// Loaded rows (the box's n_j) and the complex columns m_i/2 + 1.
    nj: usize,
    hc: usize,
    /// Grid index (row × m_i + column) of every inner node.
    pos: Vec<usize>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    /// Real spectra of the blocks [33, 11, 22, 12] (column-major: kc × m_j + kj), / (m_i m_j).
    spec: [Vec<f64>; 4],
}

impl fmt::Debug for Convolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Convolver")
            .field("mi", &self.mi)
            .field("mj", &self.mj)
            .field("nj", &self.nj)
            .finish_non_exhaustive()
    }
}

/// The smallest n' ≥ n of the form 2^a 3^b 5^c (a ≥ 1 when `even`).
pub fn smooth_size(n: usize, even: bool) -> usize {
    let mut m = n.max(2);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r % p == 0 {
                r /= p;
            }
        }
        if r == 1 && (!even || m % 2 == 0) {
            return m;
        }
        m += 1;
    }
}

/// Scratch of the products of one solver (two fields: x and y, or the normal one).
#[derive(Debug, Clone)]
pub struct FftWork {
    /// The loaded rows, n_j × m_i reals per field: the loads in, the displacements out.
    pub grid: [Vec<f64>; 2],
    rows: [Vec<C64>; 2],
    spec: [Vec<C64>; 2],
    scratch_r: Vec<C64>,
    scratch_c: Vec<C64>,
}

impl Convolver {
    /// The grid, the plans and the spectra for `mesh` with its `tables`.
    pub fn new(mesh: &Mesh, tables: &Tables) -> Self {
        let (imin, imax, jmin, jmax) = mesh.bounds();
        let ni = (imax - imin + 1) as usize;
        let nj = (jmax - jmin + 1) as usize;
        // Offsets placed: |Δi| ≤ ti, |Δj| ≤ tj (the tables' ranges: ti = n_i − 1 + MAX_SHIFT).
        let (ti, tj) = (tables.mi, tables.mj);
        debug_assert_eq!(ti, ni as i64 - 1 + MAX_SHIFT);
        let mi = smooth_size(2 * ti as usize + 1, true);
        let mj = smooth_size(2 * tj as usize + 1, false);
        let hc = mi / 2 + 1;
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        let pos = mesh
            .index
            .iter()
            .map(|&(i, j)| (j - jmin) as usize * mi + (i - imin) as usize)
            .collect();
        let mut c = Convolver {
            mi,
            mj,
            nj,
            hc,
            pos,
            r2c: rp.plan_fft_forward(mi),
            c2r: rp.plan_fft_inverse(mi),
            fwd: cp.plan_fft_forward(mj),
            inv: cp.plan_fft_inverse(mj),
            spec: [Vec::new(), Vec::new(), Vec::new(), Vec::new()],
        };
        // The kernels placed circularly over the whole grid (all m_j rows loaded).
        let scale = 1.0 / (mi * mj) as f64;
        let mut w = c.work_rows(mj);
        for b in [Block::B33, Block::B11, Block::B22, Block::B12] {
            let g = &mut w.grid[0];
            g.iter_mut().for_each(|v| *v = 0.0);
            for dj in -tj..=tj {
                let r = dj.rem_euclid(mj as i64) as usize;
                for di in -ti..=ti {
                    let col = di.rem_euclid(mi as i64) as usize;
                    g[r * mi + col] = tables.get(b, di, dj);
                }
            }
            c.forward_rows(&mut w, 0, mj);
            c.spec[b as usize] = w.spec[0].iter().map(|z| z.re * scale).collect();
        }
        c
    }

    /// Scratch for products with this grid.
    pub fn work(&self) -> FftWork {
        self.work_rows(self.nj)
    }

    fn work_rows(&self, rows: usize) -> FftWork {
        let sr = self.r2c.get_scratch_len().max(self.c2r.get_scratch_len());
        let sc = self
            .fwd
            .get_inplace_scratch_len()
            .max(self.inv.get_inplace_scratch_len());
        FftWork {
            grid: [vec![0.0; rows * self.mi], vec![0.0; rows * self.mi]],
            rows: [
                vec![C64::default(); rows * self.hc],
                vec![C64::default(); rows * self.hc],
            ],
            spec: [
                vec![C64::default(); self.hc * self.mj],
                vec![C64::default(); self.hc * self.mj],
            ],
            scratch_r: vec![C64::default(); sr],
            scratch_c: vec![C64::default(); sc],
        }
    }

    /// Grid index of inner node `q` (row × m_i + column); + s reads the point s nodes ahead.
    #[inline]
    pub fn pos(&self, q: usize) -> usize {
        self.pos[q]
    }

    /// Spectrum of field `f` from the first `rows` rows of its grid (the rest zero).
    fn forward_rows(&self, w: &mut FftWork, f: usize, rows: usize) {
        let (mi, mj, hc) = (self.mi, self.mj, self.hc);
        let FftWork {
            grid,
            rows: rw,
            spec,
            scratch_r,
            scratch_c,
            ..
        } = w;
        for r in 0..rows {
            let inp = &mut grid[f][r * mi..(r + 1) * mi];
            let out = &mut rw[f][r * hc..(r + 1) * hc];
            // (lengths are the plan's by construction: the only error case)
            self.r2c
                .process_with_scratch(inp, out, scratch_r)
                .expect("row transform of the plan's length");
        }
        let s = &mut spec[f];
        transpose_in(&rw[f][..rows * hc], rows, hc, s, mj);
        self.fwd.process_with_scratch(s, scratch_c);
    }

    /// Field `f`'s first n_j grid rows from its spectrum (the spectrum is destroyed).
    fn inverse(&self, w: &mut FftWork, f: usize) {
        let (mi, mj, hc, nj) = (self.mi, self.mj, self.hc, self.nj);
        let FftWork {
            grid,
            rows: rw,
            spec,
            scratch_r,
            scratch_c,
            ..
        } = w;
        self.inv.process_with_scratch(&mut spec[f], scratch_c);
        transpose_out(&spec[f], mj, hc, &mut rw[f][..nj * hc], nj);
        for r in 0..nj {
            let inp = &mut rw[f][r * hc..(r + 1) * hc];
            // A real field's spectrum: DC and Nyquist real (rounding leaves ~1e-16 there).
            inp[0].im = 0.0;
            if mi % 2 == 0 {
                inp[hc - 1].im = 0.0;
            }
            let out = &mut grid[f][r * mi..(r + 1) * mi];
            self.c2r
                .process_with_scratch(inp, out, scratch_r)
                .expect("row transform of the plan's length");
        }
    }

    /// Load node values `p` (N) into field `f`'s grid (zero elsewhere).
    fn scatter(&self, w: &mut FftWork, f: usize, p: &[f64]) {
        let g = &mut w.grid[f];
        g.iter_mut().for_each(|v| *v = 0.0);
        for (&k, &v) in self.pos.iter().zip(p) {
            g[k] = v;
        }
    }

    /// u = D33 p on the grid (`w.grid[0]`; read node q shifted by s at `pos(q) + s`).
    pub fn normal(&self, w: &mut FftWork, p: &[f64]) {
        self.scatter(w, 0, p);
        self.forward_rows(w, 0, self.nj);
        let k = &self.spec[Block::B33 as usize];
        for (z, &c) in w.spec[0].iter_mut().zip(k) {
            *z *= c;
        }
        self.inverse(w, 0);
    }

    /// (u_x, u_y) = D (p_x, p_y) (blocks 11, 12, 22) on the grid (`w.grid[0]`, `w.grid[1]`).
    pub fn tangential(&self, w: &mut FftWork, px: &[f64], py: &[f64]) {
        self.scatter(w, 0, px);
        self.scatter(w, 1, py);
        self.forward_rows(w, 0, self.nj);
        self.forward_rows(w, 1, self.nj);
        let (k11, k22, k12) = (
            &self.spec[Block::B11 as usize],
            &self.spec[Block::B22 as usize],
            &self.spec[Block::B12 as usize],
        );
        let [sx, sy] = &mut w.spec;
        for (q, (zx, zy)) in sx.iter_mut().zip(sy.iter_mut()).enumerate() {
            let (a, b) = (*zx, *zy);
            *zx = a * k11[q] + b * k12[q];
            *zy = a * k12[q] + b * k22[q];
        }
        self.inverse(w, 0);
        self.inverse(w, 1);
    }
}

/// `src` (rows × cols, row-major) into `dst` column-major with `ld` ≥ rows entries per column
/// (the entries beyond `rows` zeroed): dst[c·ld + r] = src[r·cols + c].
fn transpose_in(src: &[C64], rows: usize, cols: usize, dst: &mut [C64], ld: usize) {
    const B: usize = 16;
    for c0 in (0..cols).step_by(B) {
        let c1 = (c0 + B).min(cols);
        for r0 in (0..rows).step_by(B) {
            let r1 = (r0 + B).min(rows);
            for c in c0..c1 {
                let d = &mut dst[c * ld..c * ld + rows];
                for r in r0..r1 {
                    d[r] = src[r * cols + c];
                }
            }
        }
        for c in c0..c1 {
            dst[c * ld + rows..(c + 1) * ld]
                .iter_mut()
                .for_each(|z| *z = C64::default());
        }
    }
}

/// The first `rows` rows back: dst[r·cols + c] = src[c·ld + r] (`cols` columns of `ld`).
fn transpose_out(src: &[C64], ld: usize, cols: usize, dst: &mut [C64], rows: usize) {
    const B: usize = 16;
    for r0 in (0..rows).step_by(B) {
        let r1 = (r0 + B).min(rows);
        for c0 in (0..cols).step_by(B) {
            let c1 = (c0 + B).min(cols);
            for r in r0..r1 {
                let d = &mut dst[r * cols..(r + 1) * cols];
                for c in c0..c1 {
                    d[c] = src[c * ld + r];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::influence::Integrator;

    #[test]
    fn smooth_sizes_have_only_small_factors() {
        assert_eq!(smooth_size(61, true), 64);
        assert_eq!(smooth_size(61, false), 64);
        assert_eq!(smooth_size(49, false), 50);
        assert_eq!(smooth_size(121, true), 128);
        assert_eq!(smooth_size(241, true), 250);
        assert_eq!(smooth_size(7, false), 8);
        assert_eq!(smooth_size(9, false), 9);
        assert_eq!(smooth_size(9, true), 10);
    }

    /// The FFT products equal the direct sums over the tables to round-off, at every node and
    /// shift 0..=MAX_SHIFT, for all four blocks (random loads on all nodes).
    #[test]
    fn fft_products_equal_the_direct_table_sums() {
        for (l, hl, hw) in [(1e-3, 5e-3, 4e-3), (0.7e-3, 6e-3, 3e-3)] {
            let mesh = Mesh::new(l, hl, hw).unwrap();
            let tables = Tables::new(&mesh, &Integrator::new(80e9, 0.28));
            let c = Convolver::new(&mesh, &tables);
            let n = mesh.n();
            // a deterministic pseudo-random load
            let mut s = 12345u64;
            let mut rnd = || {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            };
            let px: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let py: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let mut w = c.work();
            c.normal(&mut w, &px);
            let un = w.grid[0].clone();
            c.tangential(&mut w, &px, &py);
            let (ux, uy) = (w.grid[0].clone(), w.grid[1].clone());
            let scale = tables.get(Block::B11, 0, 0) * n as f64;
            let mut err: f64 = 0.0;
            for a in 0..n {
                let (ia, ja) = mesh.index[a];
                for s in 0..=MAX_SHIFT {
                    let (mut d33, mut dx, mut dy) = (0.0, 0.0, 0.0);
                    for b in 0..n {
                        let (ib, jb) = mesh.index[b];
                        let (di, dj) = (ia + s - ib, ja - jb);
                        d33 += tables.get(Block::B33, di, dj) * px[b];
                        let (c11, c22, c12) = (
                            tables.get(Block::B11, di, dj),
                            tables.get(Block::B22, di, dj),
                            tables.get(Block::B12, di, dj),
                        );
                        dx += c11 * px[b] + c12 * py[b];
                        dy += c12 * px[b] + c22 * py[b];
                    }
                    let k = c.pos(a) + s as usize;
                    err = err
                        .max((un[k] - d33).abs())
                        .max((ux[k] - dx).abs())
                        .max((uy[k] - dy).abs());
                }
            }
            // (the sums hold N terms of size ~d·0.5: relative round-off ~1e-15 of that)
            assert!(err <= 1e-13 * scale, "l = {l}: {:e}", err / scale);
        }
    }
}
