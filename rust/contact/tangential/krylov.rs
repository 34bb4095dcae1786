//! Krylov solvers of the tangential problem, for large areas: every iteration one product D·v
//! over the whole area (FFT) or over the contact set (lattice tables), instead of the row-at-a-
//! time updates of Gauss–Seidel.
//!
//! * [`transient_cg`]: one transient step. The problem is the convex one of `transient.rs`
//!   (min ½ pᵀDp + bᵀp on the discs). Its active-set Newton system is symmetric positive
//!   definite: in stick both components of p are free, S = 0; in slip p stays on its bound,
//!   p = g n, and only the tangential component t = n⊥ moves, with the equation t·S = 0 and the
//!   curvature λ/g (λ = −n·S = |S|) of the bound — the Hessian of the Lagrangian on the
//!   constraint's tangent. Conjugate gradients on that system, the sets checked and S
//!   recomputed every few iterations and the CG restarted when they change: Vollebregt's
//!   TangCG (CONTACT; Vollebregt 2014, J. Optim. Theory Appl. 162, 1–23, §5), with the
//!   natural residual of the other solvers as the stopping test.
//! * [`steady_gmres`]: steady rolling, S = W′ + Σ_j c_j (D p)(x + j l) (the stationary limit of
//!   the transient steps, `steady.rs`), whose Jacobian D M is not symmetric: the same active-set
//!   Newton system solved by restarted GMRES, right-preconditioned by the transport's inverse
//!   M⁻¹ along each lattice row (the tractions built up from the leading edge), the sets checked
//!   at each restart. Newton–Krylov in place of CONTACT's SteadyGS (Vollebregt 2014 §4), whose
//!   element-by-element sweeps cannot use a fast product.
pub use crate::contact::influence::ProductKind;
use crate::contact::influence::{apply_tangential4, apply_tangential_at, Block, FftWork, Segments};
use crate::contact::Kernel;

/// D·p on the contact set for the Krylov solvers, read at a contact node shifted by s ≤ 3.
#[derive(Debug, Clone)]
pub(crate) struct TangProduct {
    kind: ProductKind,
    pub(crate) fft: Option<FftWork>,
    /// (tables) the contact set: its segments and its nodes; u per shift, node-indexed.
    segs: Segments,
    clist: Vec<usize>,
    in_c: Vec<bool>,
    ux: Vec<Vec<f64>>,
    uy: Vec<Vec<f64>>,
    shifts: usize,
    pub products: usize,
}

impl TangProduct {
    /// Products on the contact set `clist` (nodes with a traction bound), read at shifts
    /// 0..`shifts`.
    pub(crate) fn new(k: &Kernel, kind: ProductKind, clist: &[usize], shifts: usize) -> Self {
        let n = k.mesh.n();
        let mut mask = vec![false; n];
        for &q in clist {
            mask[q] = true;
        }
        let tables = kind == ProductKind::Tables;
        TangProduct {
            kind,
            fft: (!tables).then(|| k.fft.work()),
            segs: if tables {
                Segments::from_mask(&k.mesh, &mask)
            } else {
                Segments::default()
            },
            clist: clist.to_vec(),
            in_c: mask,
            ux: if tables {
                vec![vec![0.0; n]; shifts]
            } else {
                Vec::new()
            },
            uy: if tables {
                vec![vec![0.0; n]; shifts]
            } else {
                Vec::new()
            },
            shifts,
            products: 0,
        }
    }

