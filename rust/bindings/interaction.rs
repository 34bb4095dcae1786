//! PyO3 wrapper of the compiled passage loop (`rust/interaction`), `railcorr._core.PassageLoop`.
//!
//! Built once per passage from plain dicts of numpy arrays and numbers assembled by
//! `python/railcorr/interaction/compiled.py` (copied in: a passage is ~10⁵ steps); the Kalker
//! wheels' `TransientStepper`s are borrowed mutably for each `advance` call, which releases the
//! GIL. Errors become `railcorr.errors.ConfigError` / `ConvergenceError`.
#![allow(non_snake_case)]
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::contact::TransientStepper;
use crate::contact::Scheme;
use crate::error::KernelError;
use crate::interaction::dense::Dense;
use crate::interaction::fastsim::{HertzFastsimWheel, HertzNormal, TransientFastsim};
use crate::interaction::kalker::{KalkerWheel, SurfaceSampler};
use crate::interaction::newmark::Newmark;
use crate::interaction::passage::{
    ContactModel, KalkerState, Mapper, Passage, PassageSetup, RailSide, RECORDED,
};
use crate::interaction::track::{Correction, TrackLoop, TrackMapsData, TrackPrediction};
use crate::interaction::wear::{GridToRail, LatticeToRail, RailWear};
use crate::interaction::wheelset::WheelsetData;

fn err(_py: Python<'_>, field: &str, msg: impl Into<String>) -> PyErr {
    KernelError::config(field, msg).into()
}

fn item<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| err(py, key, "missing from the passage set-up"))
}

fn f64_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<f64> {
    item(py, d, key)?
        .extract::<f64>()
        .map_err(|_| err(py, key, "must be a number"))
}

fn usize_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<usize> {
    item(py, d, key)?
        .extract::<usize>()
        .map_err(|_| err(py, key, "must be an integer >= 0"))
}

fn vec_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<f64>> {
    let a: PyReadonlyArray1<'_, f64> = item(py, d, key)?
        .extract()
        .map_err(|_| err(py, key, "must be a 1-D float64 array"))?;
    Ok(a.as_slice()
        .map_err(|_| err(py, key, "must be contiguous"))?
        .to_vec())
}

fn ivec_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<i64>> {
    let a: PyReadonlyArray1<'_, i64> = item(py, d, key)?
        .extract()
        .map_err(|_| err(py, key, "must be a 1-D int64 array"))?;
    Ok(a.as_slice()
        .map_err(|_| err(py, key, "must be contiguous"))?
        .to_vec())
}

fn uvec_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<usize>> {
    ivec_of(py, d, key)?
        .into_iter()
        .map(|v| usize::try_from(v).map_err(|_| err(py, key, format!("negative entry {v}"))))
        .collect()
}

fn mat_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<Dense> {
    let a: PyReadonlyArray2<'_, f64> = item(py, d, key)?
        .extract()
        .map_err(|_| err(py, key, "must be a 2-D float64 array"))?;
    let (r, c) = (a.shape()[0], a.shape()[1]);
    let data = a
        .as_slice()
        .map_err(|_| err(py, key, "must be C-contiguous"))?
        .to_vec();
    Ok(Dense::new(r, c, data))
}

fn pair_of(py: Python<'_>, d: &Bound<'_, PyDict>, key: &str) -> PyResult<[f64; 2]> {
    let v = vec_of(py, d, key)?;
    v.try_into()
        .map_err(|_| err(py, key, "must have 2 entries (rail 0, rail 1)"))
}

fn sub<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyDict>> {
    item(py, d, key)?
        .cast_into::<PyDict>()
        .map_err(|_| err(py, key, "must be a dict"))
}

