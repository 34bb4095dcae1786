//! railcorr contact kernel.
//!
//! Pure-Rust implementation of the non-Hertzian, non-steady wheel–rail contact model of
//! Vila Tortosa et al. (2014), §2.3: overlapping pyramidal traction elements on an
//! equilateral-triangle lattice (Kalker's variational theory). The Python bindings live in
//! [`python`] behind the `python` cargo feature, which maturin enables.

#[cfg(feature = "python")]
mod python;
