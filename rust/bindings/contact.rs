//! The contact kernel's classes: `ContactKernel` (area, tables, the iterative solvers),
//! `TransientStepper`, the two solution classes, `archard_wear`. Each method converts its
//! arguments, releases the GIL for the kernel call and hands its result or error on.
#![allow(non_snake_case)] // the Python names carry their units (normal_force_N, ...)
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

use super::arrays::{count, direction, pair, slice, slice_opt};
use crate::contact::{
    normal, tangential, wear, Kernel, NormalLoad, NormalResult, Rolling, RollingMode, Scheme,
    Stepper, StepperHistory, StepperMode, TangentialResult,
};
use crate::error::{KernelError, Result};

/// A frozen result class: every field a read-only property, built from the kernel's result
/// struct by moving its arrays into numpy. One declaration per field (the stub in _core.pyi is
/// checked against the class by `make lint`).
macro_rules! solution {
    (
        $(#[$doc:meta])*
        $name:ident from $src:ty {
            arrays { $($arr:ident: $aty:ty = $afield:ident),* $(,)? }
            scalars { $($sc:ident: $sty:ty = $sfield:ident),* $(,)? }
        }
    ) => {
        $(#[$doc])*
        #[pyclass(frozen, module = "railcorr._core")]
        pub struct $name {
            $(#[pyo3(get)] $arr: Py<PyArray1<$aty>>,)*
            $(#[pyo3(get)] $sc: $sty,)*
        }

        impl $name {
            fn new(py: Python<'_>, r: $src) -> Self {
                $name {
                    $($arr: r.$afield.into_pyarray(py).unbind(),)*
                    $($sc: r.$sfield,)*
                }
            }
        }

        #[pymethods]
        impl $name {
            fn __repr__(&self) -> String {
                let fields: Vec<String> =
                    vec![$(format!(concat!(stringify!($sc), "={:?}"), self.$sc)),*];
                format!(concat!(stringify!($name), "({})"), fields.join(", "))
            }
        }
    };
}

solution! {
    /// Solution of the normal contact problem (eqs 5-7).
    NormalSolution from NormalResult {
        arrays {
            pressure: f64 = pressure,
            contact: bool = contact,
            gap: f64 = gap,
        }
        scalars {
            approach_m: f64 = approach,
            normal_force_N: f64 = normal_force,
            contact_area_m2: f64 = contact_area,
            max_pressure_Pa: f64 = max_pressure,
            iterations: usize = iterations,
            residual: f64 = residual,
            touches_boundary: bool = touches_boundary,
        }
    }
}

solution! {
    /// Solution of the tangential contact problem (eqs 8-11).
    TangentialSolution from TangentialResult {
        arrays {
            traction_x: f64 = tx,
            traction_y: f64 = ty,
            slip_x: f64 = sx,
            slip_y: f64 = sy,
            stick: bool = stick,
        }
        scalars {
            force_x_N: f64 = force_x,
            force_y_N: f64 = force_y,
            spin_moment_Nm: f64 = spin_moment,
            stick_fraction: f64 = stick_fraction,
            iterations: usize = iterations,
            residual: f64 = residual,
        }
    }
}

/// The prescribed normal load: exactly one of approach and force; a series compliance only
/// with the approach (the free approach δ₀ of δ = δ₀ − c Fn).
fn normal_load(
    approach_m: Option<f64>,
    normal_force_N: Option<f64>,
    compliance_m_N: Option<f64>,
) -> Result<NormalLoad> {
    match (approach_m, normal_force_N, compliance_m_N) {
        (Some(d), None, None) => Ok(NormalLoad::Approach(d)),
        (Some(d), None, Some(c)) => Ok(NormalLoad::Compliant {
            approach: d,
            compliance: c,
        }),
        (None, Some(f), None) => Ok(NormalLoad::Force(f)),
        (None, f, Some(_)) => Err(KernelError::config(
            "compliance_m_N",
            if f.is_some() {
                "a series compliance goes with approach_m (the free approach), not with \
                 normal_force_N"
            } else {
                "a series compliance needs approach_m (the free approach), got none"
            },
        )),
        (a, _, _) => Err(KernelError::config(
            "normal_force_N",
            format!(
                "give exactly one of approach_m and normal_force_N, got {}",
                if a.is_some() { "both" } else { "neither" }
            ),
        )),
    }
}

/// The tractions of the steps before the previous one (most recent first), x and y paired.
#[allow(clippy::type_complexity)]
fn older_levels(
    older_tx: &Option<Vec<PyReadonlyArray1<'_, f64>>>,
    older_ty: &Option<Vec<PyReadonlyArray1<'_, f64>>>,
) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
    let (xs, ys) = match (older_tx, older_ty) {
        (None, None) => return Ok(Vec::new()),
        (Some(x), Some(y)) => (x, y),
        (Some(_), None) => {
            return Err(KernelError::config(
                "older_ty",
                "must be given together with older_tx",
            ))
        }
        (None, Some(_)) => {
            return Err(KernelError::config(
                "older_tx",
                "must be given together with older_ty",
            ))
        }
    };
    if xs.len() != ys.len() {
        return Err(KernelError::config(
            "older_ty",
            format!(
                "must hold as many arrays as older_tx ({}), got {}",
                xs.len(),
                ys.len()
            ),
        ));
    }
    xs.iter()
        .zip(ys)
        .enumerate()
        .map(|(j, (x, y))| {
            Ok((
                slice(&format!("older_tx[{j}]"), x)?.to_vec(),
                slice(&format!("older_ty[{j}]"), y)?.to_vec(),
            ))
        })
        .collect()
}

/// Hexagonal potential area on the equilateral-triangle lattice with its influence tables.
#[pyclass(frozen, module = "railcorr._core")]
pub struct ContactKernel {
    kernel: Kernel,
    #[pyo3(get)]
    node_x: Py<PyArray1<f64>>,
    #[pyo3(get)]
    node_y: Py<PyArray1<f64>>,
    #[pyo3(get)]
    node_index: Py<PyArray2<i64>>,
    #[pyo3(get)]
    boundary_x: Py<PyArray1<f64>>,
    #[pyo3(get)]
    boundary_y: Py<PyArray1<f64>>,
}

#[pymethods]
impl ContactKernel {
    #[new]
    fn new(
        py: Python<'_>,
        element_size_m: f64,
        half_length_m: f64,
        half_width_m: f64,
        youngs_modulus_Pa: f64,
        poisson_ratio: f64,
    ) -> PyResult<Self> {
        let kernel = py.detach(|| {
            Kernel::new(
                element_size_m,
                half_length_m,
                half_width_m,
                youngs_modulus_Pa,
                poisson_ratio,
            )
        })?;
        let m = kernel.mesh();
        let idx: Vec<i64> = m.index.iter().flat_map(|&(i, j)| [i, j]).collect();
        Ok(ContactKernel {
            node_x: m.x.clone().into_pyarray(py).unbind(),
            node_y: m.y.clone().into_pyarray(py).unbind(),
            node_index: idx.into_pyarray(py).reshape([m.n(), 2])?.unbind(),
            boundary_x: m.boundary_x.clone().into_pyarray(py).unbind(),
            boundary_y: m.boundary_y.clone().into_pyarray(py).unbind(),
            kernel,
        })
    }

    #[getter]
    fn element_size_m(&self) -> f64 {
        self.kernel.mesh().l
    }
    #[getter]
    fn half_length_m(&self) -> f64 {
        self.kernel.mesh().half_length
    }
    #[getter]
    fn half_width_m(&self) -> f64 {
        self.kernel.mesh().half_width
    }
    #[getter]
    fn youngs_modulus_Pa(&self) -> f64 {
        self.kernel.youngs_modulus()
    }
    #[getter]
    fn poisson_ratio(&self) -> f64 {
        self.kernel.poisson_ratio()
    }
    #[getter]
    fn shear_modulus_Pa(&self) -> f64 {
        self.kernel.shear_modulus()
    }
    #[getter]
    fn n_nodes(&self) -> usize {
        self.kernel.mesh().n()
    }
    #[getter]
    fn node_area_m2(&self) -> f64 {
        self.kernel.mesh().node_area()
    }
    #[getter]
    fn setup_time_s(&self) -> f64 {
        self.kernel.setup_time()
    }

    /// Dense (N, N) block D_{I i, J j}, m/Pa; i, j in {1, 2, 3}.
    fn influence_matrix<'py>(
        &self,
        py: Python<'py>,
        i: i64,
        j: i64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (i, j) = (direction("i", i)?, direction("j", j)?);
        let n = self.kernel.mesh().n();
        let m = py.detach(|| self.kernel.influence_matrix(i, j))?;
        m.into_pyarray(py).reshape([n, n])
    }

    /// The coefficient D_{i,j} for an arbitrary offset (field point minus load node), m/Pa.
    fn influence_offset(&self, i: i64, j: i64, dx_m: f64, dy_m: f64) -> PyResult<f64> {
        let (i, j) = (direction("i", i)?, direction("j", j)?);
        Ok(self.kernel.influence_offset(i, j, dx_m, dy_m)?)
    }

    #[pyo3(signature = (h, *, approach_m=None, normal_force_N=None, compliance_m_N=None,
                        initial_pressure=None, tol=1e-10, max_iter=1000))]
    #[allow(clippy::too_many_arguments)]
    fn solve_normal(
        &self,
        py: Python<'_>,
        h: PyReadonlyArray1<'_, f64>,
        approach_m: Option<f64>,
        normal_force_N: Option<f64>,
        compliance_m_N: Option<f64>,
        initial_pressure: Option<PyReadonlyArray1<'_, f64>>,
        tol: f64,
        max_iter: i64,
    ) -> PyResult<NormalSolution> {
        let load = normal_load(approach_m, normal_force_N, compliance_m_N)?;
        let max_iter = count("max_iter", max_iter)?;
        let hs = slice("h", &h)?;
        let p0 = slice_opt("initial_pressure", &initial_pressure)?;
        let k = &self.kernel;
        let r = py.detach(|| normal::solve_normal(k, hs, load, p0, tol, max_iter))?;
        Ok(NormalSolution::new(py, r))
    }

    #[pyo3(signature = (pressure, *, creepage_x, creepage_y, spin_per_m, friction,
                        previous_tx=None, previous_ty=None, older_tx=None, older_ty=None,
                        steady=false, initial_tx=None, initial_ty=None, scheme="bdf3",
                        tol=1e-10, max_iter=1000))]
    #[allow(clippy::too_many_arguments)]
    fn solve_tangential(
        &self,
        py: Python<'_>,
        pressure: PyReadonlyArray1<'_, f64>,
        creepage_x: f64,
        creepage_y: f64,
        spin_per_m: f64,
        friction: f64,
        previous_tx: Option<PyReadonlyArray1<'_, f64>>,
        previous_ty: Option<PyReadonlyArray1<'_, f64>>,
        older_tx: Option<Vec<PyReadonlyArray1<'_, f64>>>,
        older_ty: Option<Vec<PyReadonlyArray1<'_, f64>>>,
        steady: bool,
        initial_tx: Option<PyReadonlyArray1<'_, f64>>,
        initial_ty: Option<PyReadonlyArray1<'_, f64>>,
        scheme: &str,
        tol: f64,
        max_iter: i64,
    ) -> PyResult<TangentialSolution> {
        let max_iter = count("max_iter", max_iter)?;
        let scheme = Scheme::parse(scheme)?;
        let pz = slice("pressure", &pressure)?;
        let prev = pair(("previous_tx", &previous_tx), ("previous_ty", &previous_ty))?;
        let older = older_levels(&older_tx, &older_ty)?;
        if prev.is_none() && !older.is_empty() {
            return Err(KernelError::config(
                "older_tx",
                "the older steps' tractions need previous_tx/previous_ty (the last step's)",
            )
            .into());
        }
        let init = pair(("initial_tx", &initial_tx), ("initial_ty", &initial_ty))?;
        let roll = Rolling {
            creep_x: creepage_x,
            creep_y: creepage_y,
            spin: spin_per_m,
            friction,
        };
        let k = &self.kernel;
        let r = py.detach(|| {
            let init = init.as_ref().map(|(x, y)| (x.as_slice(), y.as_slice()));
            if steady {
                tangential::solve_steady(k, pz, &roll, init, scheme, tol, max_iter)
            } else {
                let history: Vec<(&[f64], &[f64])> = prev
                    .iter()
                    .chain(&older)
                    .map(|(x, y)| (x.as_slice(), y.as_slice()))
                    .collect();
                tangential::solve_transient(k, pz, &roll, &history, init, scheme, tol, max_iter)
            }
        })?;
        Ok(TangentialSolution::new(py, r))
    }

    fn __repr__(&self) -> String {
        let m = self.kernel.mesh();
        format!(
            "ContactKernel(element_size_m={}, half_length_m={}, half_width_m={}, n_nodes={})",
            m.l,
            m.half_length,
            m.half_width,
            m.n()
        )
    }
}