fn side_of(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
) -> PyResult<(RailSide, Option<Py<TransientStepper>>)> {
    let ke = PyErr::from;
    let model: String = item(py, d, "model")?.extract()?;
    let wear = RailWear::new(usize_of(py, d, "wear_ny")?, usize_of(py, d, "wear_nx")?);
    let with_wear = d.get_item("mapper")?.is_some_and(|m| !m.is_none());
    match model.as_str() {
        "hertz-fastsim" => {
            let x = vec_of(py, d, "x_el")?;
            let y = vec_of(py, d, "y_el")?;
            let (dx, da) = (f64_of(py, d, "dx")?, f64_of(py, d, "dA")?);
            let l: [f64; 3] = vec_of(py, d, "l_per_a")?
                .try_into()
                .map_err(|_| err(py, "l_per_a", "must have 3 entries"))?;
            let mut fs = TransientFastsim::new(
                &x,
                &y,
                dx,
                da,
                f64_of(py, d, "friction")?,
                usize_of(py, d, "order")?,
                f64_of(py, d, "ratio_ab")?,
                l,
            )
            .map_err(ke)?;
            let hist = item(py, d, "history")?
                .cast_into::<PyList>()
                .map_err(|_| err(py, "history", "must be a list of (px, py)"))?;
            let mut h = Vec::new();
            for pair in hist.iter() {
                let (a, b): (PyReadonlyArray1<'_, f64>, PyReadonlyArray1<'_, f64>) = pair
                    .extract()
                    .map_err(|_| err(py, "history", "pairs of flat float64 arrays"))?;
                let s = |a: &PyReadonlyArray1<'_, f64>| -> PyResult<Vec<f64>> {
                    Ok(a.as_slice()
                        .map_err(|_| err(py, "history", "must be contiguous"))?
                        .to_vec())
                };
                h.push((s(&a)?, s(&b)?));
            }
            // which elements were in contact over each of those steps
            let l = item(py, d, "history_inside")?
                .cast_into::<PyList>()
                .map_err(|_| err(py, "history_inside", "must be a list of bool arrays"))?;
            let mut masks = Vec::new();
            for m in l.iter() {
                let a: PyReadonlyArray1<'_, bool> = m
                    .extract()
                    .map_err(|_| err(py, "history_inside", "flat bool arrays"))?;
                masks.push(
                    a.as_slice()
                        .map_err(|_| err(py, "history_inside", "must be contiguous"))?
                        .to_vec(),
                );
            }
            fs.set_state(h, masks, usize_of(py, d, "steps")?)
                .map_err(ke)?;
            let z_centre = vec_of(py, d, "z_centre")?;
            if z_centre.len() != wear.nx {
                return Err(err(py, "z_centre", "one height per rail node along x"));
            }
            let wheel = HertzFastsimWheel {
                hertz: HertzNormal {
                    a1: f64_of(py, d, "a1")?,
                    b1: f64_of(py, d, "b1")?,
                    d1: f64_of(py, d, "d1")?,
                },
                fastsim: fs,
                kw: f64_of(py, d, "kw")?,
                z_centre,
                spacing: f64_of(py, d, "spacing")?,
            };
            let mapper = if with_wear {
                let m = sub(py, d, "mapper")?;
                Some(Mapper::Grid(
                    GridToRail::new(
                        f64_of(py, &m, "x0")?,
                        f64_of(py, &m, "dxe")?,
                        usize_of(py, &m, "nxp")?,
                        y.len(),
                        uvec_of(py, &m, "rows")?,
                        uvec_of(py, &m, "j0")?,
                        vec_of(py, &m, "wy")?,
                        f64_of(py, &m, "spacing")?,
                        f64_of(py, &m, "dy")?,
                        wear.ny,
                        da,
                    )
                    .map_err(ke)?,
                ))
            } else {
                None
            };
            let side =
                RailSide::new(ContactModel::HertzFastsim(wheel), mapper, wear).map_err(ke)?;
            Ok((side, None))
        }
        "kalker" => {
            let stepper: Py<TransientStepper> = item(py, d, "stepper")?
                .extract()
                .map_err(|_| err(py, "stepper", "must be a railcorr._core.TransientStepper"))?;
            let sampler = SurfaceSampler {
                i0: ivec_of(py, d, "i0")?,
                wx: vec_of(py, d, "wx")?,
                r0: uvec_of(py, d, "r0")?,
                r1: uvec_of(py, d, "r1")?,
                wy: vec_of(py, d, "wy")?,
            };
            let h_geo = vec_of(py, d, "h_geo")?;
            let n_nodes = h_geo.len();
            {
                let st = stepper.bind(py).borrow();
                if st.kernel.mesh().n() != n_nodes {
                    return Err(err(
                        py,
                        "stepper",
                        format!(
                            "made for {} nodes, the wheel has {n_nodes}",
                            st.kernel.mesh().n()
                        ),
                    ));
                }
            }
            // (the scheme the Python wheel's TransientRolling was made with: its stepper's)
            let scheme_name: String = item(py, d, "scheme")?
                .extract()
                .map_err(|_| err(py, "scheme", "must be a str"))?;
            let scheme = Scheme::parse(&scheme_name).map_err(ke)?;
            if stepper.bind(py).borrow().stepper.scheme() != scheme {
                return Err(err(
                    py,
                    "scheme",
                    format!("{scheme_name:?} is not the stepper's transport scheme"),
                ));
            }
            let mut wheel = KalkerWheel::new(
                h_geo,
                sampler,
                vec_of(py, d, "z")?,
                wear.nx,
                f64_of(py, d, "friction")?,
                f64_of(py, d, "tol")?,
                usize_of(py, d, "max_iter")?,
                f64_of(py, d, "kw")?,
                item(py, d, "area_message")?.extract()?,
            )
            .map_err(ke)?;
            wheel.scheme = scheme;
            let mapper = if with_wear {
                let m = sub(py, d, "mapper")?;
                Some(Mapper::Lattice(
                    LatticeToRail::new(
                        uvec_of(py, &m, "indptr")?,
                        uvec_of(py, &m, "indices")?,
                        vec_of(py, &m, "data")?,
                        ivec_of(py, &m, "dix")?,
                        uvec_of(py, &m, "iy")?,
                        n_nodes,
                        f64_of(py, &m, "cell_area")?,
                        f64_of(py, &m, "node_area")?,
                    )
                    .map_err(ke)?,
                ))
            } else {
                None
            };
            let side = RailSide::new(ContactModel::Kalker(wheel), mapper, wear).map_err(ke)?;
            Ok((side, Some(stepper)))
        }
        other => Err(err(
            py,
            "model",
            format!("expected 'kalker' or 'hertz-fastsim', got {other:?}"),
        )),
    }
}