    /// u = D p (p node-indexed, zero off the contact set).
    pub(crate) fn apply(&mut self, k: &Kernel, px: &[f64], py: &[f64]) {
        self.products += 1;
        match self.kind {
            ProductKind::Fft => {
                let w = self.fft.as_mut().expect("FFT scratch");
                k.fft.tangential(w, px, py);
            }
            ProductKind::Tables => {
                let mesh = &k.mesh;
                let (ux0, uy0) = (&mut self.ux[0], &mut self.uy[0]);
                for g4 in self.clist.chunks(4) {
                    let ks = [0, 1, 2, 3].map(|i| g4.get(i).copied().unwrap_or(g4[0]));
                    let u = apply_tangential4(mesh, &k.tables, &self.segs, px, py, ks);
                    for (f, &q) in g4.iter().enumerate() {
                        ux0[q] = u[2 * f];
                        uy0[q] = u[2 * f + 1];
                    }
                }
                for s in 1..self.shifts {
                    for &q in &self.clist {
                        let (i, j) = mesh.index[q];
                        // (ahead in the contact set: that node's own product, already made)
                        let (vx, vy) = match mesh.node_at(i + s as i64, j) {
                            Some(a) if self.in_c[a] => (self.ux[0][a], self.uy[0][a]),
                            _ => apply_tangential_at(
                                mesh, &k.tables, &self.segs, px, py, q, s as i64,
                            ),
                        };
                        self.ux[s][q] = vx;
                        self.uy[s][q] = vy;
                    }
                }
            }
        }
    }

    /// u at contact node q, s nodes ahead, from the last `apply`.
    #[inline]
    pub(crate) fn get(&self, k: &Kernel, q: usize, s: usize) -> (f64, f64) {
        match self.kind {
            ProductKind::Fft => {
                let w = self.fft.as_ref().expect("FFT scratch");
                let at = k.fft.pos(q) + s;
                (w.grid[0][at], w.grid[1][at])
            }
            ProductKind::Tables => (self.ux[s][q], self.uy[s][q]),
        }
    }
}

/// The result of a Krylov solve: tractions, S (the solvers' S′), products, natural residual.
#[derive(Debug, Clone)]
pub(crate) struct KrylovOutcome {
    pub tx: Vec<f64>,
    pub ty: Vec<f64>,
    pub sx: Vec<f64>,
    pub sy: Vec<f64>,
    pub products: usize,
    pub residual: f64,
    pub converged: bool,
    /// (FFT products) D p of the returned tractions on the grid, x and y: the displacement a
    /// later step's transport reads ahead of each node.
    pub grid: Option<[Vec<f64>; 2]>,
}

/// Iterations of the CG between two checks of the sets (TangCG's inner iterations).
const INNER: usize = 4;

/// Node state of the active-set Newton system.
struct Sets {
    slip: Vec<bool>,
    /// Unit direction of the traction at slip nodes.
    nx: Vec<f64>,
    ny: Vec<f64>,
    /// Curvature λ/g of the bound at slip nodes (≥ 0).
    curv: Vec<f64>,
}

/// The natural residual max_I |p_I − Π(p_I − S_I/d)| (Pa) over `clist`.
fn natural_residual(
    clist: &[usize],
    g: &[f64],
    d: f64,
    tx: &[f64],
    ty: &[f64],
    sx: &[f64],
    sy: &[f64],
) -> f64 {
    let mut r: f64 = 0.0;
    for &q in clist {
        let (vx, vy) = (tx[q] - sx[q] / d, ty[q] - sy[q] / d);
        let m = vx.hypot(vy);
        let sc = if m > g[q] { g[q] / m } else { 1.0 };
        r = r.max((vx * sc - tx[q]).hypot(vy * sc - ty[q]));
    }
    if r.is_nan() {
        f64::INFINITY
    } else {
        r
    }
}

impl Sets {
    /// Slip where the traction is on its bound (within 1e-9) and S does not push it inwards.
    fn new(n: usize) -> Self {
        Sets {
            slip: vec![false; n],
            nx: vec![0.0; n],
            ny: vec![0.0; n],
            curv: vec![0.0; n],
        }
    }

