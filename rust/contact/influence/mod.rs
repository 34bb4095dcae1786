//! Influence coefficients of pyramidal elements (paper eq 4) and their lattice tables.
//!
//! * [`integrate`]: the coefficients of one unit pyramid, integrated exactly near the load and
//!   by a Gauss rule far from it;
//! * [`tables`]: one table per block over the lattice offsets spanned by the area (every
//!   coefficient depends only on the offset);
//! * [`products`]: the products D·p over row segments of a load set, on the tables;
//! * [`fft`]: the same products over the whole area as zero-padded FFT convolutions.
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
//! spanned by the area (Δi extended by three for the shifted coefficients of eq 8) is O(N) storage.
//! Entries are stored with Δi *descending* inside a row of constant Δj, so that the coefficients
//! of node I against a row of load nodes J (i_J ascending) are one contiguous slice: the product
//! D·p is a sequence of contiguous dot products (see `docs/contact-kernel.md`).
mod fft;
mod integrate;
mod products;
mod tables;

pub use fft::{smooth_size, Convolver, FftWork, ProductKind};
pub use integrate::{gauss_legendre, Coeffs, Integrator, FAR};
pub(crate) use products::{
    apply_many, apply_tangential4, apply_tangential_at, scatter_tangential4, Segments,
};
pub use tables::{Block, Tables, MAX_SHIFT};