/// A propagator by blocks from `<prefix>_sizes`, `<prefix>_P`, `<prefix>_S_inv`
/// (`BlockPropagator.flat`).
fn newmark_of(py: Python<'_>, d: &Bound<'_, PyDict>, prefix: &str, dt: f64) -> PyResult<Newmark> {
    let sizes = uvec_of(py, d, &format!("{prefix}_sizes"))?;
    let p = vec_of(py, d, &format!("{prefix}_P"))?;
    let s_inv = vec_of(py, d, &format!("{prefix}_S_inv"))?;
    Ok(Newmark::new(&format!("{prefix}_P"), &sizes, dt, p, s_inv)?)
}

/// The track of the loop from the set-up dict (`compiled._track_setup`), at rest in `d`.
fn track_of(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<TrackLoop> {
    let dt = f64_of(py, d, "dt_s")?;
    let nm = newmark_of(py, d, "track", dt)?;
    let correction = if item(py, d, "static_correction")?.extract::<bool>()? {
        Some(Correction {
            sleeper_x: vec_of(py, d, "sleeper_x")?,
            r_grid: vec_of(py, d, "r_grid")?,
            r_table: vec_of(py, d, "r_table")?,
            pad_a: mat_of(py, d, "pad_a")?,
            basis_t: mat_of(py, d, "basis_t")?,
            phi_ptr: uvec_of(py, d, "phi_ptr")?,
            phi_col: uvec_of(py, d, "phi_col")?,
            phi_val: vec_of(py, d, "phi_val")?,
            kp: f64_of(py, d, "kp")?,
            cp: f64_of(py, d, "cp")?,
            r0: f64_of(py, d, "r0")?,
        })
    } else {
        None
    };
    let maps = TrackMapsData {
        n_dof: nm.n,
        length: f64_of(py, d, "length_m")?,
        k_rad: vec_of(py, d, "k_rad")?,
        phase: vec_of(py, d, "phase")?,
        w_amp: vec_of(py, d, "W")?,
        psi_amp: vec_of(py, d, "Psi")?,
        position: uvec_of(py, d, "position")?,
        c_psi: f64_of(py, d, "c_psi")?,
        correction,
    };
    Ok(TrackLoop::new(nm, maps, vec_of(py, d, "d")?)?)
}

/// The track's part of the passage loop alone (`TrackDynamics.blocks` stepped as the compiled
/// loop steps it), for checks against the Python loop's dense step: per step `predict(x)`,
/// then `correct(n0, n1)` with the normal forces on the rails.
#[pyclass(module = "railcorr._core")]
pub struct TrackStepper {
    inner: TrackLoop,
    pending: Option<TrackPrediction>,
}

#[pymethods]
impl TrackStepper {
    /// From the set-up dict of `railcorr.interaction.compiled.track_setup` (with the start "d").
    #[new]
    fn new(py: Python<'_>, setup: &Bound<'_, PyDict>) -> PyResult<Self> {
        Ok(TrackStepper {
            inner: track_of(py, setup)?,
            pending: None,
        })
    }

    /// The step's prediction with both contacts at x (m): (w*, ψ̇*, C_t, C_ψ) by rail.
    #[allow(clippy::type_complexity)]
    fn predict(&mut self, x_m: f64) -> ([f64; 2], [f64; 2], [[f64; 2]; 2], [[f64; 2]; 2]) {
        let p = self.inner.predict(x_m);
        self.pending = Some(p);
        (p.w_star, p.psid_star, p.ct, p.cpsi)
    }

    /// The step corrected with the normal forces (N) on rails 0 and 1: (w, ψ̇) by rail.
    fn correct(&mut self, py: Python<'_>, n0: f64, n1: f64) -> PyResult<([f64; 2], [f64; 2])> {
        let p = self
            .pending
            .take()
            .ok_or_else(|| err(py, "correct", "predict(x) first"))?;
        Ok(self.inner.correct([n0, n1], &p))
    }

    /// (d, v, a) in the internal coordinates (`TrackBlocks.from_internal` maps them back).
    #[allow(clippy::type_complexity)]
    fn state<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    ) {
        let t = &self.inner;
        (
            t.d.clone().into_pyarray(py),
            t.v.clone().into_pyarray(py),
            t.a.clone().into_pyarray(py),
        )
    }
}