    /// The sets for tractions p with slip S: stick → slip where |p| exceeds the bound (p put on
    /// it), slip → stick where S points along p (the wrong sense of slip). Returns whether any
    /// node moved; updates the directions and curvatures.
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        clist: &[usize],
        g: &[f64],
        tx: &mut [f64],
        ty: &mut [f64],
        sx: &[f64],
        sy: &[f64],
        first: bool,
    ) -> bool {
        let mut moved = false;
        for &q in clist {
            let m = tx[q].hypot(ty[q]);
            if !self.slip[q] {
                if m > g[q] || (first && m >= g[q] * (1.0 - 1e-9) && m > 0.0) {
                    let sc = g[q] / m;
                    tx[q] *= sc;
                    ty[q] *= sc;
                    self.slip[q] = true;
                    moved = true;
                }
            } else if sx[q] * tx[q] + sy[q] * ty[q] > 0.0 || m == 0.0 {
                self.slip[q] = false;
                moved = true;
            }
            if self.slip[q] {
                let m = tx[q].hypot(ty[q]);
                self.nx[q] = tx[q] / m;
                self.ny[q] = ty[q] / m;
                let lam = -(sx[q] * self.nx[q] + sy[q] * self.ny[q]);
                self.curv[q] = lam.max(0.0) / g[q];
            }
        }
        moved
    }

    /// v projected onto the unknowns' space: unchanged at stick nodes, its tangential part at
    /// slip nodes.
    #[inline]
    fn project(&self, q: usize, vx: f64, vy: f64) -> (f64, f64) {
        if self.slip[q] {
            let (tx, ty) = (-self.ny[q], self.nx[q]);
            let c = tx * vx + ty * vy;
            (c * tx, c * ty)
        } else {
            (vx, vy)
        }
    }
}

/// Put the slip tractions back on their bound after a step along the tangent.
fn renormalise(clist: &[usize], sets: &Sets, g: &[f64], tx: &mut [f64], ty: &mut [f64]) {
    for &q in clist {
        if sets.slip[q] {
            let m = tx[q].hypot(ty[q]);
            if m > 0.0 {
                tx[q] *= g[q] / m;
                ty[q] *= g[q] / m;
            }
        }
    }
}

