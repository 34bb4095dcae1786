//! The wheel–rail contact kernel: Kalker's variational theory on overlapping pyramidal
//! elements (Vila Tortosa et al. 2014, §2.3, eqs 4–12, 18), identical elastic half-spaces.
//!
//! One module per concern, read in the order of a step:
//! * [`mesh`]: the hexagonal potential area on the equilateral-triangle lattice;
//! * [`influence`]: the influence coefficients of the pyramids (eq 4), their lattice tables and
//!   the products D·p;
//! * [`kernel`]: [`Kernel`], the area with its tables, built once;
//! * [`normal`]: the normal problem (eqs 5–7, 12), Polonsky–Keer constrained CG;
//! * [`tangential`]: the tangential problem (eqs 8–11), one transient step and steady rolling,
//!   projected block Gauss–Seidel;
//! * [`stepper`]: transient rolling step after step by active sets on updated Cholesky factors;
//! * [`wear`]: Archard wear (eq 18).
//!
//! Conventions (SI; docs/contact-kernel.md): x rolling direction (leading edge at +x), tractions
//! and forces on the wheel, p_z ≥ 0 compressive, creepages ξ = (v_wheel − v_rail)/V.
pub mod influence;
mod kernel;
pub mod mesh;
pub mod normal;
pub mod stepper;
pub mod tangential;
pub mod wear;

pub use influence::Block;
pub use kernel::{Kernel, FFT_MIN_NODES};
pub use mesh::Mesh;
pub use normal::{solve_normal, solve_normal_with, NormalLoad, NormalResult};
pub use stepper::{RollingMode, StepStats, Stepper, StepperHistory, StepperMode, KRYLOV_MIN_NODES};
pub use tangential::{
    solve_steady, solve_steady_krylov, solve_steady_pseudo_time, solve_transient,
    solve_transient_krylov, History, ProductKind, Rolling, Scheme, TangentialResult,
};
pub use wear::archard_wear;