/// Transient rolling step after step with the state kept in Rust (rust/contact/stepper):
/// active contact and stick sets with updated Cholesky factors, u′ carried from the last step.
#[pyclass(module = "railcorr._core")]
pub struct TransientStepper {
    pub(crate) kernel: Kernel,
    pub(crate) stepper: Stepper,
    /// The history of the last `mark` (what `rewind` puts back).
    mark: Option<StepperHistory>,
}

#[pymethods]
impl TransientStepper {
    #[new]
    #[pyo3(signature = (kernel, *, scheme="bdf3", rolling="transient", mode="auto"))]
    fn new(
        kernel: PyRef<'_, ContactKernel>,
        scheme: &str,
        rolling: &str,
        mode: &str,
    ) -> PyResult<Self> {
        let scheme = Scheme::parse(scheme)?;
        let rolling = RollingMode::parse(rolling)?;
        let mode = match mode {
            "auto" => None,
            other => Some(StepperMode::parse(other)?),
        };
        let k = kernel.kernel.clone();
        let stepper = match mode {
            None => Stepper::with_scheme(&k, scheme),
            Some(m) => Stepper::with_mode(&k, scheme, m),
        }
        .with_rolling(rolling);
        Ok(TransientStepper {
            kernel: k,
            stepper,
            mark: None,
        })
    }