/// One transient tangential step S = b + D p by TangCG-type conjugate gradients (module doc).
/// `clist`: the contact nodes (g > 0), ascending; `init`: the starting tractions (projected onto
/// the discs here). `max_products` bounds the work.
#[allow(clippy::too_many_arguments)]
pub(crate) fn transient_cg(
    k: &Kernel,
    kind: ProductKind,
    clist: &[usize],
    g: &[f64],
    bx: &[f64],
    by: &[f64],
    init: (&[f64], &[f64]),
    tol: f64,
    max_products: usize,
) -> KrylovOutcome {
    let n = k.mesh.n();
    let d = k.tables.get(Block::B11, 0, 0);
    let gmax = clist.iter().map(|&q| g[q]).fold(0.0, f64::max);
    let mut prod = TangProduct::new(k, kind, clist, 1);
    let (mut tx, mut ty) = (vec![0.0; n], vec![0.0; n]);
    for &q in clist {
        let (x, y) = super::project(init.0[q], init.1[q], g[q]);
        tx[q] = x;
        ty[q] = y;
    }
    let (mut sx, mut sy) = (vec![0.0; n], vec![0.0; n]);
    let mut sets = Sets::new(n);
    // CG vectors (node-indexed): residual r = −F, preconditioned z, direction v, q = H v.
    let (mut rx, mut ry) = (vec![0.0; n], vec![0.0; n]);
    let (mut zx, mut zy) = (vec![0.0; n], vec![0.0; n]);
    let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
    let (mut qx, mut qy) = (vec![0.0; n], vec![0.0; n]);
    let mut first = true;
    let mut rz_old = 0.0;
    let mut restart = true;
    let mut residual;
    loop {
        // Exact S at the current tractions, the residual, the sets.
        prod.apply(k, &tx, &ty);
        for &q in clist {
            let (ux, uy) = prod.get(k, q, 0);
            sx[q] = bx[q] + ux;
            sy[q] = by[q] + uy;
        }
        residual = natural_residual(clist, g, d, &tx, &ty, &sx, &sy) / gmax;
        if residual <= tol || prod.products >= max_products || !residual.is_finite() {
            break;
        }
        let moved = sets.update(clist, g, &mut tx, &mut ty, &sx, &sy, first);
        first = false;
        if moved {
            // (the tractions put on their bound changed p: S again, exactly)
            restart = true;
            prod.apply(k, &tx, &ty);
            for &q in clist {
                let (ux, uy) = prod.get(k, q, 0);
                sx[q] = bx[q] + ux;
                sy[q] = by[q] + uy;
            }
            for &q in clist {
                if sets.slip[q] {
                    let lam = -(sx[q] * sets.nx[q] + sy[q] * sets.ny[q]);
                    sets.curv[q] = lam.max(0.0) / g[q];
                }
            }
        }
        for &q in clist {
            (rx[q], ry[q]) = sets.project(q, -sx[q], -sy[q]);
        }
        for _ in 0..INNER {
            // z = M⁻¹ r: the diagonal of the Newton matrix (d, or d + λ/g along the tangent)
            let mut rz = 0.0;
            for &q in clist {
                let dd = if sets.slip[q] { d + sets.curv[q] } else { d };
                zx[q] = rx[q] / dd;
                zy[q] = ry[q] / dd;
                rz += rx[q] * zx[q] + ry[q] * zy[q];
            }
            let beta = if restart || rz_old == 0.0 {
                0.0
            } else {
                rz / rz_old
            };
            restart = false;
            rz_old = rz;
            for &q in clist {
                vx[q] = zx[q] + beta * vx[q];
                vy[q] = zy[q] + beta * vy[q];
            }
            prod.apply(k, &vx, &vy);
            let (mut vq, mut rv) = (0.0, 0.0);
            for &q in clist {
                let (ux, uy) = prod.get(k, q, 0);
                let (mut hx, mut hy) = sets.project(q, ux, uy);
                if sets.slip[q] {
                    hx += sets.curv[q] * vx[q];
                    hy += sets.curv[q] * vy[q];
                }
                qx[q] = hx;
                qy[q] = hy;
                vq += vx[q] * hx + vy[q] * hy;
                rv += rx[q] * vx[q] + ry[q] * vy[q];
            }
            if vq.is_nan() || vq <= 0.0 || rz == 0.0 {
                restart = true;
                break;
            }
            let alpha = rv / vq;
            for &q in clist {
                tx[q] += alpha * vx[q];
                ty[q] += alpha * vy[q];
                rx[q] -= alpha * qx[q];
                ry[q] -= alpha * qy[q];
            }
            if prod.products + 1 >= max_products {
                break;
            }
        }
        renormalise(clist, &sets, g, &mut tx, &mut ty);
    }
    KrylovOutcome {
        products: prod.products,
        converged: residual <= tol,
        residual,
        tx,
        ty,
        sx,
        sy,
        grid: prod.fft.map(|w| w.grid),
    }
}