/// The kernel and the stepper of a borrowed `TransientStepper` (disjoint fields).
fn split<'a>(g: &'a mut Option<PyRefMut<'_, TransientStepper>>) -> KalkerState<'a> {
    g.as_deref_mut().map(|t| (&t.kernel, &mut t.stepper))
}

/// The passage loop of `Passage.run` in Rust (see `railcorr.interaction.compiled`).
#[pyclass(module = "railcorr._core")]
pub struct PassageLoop {
    inner: Passage,
    steppers: [Option<Py<TransientStepper>>; 2],
}

#[pymethods]
impl PassageLoop {
    #[new]
    fn new(py: Python<'_>, setup: &Bound<'_, PyDict>, rails: &Bound<'_, PyList>) -> PyResult<Self> {
        let ke = PyErr::from;
        let d = setup;
        let dt = f64_of(py, d, "dt_s")?;
        let track = track_of(py, d)?;
        let ws_nm = newmark_of(py, d, "ws", dt)?;
        let wheelset = WheelsetData {
            nm: ws_nm,
            q_const: vec_of(py, d, "q_const")?,
            uw: mat_of(py, d, "Uw")?,
            cw: mat_of(py, d, "Cw")?,
            phi: mat_of(py, d, "Phi")?,
            phi_conv: mat_of(py, d, "Phi_conv")?,
        };
        let f6: [f64; 6] = vec_of(py, d, "F6")?
            .try_into()
            .map_err(|_| err(py, "F6", "must have 6 entries"))?;
        let s = PassageSetup {
            track,
            wheelset,
            dx: f64_of(py, d, "dx_m")?,
            length: f64_of(py, d, "length_m")?,
            x0: f64_of(py, d, "x0")?,
            ic0: usize_of(py, d, "ic0")?,
            nx: usize_of(py, d, "nx")?,
            nodes_per_step: usize_of(py, d, "nodes_per_step")?,
            n_run_in: usize_of(py, d, "n_run_in")?,
            n_lap: usize_of(py, d, "n_lap")?,
            mean_x: pair_of(py, d, "mean_creepage_x")?,
            mean_y: pair_of(py, d, "mean_creepage_y")?,
            spin: pair_of(py, d, "spin_per_m")?,
            head_height: f64_of(py, d, "rail_head_height_m")?,
            slip_weights: vec_of(py, d, "slip_weights")?,
            wear: item(py, d, "wear")?.extract::<bool>()?,
            q: vec_of(py, d, "q")?,
            qd: vec_of(py, d, "qd")?,
            qdd: vec_of(py, d, "qdd")?,
            f6,
            psid: pair_of(py, d, "psid")?,
        };
        if rails.len() != 2 {
            return Err(err(py, "rails", "one set-up per rail (2)"));
        }
        let mut sides = Vec::new();
        let mut steppers = Vec::new();
        for r in rails.iter() {
            let r = r
                .cast_into::<PyDict>()
                .map_err(|_| err(py, "rails", "each rail's set-up must be a dict"))?;
            let (side, st) = side_of(py, &r)?;
            sides.push(side);
            steppers.push(st);
        }
        let [s0, s1]: [RailSide; 2] = sides
            .try_into()
            .map_err(|_| err(py, "rails", "one set-up per rail (2)"))?;
        let [t0, t1]: [Option<Py<TransientStepper>>; 2] = steppers
            .try_into()
            .map_err(|_| err(py, "rails", "one set-up per rail (2)"))?;
        let inner = Passage::new(s, [s0, s1]).map_err(ke)?;
        Ok(PassageLoop {
            inner,
            steppers: [t0, t1],
        })
    }