    /// The transport scheme of the local shift ("bdf3", "bdf2" or "paper").
    #[getter]
    fn scheme(&self) -> &'static str {
        self.stepper.scheme().name()
    }

    /// Each step's tangential problem: "transient" (non-steady) or "steady" (quasi-steady).
    #[getter]
    fn rolling(&self) -> &'static str {
        self.stepper.rolling().name()
    }

    /// How the next step is solved: "active-set" or "krylov".
    #[getter]
    fn mode(&self) -> &'static str {
        self.stepper.mode().name()
    }

    /// Steps from rest after which the stepper hands over from Krylov mode to active sets
    /// (None: its mode stays).
    #[getter]
    fn handover_steps(&self) -> Option<usize> {
        self.stepper.handover_steps()
    }

    /// One step: normal problem for `h` and the load, then the transient tangential problem.
    #[pyo3(signature = (h, *, creepage_x, creepage_y, spin_per_m, friction, approach_m=None,
                        normal_force_N=None, compliance_m_N=None, tol=1e-10, max_iter=1000,
                        want_gap=true))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        h: PyReadonlyArray1<'_, f64>,
        creepage_x: f64,
        creepage_y: f64,
        spin_per_m: f64,
        friction: f64,
        approach_m: Option<f64>,
        normal_force_N: Option<f64>,
        compliance_m_N: Option<f64>,
        tol: f64,
        max_iter: i64,
        want_gap: bool,
    ) -> PyResult<(NormalSolution, TangentialSolution)> {
        let load = normal_load(approach_m, normal_force_N, compliance_m_N)?;
        let max_iter = count("max_iter", max_iter)?;
        let hs = slice("h", &h)?;
        let roll = Rolling {
            creep_x: creepage_x,
            creep_y: creepage_y,
            spin: spin_per_m,
            friction,
        };
        let (k, st) = (&self.kernel, &mut self.stepper);
        let (nr, tr) = py.detach(|| st.step(k, hs, load, &roll, tol, max_iter, want_gap))?;
        Ok((NormalSolution::new(py, nr), TangentialSolution::new(py, tr)))
    }

    /// Back to rest (zero tractions, no warm start).
    fn reset(&mut self) {
        self.stepper.reset();
        self.mark = None;
    }

    /// Remembers the history the next step reads (the earlier steps' tractions), so that the
    /// step can be solved again after `rewind`.
    fn mark(&mut self) {
        self.mark = Some(self.stepper.history());
    }

    /// Back to the history of the last `mark`: the next step is solved as if the steps since
    /// had not been taken (to the tolerance; the warm starts are kept). The mark stays.
    fn rewind(&mut self) -> PyResult<()> {
        match &self.mark {
            Some(h) => Ok(self.stepper.restore(h)?),
            None => {
                Err(KernelError::config("rewind", "no mark() since the start or reset()").into())
            }
        }
    }

    /// Counters: steps, active-set passes, factor updates, refactorisations, fallbacks.
    #[getter]
    fn stats(&self) -> std::collections::HashMap<&'static str, usize> {
        let s = self.stepper.stats;
        [
            ("steps", s.steps),
            ("normal_passes", s.normal_passes),
            ("tangential_passes", s.tangential_passes),
            ("factor_updates", s.factor_updates),
            ("refactorisations", s.refactorisations),
            ("normal_fallbacks", s.normal_fallbacks),
            ("tangential_fallbacks", s.tangential_fallbacks),
        ]
        .into_iter()
        .collect()
    }

    /// Wall times (s) of the last step's normal and tangential problems.
    #[getter]
    fn last_times_s(&self) -> (f64, f64) {
        let s = &self.stepper.stats;
        (s.last_normal_s, s.last_tangential_s)
    }

    /// Total wall times (s) in the normal and tangential problems since creation.
    #[getter]
    fn total_times_s(&self) -> (f64, f64) {
        let s = &self.stepper.stats;
        (s.normal_s, s.tangential_s)
    }
}

/// Eq 18: dz_I = (k_w / H) p_I |S_I|, m per node for the step.
#[pyfunction]
pub fn archard_wear<'py>(
    py: Python<'py>,
    pressure: PyReadonlyArray1<'py, f64>,
    slip_x: PyReadonlyArray1<'py, f64>,
    slip_y: PyReadonlyArray1<'py, f64>,
    wear_coefficient: f64,
    hardness_Pa: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (p, sx, sy) = (
        slice("pressure", &pressure)?,
        slice("slip_x", &slip_x)?,
        slice("slip_y", &slip_y)?,
    );
    let dz = wear::archard_wear(p, sx, sy, wear_coefficient, hardness_Pa)?;
    Ok(dz.into_pyarray(py))
}