/// Steady rolling S = W′ + Σ_{j=0..k} c_j (D p)(x + j l), c_0 = 1 (module doc), by active-set
/// Newton steps solved with GMRES(m), right-preconditioned by the diagonal and M⁻¹ along the
/// rows. `w`: (W′_x, W′_y) at the nodes; `c`: the c_j; `order`: the contact nodes by lattice
/// row, each row from the leading edge (+x) back (the order in which M⁻¹ is applied).
#[allow(clippy::too_many_arguments)]
pub(crate) fn steady_gmres(
    k: &Kernel,
    kind: ProductKind,
    clist: &[usize],
    g: &[f64],
    wx: &[f64],
    wy: &[f64],
    c: &[f64],
    init: (&[f64], &[f64]),
    tol: f64,
    max_products: usize,
    restart_len: usize,
) -> KrylovOutcome {
    let mesh = &k.mesh;
    let n = mesh.n();
    let d = k.tables.get(Block::B11, 0, 0);
    let gmax = clist.iter().map(|&q| g[q]).fold(0.0, f64::max);
    let mut prod = TangProduct::new(k, kind, clist, c.len());
    let mut in_c = vec![false; n];
    for &q in clist {
        in_c[q] = true;
    }
    // Per contact node (by its place in `clist`) the places of the contact nodes j = 1..k
    // ahead (usize::MAX where none).
    let kk = c.len() - 1;
    let ahead: Vec<[usize; 3]> = clist
        .iter()
        .map(|&q| {
            let (i, j) = mesh.index[q];
            let mut a = [usize::MAX; 3];
            for (s, slot) in a.iter_mut().enumerate().take(kk) {
                if let Some(t) = mesh.node_at(i + s as i64 + 1, j).filter(|&t| in_c[t]) {
                    *slot = clist.binary_search(&t).expect("a contact node");
                }
            }
            a
        })
        .collect();
    // Leading edge first along each row: the order of the recurrence M⁻¹ (clist is row by
    // row with i ascending, so each row reversed).
    let mut rec: Vec<usize> = Vec::with_capacity(clist.len());
    {
        let mut a = 0;
        while a < clist.len() {
            let j = mesh.index[clist[a]].1;
            let mut b = a;
            while b < clist.len() && mesh.index[clist[b]].1 == j {
                b += 1;
            }
            rec.extend((a..b).rev());
            a = b;
        }
    }
    let (mut tx, mut ty) = (vec![0.0; n], vec![0.0; n]);
    for &q in clist {
        let (x, y) = super::project(init.0[q], init.1[q], g[q]);
        tx[q] = x;
        ty[q] = y;
    }
    let (mut sx, mut sy) = (vec![0.0; n], vec![0.0; n]);
    let mut sets = Sets::new(n);
    let slip_of = |prod: &TangProduct, sx: &mut [f64], sy: &mut [f64]| {
        for &q in clist {
            let (mut vx, mut vy) = (wx[q], wy[q]);
            for (s, &cs) in c.iter().enumerate() {
                let (ux, uy) = prod.get(k, q, s);
                vx += cs * ux;
                vy += cs * uy;
            }
            sx[q] = vx;
            sy[q] = vy;
        }
    };
    let m = restart_len.max(1);
    let nc = clist.len();
    // Krylov basis: m + 1 vectors of 2 N_c (compact, clist order), and the preconditioned ones.
    let mut basis: Vec<Vec<f64>> = vec![vec![0.0; 2 * nc]; m + 1];
    let mut zb: Vec<Vec<f64>> = vec![vec![0.0; 2 * nc]; m];
    let mut hess = vec![0.0; (m + 1) * m];
    let (mut px, mut py) = (vec![0.0; n], vec![0.0; n]);
    let mut first = true;
    let mut residual;
    // Right preconditioner: z = R y, diagonal then M⁻¹ along the rows (leading edge first; the
    // slip nodes' tangent projection, the recurrence through the stick nodes only).
    let precondition = |sets: &Sets, y: &[f64], z: &mut [f64]| {
        for &a in &rec {
            let q = clist[a];
            let (mut zx, mut zy);
            if sets.slip[q] {
                let dd = d + sets.curv[q];
                (zx, zy) = sets.project(q, y[2 * a] / dd, y[2 * a + 1] / dd);
            } else {
                (zx, zy) = (y[2 * a] / d, y[2 * a + 1] / d);
                for (s, &b) in ahead[a].iter().enumerate().take(kk) {
                    if b != usize::MAX {
                        zx -= c[s + 1] * z[2 * b];
                        zy -= c[s + 1] * z[2 * b + 1];
                    }
                }
            }
            z[2 * a] = zx;
            z[2 * a + 1] = zy;
        }
    };
    loop {
        prod.apply(k, &tx, &ty);
        slip_of(&prod, &mut sx, &mut sy);
        residual = natural_residual(clist, g, d, &tx, &ty, &sx, &sy) / gmax;
        if residual <= tol || prod.products >= max_products || !residual.is_finite() {
            break;
        }
        if sets.update(clist, g, &mut tx, &mut ty, &sx, &sy, first) {
            prod.apply(k, &tx, &ty);
            slip_of(&prod, &mut sx, &mut sy);
            for &q in clist {
                if sets.slip[q] {
                    let lam = -(sx[q] * sets.nx[q] + sy[q] * sets.ny[q]);
                    sets.curv[q] = lam.max(0.0) / g[q];
                }
            }
        }
        first = false;
        // GMRES(m) on J Δ = −F, J Δ = P(D M Δ) + Λ Δ, Δ = R y.
        let mut beta = 0.0;
        for (a, &q) in clist.iter().enumerate() {
            let (fx, fy) = sets.project(q, -sx[q], -sy[q]);
            basis[0][2 * a] = fx;
            basis[0][2 * a + 1] = fy;
            beta += fx * fx + fy * fy;
        }
        beta = beta.sqrt();
        if beta == 0.0 {
            break;
        }
        basis[0].iter_mut().for_each(|v| *v /= beta);
        let mut g_rhs = vec![0.0; m + 1];
        g_rhs[0] = beta;
        let mut cs = vec![0.0; m];
        let mut sn = vec![0.0; m];
        let mut used = 0;
        for it in 0..m {
            if prod.products + 1 >= max_products {
                break;
            }
            precondition(&sets, &basis[it], &mut zb[it]);
            let z = &zb[it];
            for (a, &q) in clist.iter().enumerate() {
                px[q] = z[2 * a];
                py[q] = z[2 * a + 1];
            }
            prod.apply(k, &px, &py);
            let mut w = vec![0.0; 2 * nc];
            for (a, &q) in clist.iter().enumerate() {
                let (mut vx, mut vy) = (0.0, 0.0);
                for (s, &cs_) in c.iter().enumerate() {
                    let (ux, uy) = prod.get(k, q, s);
                    vx += cs_ * ux;
                    vy += cs_ * uy;
                }
                let (mut hx, mut hy) = sets.project(q, vx, vy);
                if sets.slip[q] {
                    hx += sets.curv[q] * px[q];
                    hy += sets.curv[q] * py[q];
                }
                w[2 * a] = hx;
                w[2 * a + 1] = hy;
            }
            // modified Gram–Schmidt
            for i in 0..=it {
                let h: f64 = w.iter().zip(&basis[i]).map(|(a, b)| a * b).sum();
                hess[i * m + it] = h;
                for (wv, bv) in w.iter_mut().zip(&basis[i]) {
                    *wv -= h * bv;
                }
            }
            let hn = w.iter().map(|v| v * v).sum::<f64>().sqrt();
            hess[(it + 1) * m + it] = hn;
            // Givens rotations
            for i in 0..it {
                let (a, b) = (hess[i * m + it], hess[(i + 1) * m + it]);
                hess[i * m + it] = cs[i] * a + sn[i] * b;
                hess[(i + 1) * m + it] = -sn[i] * a + cs[i] * b;
            }
            let (a, b) = (hess[it * m + it], hess[(it + 1) * m + it]);
            let r = a.hypot(b);
            (cs[it], sn[it]) = if r > 0.0 { (a / r, b / r) } else { (1.0, 0.0) };
            hess[it * m + it] = r;
            hess[(it + 1) * m + it] = 0.0;
            g_rhs[it + 1] = -sn[it] * g_rhs[it];
            g_rhs[it] *= cs[it];
            used = it + 1;
            if hn > 0.0 {
                for (bv, wv) in basis[it + 1].iter_mut().zip(&w) {
                    *bv = wv / hn;
                }
            }
            // GMRES's own residual: stop the inner solve at a tenth of the outer residual
            if g_rhs[it + 1].abs() <= 0.1 * beta || hn == 0.0 {
                break;
            }
        }
        // y from the triangle, Δ = Σ y_i z_i
        let mut y = vec![0.0; used];
        for i in (0..used).rev() {
            let mut s = g_rhs[i];
            for j in i + 1..used {
                s -= hess[i * m + j] * y[j];
            }
            y[i] = s / hess[i * m + i];
        }
        for (a, &q) in clist.iter().enumerate() {
            let (mut dx, mut dy) = (0.0, 0.0);
            for (i, &yi) in y.iter().enumerate() {
                dx += yi * zb[i][2 * a];
                dy += yi * zb[i][2 * a + 1];
            }
            tx[q] += dx;
            ty[q] += dy;
        }
        renormalise(clist, &sets, g, &mut tx, &mut ty);
    }
    KrylovOutcome {
        products: prod.products,
        converged: residual <= tol,
        residual,
        tx,
        ty,
        sx,
        sy,
        grid: None,
    }
}