    /// Up to `n` more steps (the GIL released); with `threads` the two wheels' contacts run
    /// concurrently. Returns the steps done so far.
    #[pyo3(signature = (n, *, threads=false))]
    fn advance(&mut self, py: Python<'_>, n: usize, threads: bool) -> PyResult<usize> {
        let borrow =
            |s: &Option<Py<TransientStepper>>| -> PyResult<Option<PyRefMut<'_, TransientStepper>>> {
                match s {
                    None => Ok(None),
                    Some(s) => s.bind(py).try_borrow_mut().map(Some).map_err(|_| {
                        err(
                        py,
                        "stepper",
                        "each Kalker wheel needs its own TransientStepper, not in use elsewhere",
                    )
                    }),
                }
            };
        let mut g0 = borrow(&self.steppers[0])?;
        let mut g1 = borrow(&self.steppers[1])?;
        let kal = [split(&mut g0), split(&mut g1)];
        let inner = &mut self.inner;
        py.detach(|| inner.advance(n, kal, threads))?;
        Ok(self.inner.steps_done())
    }

    #[getter]
    fn steps_done(&self) -> usize {
        self.inner.steps_done()
    }

    #[getter]
    fn steps_total(&self) -> usize {
        self.inner.steps_total()
    }

    /// The recorded lap: {name: (2, n_lap)} for the loop's variables, `position_m`, the lap
    /// before's normal forces `previous_normal_force_N` (2, n_prev), `contact_loss_steps`,
    /// `loop_residual_m`.
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let rec = &self.inner.core.record;
        let n = rec.position.len();
        let out = PyDict::new(py);
        let shape_err = |e: numpy::ndarray::ShapeError| err(py, "record", e.to_string());
        for (v, name) in RECORDED.iter().enumerate() {
            let a = Array2::from_shape_vec((2, n), rec.data[v * 2 * n..(v + 1) * 2 * n].to_vec())
                .map_err(shape_err)?;
            out.set_item(*name, a.into_pyarray(py))?;
        }
        out.set_item("position_m", rec.position.clone().into_pyarray(py))?;
        let prev =
            Array2::from_shape_vec((2, rec.n_prev), rec.prev_n.clone()).map_err(shape_err)?;
        out.set_item("previous_normal_force_N", prev.into_pyarray(py))?;
        out.set_item("contact_loss_steps", (rec.loss[0], rec.loss[1]))?;
        out.set_item("loop_residual_m", rec.loop_residual)?;
        Ok(out)
    }

    /// Wall time (s) per part: contact, track, wheelset, wear, rest (of the loop).
    fn times<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.times();
        let out = PyDict::new(py);
        for (k, v) in [
            ("contact", t.contact),
            ("track", t.track),
            ("wheelset", t.wheelset),
            ("wear", t.wear),
            ("rest", t.rest),
        ] {
            out.set_item(k, v)?;
        }
        Ok(out)
    }

    /// Rail r's accumulated wear depth (ny, nx), m.
    fn wear_depth<'py>(&self, py: Python<'py>, rail: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let w = &self
            .inner
            .sides
            .get(rail)
            .ok_or_else(|| err(py, "rail", format!("must be 0 or 1, got {rail}")))?
            .wear;
        Array2::from_shape_vec((w.ny, w.nx), w.depth.clone())
            .map(|a| a.into_pyarray(py))
            .map_err(|e| err(py, "wear", e.to_string()))
    }

    /// The last step's outcomes by rail: (rail node of the centre, [(normal_force_N,
    /// force_x_N, force_y_N, spin_moment_Nm, approach_m, area_m2, pressure_centroid_m,
    /// wear_m or None)] × 2), or
    /// None before the first step; wear_m (the contact points' depths, Kalker: nodes, FASTSIM:
    /// elements (ny, nx) flattened) where the step computed it.
    #[allow(clippy::type_complexity)]
    fn last_outcomes<'py>(
        &self,
        py: Python<'py>,
    ) -> Option<(
        usize,
        Vec<(
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
            f64,
            Option<Bound<'py, PyArray1<f64>>>,
        )>,
    )> {
        let (o, ic, want) = self.inner.last()?;
        let rails = (0..2)
            .map(|r| {
                let w = want.then(|| self.inner.wear_points(r).to_vec().into_pyarray(py));
                let o = &o[r];
                (
                    o.normal_force,
                    o.force_x,
                    o.force_y,
                    o.spin_moment,
                    o.approach,
                    o.area,
                    o.pressure_centroid,
                    w,
                )
            })
            .collect();
        Some((ic, rails))
    }

    /// Steps rolled by rail r's FASTSIM grid since rest (None for a Kalker wheel).
    fn fastsim_steps(&self, rail: usize) -> Option<usize> {
        match &self.inner.sides.get(rail)?.model {
            ContactModel::HertzFastsim(w) => Some(w.fastsim.steps()),
            ContactModel::Kalker(_) => None,
        }
    }
}
