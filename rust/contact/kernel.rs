//! The potential contact area with its influence tables: what every contact solver takes.
use super::influence::{Block, Convolver, Integrator, ProductKind, Tables};
use super::mesh::Mesh;
use crate::error::{self, check_positive, KernelError, Result};

/// From this many nodes on, the iterative solvers' products D·p are FFT convolutions over the
/// area, below they are the table sums over the contact set ([`Kernel::product_kind`]).
pub const FFT_MIN_NODES: usize = 1000;

/// The potential contact area with its influence-coefficient tables (built once).
///
/// Read-only outside the crate: the tables belong to the mesh and the material, and the
/// stepper's factors to all three (its fingerprint check compares l, L, W, E and ν).
#[derive(Debug, Clone)]
pub struct Kernel {
    pub(crate) mesh: Mesh,
    pub(crate) tables: Tables,
    /// The same coefficients as spectra on the zero-padded index grid (the FFT products).
    pub(crate) fft: Convolver,
    pub(crate) youngs_modulus: f64,
    pub(crate) poisson_ratio: f64,
    /// G = E / (2 (1 + ν)), the combined modulus of two identical bodies (docs/physics.md §3.1).
    pub(crate) shear_modulus: f64,
    /// Wall time of building the tables, s.
    pub(crate) setup_time: f64,
}

impl Kernel {
    /// Build the hexagonal potential area (element side `l`, half-length and half-width, m) and
    /// the influence tables for Young's modulus `e` (Pa) and Poisson's ratio `nu`.
    pub fn new(l: f64, half_length: f64, half_width: f64, e: f64, nu: f64) -> Result<Self> {
        check_positive("youngs_modulus_Pa", e)?;
        if !(nu.is_finite() && nu > 0.0 && nu < 0.5) {
            return Err(KernelError::config(
                "poisson_ratio",
                format!("must be in (0, 0.5), got {nu}"),
            ));
        }
        let t0 = std::time::Instant::now();
        let mesh = Mesh::new(l, half_length, half_width)?;
        let g = e / (2.0 * (1.0 + nu));
        let integ = Integrator::new(g, nu);
        // The self-coefficient (1 − ν)/(πG)·3√3 ln√3·l bounds every entry (within the factor
        // (1 − ν/2)/(1 − ν) < 2 of D11 over D33 at the node); it and its inverse
        // (the solvers' local stiffness) must be normal floats, or the tables would hold
        // inf/NaN (E = 1e-320) or zeros (E = 1e300 with l = 1e-10) and every solve fail obscurely.
        let d_self = integ.pyramid(l, 0.0, 0.0)[Block::B33 as usize];
        if !(d_self.is_normal() && (1.0 / d_self).is_normal()) {
            return Err(KernelError::config(
                "youngs_modulus_Pa/element_size_m",
                format!(
                    "E = {e:e} Pa with l = {l:e} m gives influence coefficients ({d_self:e} m/Pa) \
                     outside the floating-point range"
                ),
            ));
        }
        let tables = Tables::new(&mesh, &integ);
        let fft = Convolver::new(&mesh, &tables);
        Ok(Kernel {
            mesh,
            tables,
            fft,
            youngs_modulus: e,
            poisson_ratio: nu,
            shear_modulus: g,
            setup_time: t0.elapsed().as_secs_f64(),
        })
    }

    /// The potential area: the inner nodes (the unknowns) and the boundary nodes.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The influence tables (one per block, indexed by the lattice offset).
    pub fn tables(&self) -> &Tables {
        &self.tables
    }

    /// The FFT products over the whole area (grid, plans and spectra).
    pub fn fft(&self) -> &Convolver {
        &self.fft
    }

    /// The products the iterative solvers use on this area: by FFT from
    /// [`FFT_MIN_NODES`] nodes on, below on the tables (the crossover measured in
    /// docs/benchmarks.md, "CONTACT-class solvers").
    pub fn product_kind(&self) -> ProductKind {
        if self.mesh.n() >= FFT_MIN_NODES {
            ProductKind::Fft
        } else {
            ProductKind::Tables
        }
    }

    /// Young's modulus E of both bodies, Pa.
    pub fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }

    /// Poisson's ratio ν of both bodies.
    pub fn poisson_ratio(&self) -> f64 {
        self.poisson_ratio
    }

    /// G = E / (2 (1 + ν)), the combined modulus of two identical bodies (docs/physics.md §3.1), Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.shear_modulus
    }

    /// Wall time of building the tables, s.
    pub fn setup_time(&self) -> f64 {
        self.setup_time
    }

    /// Block of the direction pair (i, j), 1-based; None for the 3–τ blocks (zero here).
    pub fn block(i: usize, j: usize) -> Result<Option<Block>> {
        if !(1..=3).contains(&i) {
            return Err(KernelError::config(
                "i",
                format!("must be 1, 2 or 3, got {i}"),
            ));
        }
        if !(1..=3).contains(&j) {
            return Err(KernelError::config(
                "j",
                format!("must be 1, 2 or 3, got {j}"),
            ));
        }
        Ok(match (i.min(j), i.max(j)) {
            (3, 3) => Some(Block::B33),
            (1, 1) => Some(Block::B11),
            (2, 2) => Some(Block::B22),
            (1, 2) => Some(Block::B12),
            _ => None, // identical materials: no normal–tangential coupling
        })
    }

    /// Coefficient D_{ii, jj} at an arbitrary offset (field point minus load node), m/Pa.
    pub fn influence_offset(&self, i: usize, j: usize, dx: f64, dy: f64) -> Result<f64> {
        error::check_finite("dx_m", dx)?;
        error::check_finite("dy_m", dy)?;
        let Some(b) = Self::block(i, j)? else {
            return Ok(0.0);
        };
        let c =
            Integrator::new(self.shear_modulus, self.poisson_ratio).pyramid(self.mesh.l, dx, dy);
        Ok(c[b as usize])
    }

    /// Dense (N, N) block, row-major (row = field node I, column = load node J).
    pub fn influence_matrix(&self, i: usize, j: usize) -> Result<Vec<f64>> {
        let n = self.mesh.n();
        // 8000 nodes = 512 MB of f64: the dense form is for tests and inspection only.
        if n > 8000 {
            return Err(KernelError::config(
                "n_nodes",
                format!("dense influence matrix of {n} x {n} is too large (> 8000 nodes)"),
            ));
        }
        let b = Self::block(i, j)?;
        let mut m = vec![0.0; n * n];
        if let Some(b) = b {
            for a in 0..n {
                let (ia, ja) = self.mesh.index[a];
                for c in 0..n {
                    let (ic, jc) = self.mesh.index[c];
                    m[a * n + c] = self.tables.get(b, ia - ic, ja - jc);
                }
            }
        }
        Ok(m)
    }
}