/// b′ = W/a₀ + Σ_{j≥1} (a_j/a₀) (D p_{n+1−j})(x + j l) at the contact nodes by FFT products (one
/// per level; `transient::carried_rhs` is the same on the tables).
pub(crate) fn carried_rhs_fft(
    k: &Kernel,
    roll: &super::Rolling,
    contact: &[bool],
    levels: &super::History<'_>,
    a: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let mesh = &k.mesh;
    let n = mesh.n();
    let l = mesh.l;
    let mut bx = vec![0.0; n];
    let mut by = vec![0.0; n];
    for q in 0..n {
        if contact[q] {
            bx[q] = l * (roll.creep_x - mesh.y[q] * roll.spin) / a[0];
            by[q] = l * (roll.creep_y + mesh.x[q] * roll.spin) / a[0];
        }
    }
    let mut w = k.fft.work();
    for (j, &(px, py)) in levels.iter().enumerate() {
        if px.iter().chain(py).all(|&v| v == 0.0) {
            continue;
        }
        k.fft.tangential(&mut w, px, py);
        let c = a[j + 1] / a[0];
        for q in 0..n {
            if contact[q] {
                let at = k.fft.pos(q) + j + 1;
                bx[q] += c * w.grid[0][at];
                by[q] += c * w.grid[1][at];
            }
        }
    }
    (bx, by)
}

#[cfg(test)]
mod tests {
    use super::ProductKind;
    use crate::contact::tangential::{
        solve_steady_krylov, solve_steady_pseudo_time, solve_transient, solve_transient_krylov,
        Rolling, Scheme,
    };
    use crate::{solve_normal, Kernel, NormalLoad};

    /// The paper's wheel on rail at l = 1 mm (12 × 9 mm area), over a rail with a 10 µm, 40 mm
    /// sinusoid shifted by `s` (m): a non-Hertzian pressure.
    fn case(amp: f64, s: f64) -> (Kernel, Vec<f64>) {
        let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
        let m = &k.mesh;
        let h: Vec<f64> = (0..m.n())
            .map(|q| {
                m.x[q].powi(2) / 1.0
                    + m.y[q].powi(2) / 0.6
                    + amp * (2.0 * std::f64::consts::PI * (m.x[q] + s) / 0.04).sin()
            })
            .collect();
        let p = solve_normal(&k, &h, NormalLoad::Force(100e3), None, 1e-12, 2000)
            .unwrap()
            .pressure;
        (k, p)
    }

    fn diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn transient_cg_equals_gauss_seidel_step_by_step_from_rest() {
        // Six steps from rest on a corrugated rail (the pressure changing every step), with
        // spin and lateral creepage: the CG on either product gives the Gauss–Seidel tractions
        // and slip to the tolerance, for every scheme.
        let tol = 1e-9;
        let roll = Rolling {
            creep_x: 1.5e-3,
            creep_y: -5e-4,
            spin: 0.4,
            friction: 0.35,
        };
        for scheme in [Scheme::Paper, Scheme::Bdf2, Scheme::Bdf3] {
            for kind in [ProductKind::Tables, ProductKind::Fft] {
                let mut levels: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
                let mut worst: f64 = 0.0;
                for step in 0..6 {
                    let (k, pz) = case(10e-6, step as f64 * 1e-3);
                    let hist: Vec<(&[f64], &[f64])> =
                        levels.iter().map(|(x, y)| (&x[..], &y[..])).collect();
                    let gs =
                        solve_transient(&k, &pz, &roll, &hist, None, scheme, tol, 10000).unwrap();
                    let cg = solve_transient_krylov(
                        &k, &pz, &roll, &hist, None, scheme, tol, 5000, kind,
                    )
                    .unwrap();
                    let g = 0.35 * pz.iter().copied().fold(0.0, f64::max);
                    let d = k.tables.get(crate::contact::Block::B11, 0, 0);
                    let dt = diff(&gs.tx, &cg.tx).max(diff(&gs.ty, &cg.ty)) / g;
                    let ds = diff(&gs.sx, &cg.sx).max(diff(&gs.sy, &cg.sy)) / (d * g);
                    assert!(cg.residual <= tol);
                    assert!(
                        dt < 50.0 * tol,
                        "{scheme:?} {kind:?} step {step}: dt {dt:e}"
                    );
                    assert!(
                        ds < 200.0 * tol,
                        "{scheme:?} {kind:?} step {step}: ds {ds:e}"
                    );
                    assert!((gs.force_x - cg.force_x).abs() < 1e-6 * 35e3);
                    worst = worst.max(dt);
                    levels.insert(0, (gs.tx, gs.ty));
                    levels.truncate(3);
                }
                eprintln!("transient {scheme:?} {kind:?}: max |dt|/g {worst:.1e}");
            }
        }
    }

    #[test]
    fn steady_newton_gmres_equals_the_pseudo_time_solver() {
        // Smooth (Hertzian) and corrugated pressures, creepage with and without spin, every
        // scheme, both products: the same steady tractions to the tolerance.
        let tol = 1e-9;
        for (amp, roll) in [
            (
                0.0,
                Rolling {
                    creep_x: 2e-3,
                    creep_y: 0.0,
                    spin: 0.0,
                    friction: 0.35,
                },
            ),
            (
                10e-6,
                Rolling {
                    creep_x: 1e-3,
                    creep_y: 2e-4,
                    spin: 0.3,
                    friction: 0.3,
                },
            ),
        ] {
            let (k, pz) = case(amp, 0.0);
            let g = roll.friction * pz.iter().copied().fold(0.0, f64::max);
            for scheme in [Scheme::Paper, Scheme::Bdf2, Scheme::Bdf3] {
                let old =
                    solve_steady_pseudo_time(&k, &pz, &roll, None, scheme, tol, 100000).unwrap();
                for kind in [ProductKind::Tables, ProductKind::Fft] {
                    let new =
                        solve_steady_krylov(&k, &pz, &roll, None, scheme, tol, 5000, kind).unwrap();
                    let dt = diff(&old.tx, &new.tx).max(diff(&old.ty, &new.ty)) / g;
                    eprintln!(
                        "steady amp {amp:e} {scheme:?} {kind:?}: {} products, dt {dt:.1e}, \
                         F_x {} vs {}",
                        new.iterations, new.force_x, old.force_x
                    );
                    assert!(new.residual <= tol);
                    assert!(dt < 1e-7, "{scheme:?} {kind:?}: dt {dt:e}");
                    assert_eq!(new.stick.len(), old.stick.len());
                }
            }
        }
    }
}
