//! The passage loop (`Passage.run`'s time loop, step for step; docs/interaction.md):
//!
//! 1. predict the track and the wheelset without the new contact forces, and the contact maps;
//! 2. per wheel, the free approach δ₀ and the compliance c of its own normal force, the
//!    creepages (the prescribed means plus the dynamic part over the step); the small coupling
//!    terms (the other wheel's force, the tangential forces) from the forces extrapolated from
//!    the last two steps, F_p = 2F − F_old; solve both contacts (optionally concurrently);
//! 3. correct both substructures with the actual forces, record, map the wear.
//!
//! Wheel i is the wheelset's contact index i; rail r meets wheel `WHEEL_OF_RAIL[r]` = (1, 0)[r].
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use super::dense::dot;
use super::fastsim::{HertzFastsimWheel, Outcome};
use super::kalker::KalkerWheel;
use super::track::{pymod, TrackLoop, TrackPrediction};
use super::wear::{GridToRail, LatticeToRail, RailWear};
use super::wheelset::WheelsetData;
use crate::contact::{Kernel, Stepper};
use crate::error::{KernelError, Result};

/// Wheelset contact index of the wheel on rail r.
pub const WHEEL_OF_RAIL: [usize; 2] = [1, 0];
/// The variables the loop records over (rail, step), in the passage file's order (the eleventh,
/// the irregularity at the contact, is read from the surface afterwards).
pub const RECORDED: [&str; 10] = [
    "normal_force_N",
    "force_x_N",
    "force_y_N",
    "creepage_x",
    "creepage_y",
    "spin_per_m",
    "approach_m",
    "contact_area_m2",
    "rail_deflection_m",
    "wheel_displacement_m",
];
pub const N_RECORDED: usize = RECORDED.len();

/// One wheel's contact model.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // two per passage
pub enum ContactModel {
    HertzFastsim(HertzFastsimWheel),
    /// Borrows the kernel and the stepper of the Python `TransientStepper` per call.
    Kalker(KalkerWheel),
}

/// Where a step's wear goes on the rail.
#[derive(Debug, Clone)]
pub enum Mapper {
    Lattice(LatticeToRail),
    Grid(GridToRail),
}

/// One rail's side of the loop: its wheel's contact, its wear mapping and grid.
#[derive(Debug, Clone)]
pub struct RailSide {
    pub model: ContactModel,
    pub mapper: Option<Mapper>,
    pub wear: RailWear,
    dz: Vec<f64>,
    /// Time spent mapping this rail's wear, s.
    pub wear_s: f64,
}

impl RailSide {
    pub fn new(model: ContactModel, mapper: Option<Mapper>, wear: RailWear) -> Result<Self> {
        let n = match &model {
            ContactModel::HertzFastsim(w) => w.fastsim.n_elements(),
            ContactModel::Kalker(w) => w.n_nodes(),
        };
        match (&model, &mapper) {
            (ContactModel::Kalker(_), Some(Mapper::Lattice(m))) => {
                if m.n_nodes != n {
                    return Err(KernelError::config(
                        "wear.lattice_matrix",
                        format!("{} columns for {n} lattice nodes", m.n_nodes),
                    ));
                }
                m.validate(&wear)?;
            }
            (ContactModel::HertzFastsim(_), Some(Mapper::Grid(g))) => {
                if g.ny_rail != wear.ny {
                    return Err(KernelError::config(
                        "wear.grid",
                        format!("{} lateral nodes for a rail grid of {}", g.ny_rail, wear.ny),
                    ));
                }
            }
            (_, None) => {}
            _ => {
                return Err(KernelError::config(
                    "wear",
                    "the lattice mapping goes with the Kalker model, the grid one with FASTSIM",
                ))
            }
        }
        Ok(RailSide {
            model,
            mapper,
            wear,
            dz: vec![0.0; n],
            wear_s: 0.0,
        })
    }
}

/// The Kalker wheel's kernel and stepper, borrowed for a call.
pub type KalkerState<'a> = Option<(&'a Kernel, &'a mut Stepper)>;

/// What a wheel's contact needs in a step.
#[derive(Debug, Clone, Copy, Default)]
struct StepInput {
    ic: usize,
    x: f64,
    approach: f64,
    compliance: f64,
    roll: [f64; 3],
    want_wear: bool,
    /// The step's increment of the relative motion (x, y) at the contact, m.
    inc: [f64; 2],
}

/// One rail's task of a step: its wheel's contact, then (on the recorded lap) its wear onto the
/// rail (each rail's grid is its own, so the two tasks may run concurrently).
fn solve(side: &mut RailSide, kal: &mut KalkerState<'_>, inp: &StepInput) -> Result<Outcome> {
    let want = inp.want_wear;
    let wear = if want {
        Some(side.dz.as_mut_slice())
    } else {
        None
    };
    let out = match (&mut side.model, kal) {
        (ContactModel::HertzFastsim(w), _) => {
            w.step(inp.x, inp.approach, inp.compliance, inp.roll, wear)
        }
        (ContactModel::Kalker(w), Some((k, st))) => {
            w.step(k, st, inp.ic, inp.approach, inp.compliance, inp.roll, wear)
        }
        (ContactModel::Kalker(_), None) => Err(KernelError::config(
            "stepper",
            "a Kalker wheel needs its TransientStepper",
        )),
    }?;
    if want && side.mapper.is_some() {
        let t0 = Instant::now();
        match &mut side.mapper {
            Some(Mapper::Lattice(m)) => m.add(&mut side.wear, inp.ic, &side.dz),
            Some(Mapper::Grid(g)) => g.add(&mut side.wear, inp.x, &side.dz)?,
            None => {}
        }
        side.wear_s += t0.elapsed().as_secs_f64();
    }
    Ok(out)
}

/// Everything of a passage that is fixed, and its start (from the Python static equilibrium).
#[derive(Debug, Clone)]
pub struct PassageSetup {
    /// The track with its start (at rest in the static deflection).
    pub track: TrackLoop,
    pub wheelset: WheelsetData,
    pub dx: f64,
    pub length: f64,
    pub x0: f64,
    pub ic0: usize,
    /// Rail nodes along x, and rail nodes the centre moves per step (0 off the rail mesh).
    pub nx: usize,
    pub nodes_per_step: usize,
    pub n_run_in: usize,
    pub n_lap: usize,
    pub mean_x: [f64; 2],
    pub mean_y: [f64; 2],
    pub spin: [f64; 2],
    pub head_height: f64,
    /// β_i of the rigid slip over the last increments of the relative motion at the contacts,
    /// the transport scheme's own difference (1 to 3 weights; `increment_weights` in Python).
    pub slip_weights: Vec<f64>,
    /// Compute each recorded step's wear at the contact's points (mapped onto the rail where
    /// the side has a mapper; kept for [`Passage::last`] in any case).
    pub wear: bool,
    // the start (the wheelset's in its internal order)
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
    pub f6: [f64; 6],
    pub psid: [f64; 2],
}

/// Wall time (s) per part of the loop.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepTimes {
    pub contact: f64,
    pub track: f64,
    pub wheelset: f64,
    pub wear: f64,
    pub rest: f64,
}

/// The recorded lap.
#[derive(Debug, Clone)]
pub struct Record {
    /// (N_RECORDED, 2, n_lap) row-major.
    pub data: Vec<f64>,
    pub position: Vec<f64>,
    /// Normal forces of the lap before the recorded one (2, n_prev), for the periodicity.
    pub prev_n: Vec<f64>,
    pub n_prev: usize,
    pub loss: [usize; 2],
    pub loop_residual: f64,
}

/// The loop's state between calls of [`Passage::advance`]: the substructures and the records
/// ([`Core`]) and the two rails' sides (contacts and wear), kept apart so that a second thread
/// can own rail 1's side during a call.
#[derive(Debug)]
pub struct Passage {
    pub core: Core,
    pub sides: [RailSide; 2],
}

/// Everything of the loop but the rails' sides.
#[derive(Debug)]
pub struct Core {
    s: PassageSetup,
    k: usize,
    f: [f64; 6],
    f_old: [f64; 6],
    pub record: Record,
    pub times: StepTimes,
    /// The track's prediction of the step, kept for its correction.
    pending: TrackPrediction,
    last: Option<([StepInput; 2], [Outcome; 2])>,
    q_star: Vec<f64>,
    q_pred: Vec<f64>,
    tmp_w: Vec<f64>,
    /// The last increments of the relative motion (lag, rail, x/y), most recent first: zero
    /// before the start, which is at rest.
    slip_hist: [[[f64; 2]; 2]; 2],
}

impl Passage {
    pub fn new(s: PassageSetup, sides: [RailSide; 2]) -> Result<Self> {
        s.wheelset.validate()?;
        let nw = s.wheelset.nm.n;
        if [s.q.len(), s.qd.len(), s.qdd.len()]
            .iter()
            .any(|&l| l != nw)
        {
            return Err(KernelError::config(
                "wheelset",
                format!("the state must have {nw} coordinates"),
            ));
        }
        crate::error::check_positive("run.step_m", s.dx)?;
        crate::error::check_positive("track.length_m", s.length)?;
        if s.nx == 0 || s.n_lap == 0 {
            return Err(KernelError::config("run", "empty lap or rail grid"));
        }
        for side in &sides {
            if side.wear.nx != s.nx {
                return Err(KernelError::config(
                    "surfaces",
                    format!(
                        "the wear grid has {} nodes along x, the rail {}",
                        side.wear.nx, s.nx
                    ),
                ));
            }
        }
        if !(1..=3).contains(&s.slip_weights.len()) || s.slip_weights.iter().any(|b| !b.is_finite())
        {
            return Err(KernelError::config(
                "slip_weights",
                format!("1 to 3 finite weights, got {:?}", s.slip_weights),
            ));
        }
        let prev_start = s.n_run_in.saturating_sub(s.n_lap);
        let n_prev = s.n_run_in - prev_start;
        let record = Record {
            data: vec![0.0; N_RECORDED * 2 * s.n_lap],
            position: vec![0.0; s.n_lap],
            prev_n: vec![0.0; 2 * n_prev],
            n_prev,
            loss: [0; 2],
            loop_residual: 0.0,
        };
        let core = Core {
            f: s.f6,
            f_old: s.f6,
            k: 0,
            record,
            times: StepTimes::default(),
            pending: TrackPrediction::default(),
            last: None,
            q_star: vec![0.0; nw],
            q_pred: vec![0.0; nw],
            tmp_w: vec![0.0; nw],
            slip_hist: [[[0.0; 2]; 2]; 2],
            s,
        };
        Ok(Passage { core, sides })
    }

    pub fn steps_done(&self) -> usize {
        self.core.k
    }

    pub fn steps_total(&self) -> usize {
        self.core.s.n_run_in + self.core.s.n_lap
    }

    /// The wall time per part. The wear mapped in the rails' tasks is taken out of the
    /// contact's share where it is on this thread (with `threads`, rail 1's runs beside rail
    /// 0's solve and stays in the contact's wall time).
    pub fn times(&self) -> StepTimes {
        self.core.times
    }

    /// The last step's outcomes by rail, with the rail node of the centre and whether the
    /// contacts' wear ([`Passage::wear_points`]) was computed.
    pub fn last(&self) -> Option<([Outcome; 2], usize, bool)> {
        self.core
            .last
            .map(|(inp, o)| (o, inp[0].ic, inp[0].want_wear))
    }

    /// Rail r's wear at its contact's points in the last recorded step (Kalker: the nodes;
    /// FASTSIM: the elements, (ny, nx) row-major), m.
    pub fn wear_points(&self, r: usize) -> &[f64] {
        &self.sides[r].dz
    }

    /// Up to `n` more steps. With `threads` the wheel on rail 1 is solved on a second thread
    /// while this one solves rail 0's (one hand-off per step). An error names the step, the
    /// position and the rail (`_at_step`); the loop cannot go on from it.
    pub fn advance(&mut self, n: usize, kal: [KalkerState<'_>; 2], threads: bool) -> Result<()> {
        let end = (self.core.k + n).min(self.steps_total());
        let t_all = Instant::now();
        let before = self.times();
        let [mut kal0, mut kal1] = kal;
        let Passage { core, sides } = self;
        let [s0, s1] = sides;
        let res = if !threads {
            let mut res = Ok(());
            while core.k < end {
                let k = core.k + 1;
                let inp = core.predict(k);
                let t0 = Instant::now();
                let w0 = s0.wear_s + s1.wear_s;
                let o = solve(s0, &mut kal0, &inp[0])
                    .map_err(|e| at_step(e, k, inp[0].x, 0))
                    .and_then(|a| {
                        let b =
                            solve(s1, &mut kal1, &inp[1]).map_err(|e| at_step(e, k, inp[1].x, 1));
                        b.map(|b| [a, b])
                    });
                let dw = s0.wear_s + s1.wear_s - w0;
                core.times.contact += t0.elapsed().as_secs_f64() - dw;
                core.times.wear += dw;
                match o {
                    Ok(o) => core.correct(k, &inp, o),
                    Err(e) => {
                        res = Err(e);
                        break;
                    }
                }
            }
            res
        } else {
            // A worker for rail 1 for the length of this call, handed each step's input through
            // a flag: it spins briefly, then parks (the other side unparks after every store).
            let flag = AtomicU8::new(IDLE);
            let input: Mutex<StepInput> = Mutex::new(StepInput::default());
            let output: Mutex<Option<Result<Outcome>>> = Mutex::new(None);
            let main = std::thread::current();
            std::thread::scope(|scope| {
                let worker = scope.spawn(|| loop {
                    if wait(&flag, &[INPUT, QUIT]) == QUIT {
                        break;
                    }
                    let inp = *lock(&input);
                    let o = solve(s1, &mut kal1, &inp);
                    *lock(&output) = Some(o);
                    flag.store(OUTPUT, Ordering::Release);
                    main.unpark();
                });
                let mut res = Ok(());
                while core.k < end {
                    let k = core.k + 1;
                    let inp = core.predict(k);
                    let t0 = Instant::now();
                    let w0 = s0.wear_s;
                    *lock(&input) = inp[1];
                    flag.store(INPUT, Ordering::Release);
                    worker.thread().unpark();
                    let o0 = solve(s0, &mut kal0, &inp[0]);
                    wait(&flag, &[OUTPUT]);
                    let o1 = lock(&output)
                        .take()
                        .unwrap_or_else(|| Err(KernelError::config("threads", "no result")));
                    let dw = s0.wear_s - w0;
                    core.times.contact += t0.elapsed().as_secs_f64() - dw;
                    core.times.wear += dw;
                    match (o0, o1) {
                        (Ok(a), Ok(b)) => core.correct(k, &inp, [a, b]),
                        (Err(e), _) => {
                            res = Err(at_step(e, k, inp[0].x, 0));
                            break;
                        }
                        (_, Err(e)) => {
                            res = Err(at_step(e, k, inp[1].x, 1));
                            break;
                        }
                    }
                }
                flag.store(QUIT, Ordering::Release);
                worker.thread().unpark();
                res
            })
        };
        let after = self.times();
        let spent = (after.contact - before.contact)
            + (after.track - before.track)
            + (after.wheelset - before.wheelset)
            + (after.wear - before.wear);
        self.core.times.rest += t_all.elapsed().as_secs_f64() - spent;
        res
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Core {
    /// Step 1 (predictors, maps) and the contacts' inputs of step k.
    fn predict(&mut self, k: usize) -> [StepInput; 2] {
        let s = &mut self.s;
        let dt = s.track.nm.dt;
        let x_c = pymod(s.x0 + k as f64 * s.dx, s.length);
        let ic = (s.ic0 + k * s.nodes_per_step) % s.nx;
        let t0 = Instant::now();
        let p = s.track.predict(x_c);
        let t1 = Instant::now();
        let ws = &mut s.wheelset;
        ws.predict(&s.q, &s.qd, &s.qdd, &mut self.q_star);
        let mut uc_star = [0.0; 6];
        ws.phi.mul_vec(&self.q_star, &mut uc_star);
        let mut fp = [0.0; 6];
        for (i, v) in fp.iter_mut().enumerate() {
            // extrapolated to the step's end (second order), for the small coupling terms
            *v = 2.0 * self.f[i] - self.f_old[i];
        }
        let np = [fp[3 * WHEEL_OF_RAIL[0] + 2], fp[3 * WHEEL_OF_RAIL[1] + 2]];
        ws.respond(&self.q_star, &fp, &mut self.q_pred);
        // du_w = Φ (q_pred − q) + ΩΦ_θ (q + q_pred) Δt/2
        let mut du_w = [0.0; 6];
        let mut conv = [0.0; 6];
        for q in 0..self.tmp_w.len() {
            self.tmp_w[q] = self.q_pred[q] - s.q[q];
        }
        ws.phi.mul_vec(&self.tmp_w, &mut du_w);
        for q in 0..self.tmp_w.len() {
            self.tmp_w[q] = s.q[q] + self.q_pred[q];
        }
        ws.phi_conv.mul_vec(&self.tmp_w, &mut conv);
        for i in 0..6 {
            du_w[i] += conv[i] * (0.5 * dt);
        }
        let mut psid_pred = [0.0; 2];
        for r in 0..2 {
            psid_pred[r] = p.psid_star[r] + (p.cpsi[r][0] * np[0] + p.cpsi[r][1] * np[1]);
        }
        let t2 = Instant::now();
        self.times.track += (t1 - t0).as_secs_f64();
        self.times.wheelset += (t2 - t1).as_secs_f64();
        let want = s.wear && k > s.n_run_in;
        let h = s.head_height;
        let cw = &ws.cw;
        let mut inp = [StepInput::default(); 2];
        for r in 0..2 {
            let i = WHEEL_OF_RAIL[r];
            let zi = 3 * i + 2;
            let cross = dot(cw.row(zi), &fp) - cw.at(zi, zi) * fp[zi]
                + (p.ct[r][0] * np[0] + p.ct[r][1] * np[1])
                - p.ct[r][r] * np[r];
            // the rail surface's longitudinal motion h ψ over the step
            let du_rail = h * 0.5 * dt * (s.psid[r] + psid_pred[r]);
            let inc = [du_w[3 * i] - du_rail, du_w[3 * i + 1]];
            // eq 9: the rigid shift W = Δx ξ, the structures' part of ξ by the transport's own
            // difference of their relative motion, as u − u' in eq 8
            let beta = &s.slip_weights;
            let mut slip = [beta[0] * inc[0], beta[0] * inc[1]];
            for (lag, b) in beta.iter().enumerate().skip(1) {
                for c in 0..2 {
                    slip[c] += b * self.slip_hist[lag - 1][r][c];
                }
            }
            inp[r] = StepInput {
                ic,
                x: x_c,
                approach: -uc_star[zi] - p.w_star[r] - cross,
                compliance: cw.at(zi, zi) + p.ct[r][r],
                roll: [
                    s.mean_x[r] + slip[0] / s.dx,
                    s.mean_y[r] + slip[1] / s.dx,
                    s.spin[r],
                ],
                want_wear: want,
                inc,
            };
        }
        self.pending = p;
        inp
    }

    /// Step 3: both substructures corrected with the actual forces; records.
    fn correct(&mut self, k: usize, inp: &[StepInput; 2], outs: [Outcome; 2]) {
        let t0 = Instant::now();
        let s = &mut self.s;
        let p = &self.pending;
        self.f_old = self.f;
        for (r, o) in outs.iter().enumerate() {
            let i = WHEEL_OF_RAIL[r];
            self.f[3 * i] = o.force_x;
            self.f[3 * i + 1] = o.force_y;
            self.f[3 * i + 2] = o.normal_force;
        }
        let ws = &s.wheelset;
        // q_new = q* + U_w F into tmp_w, then v, a from it
        ws.respond(&self.q_star, &self.f, &mut self.tmp_w);
        ws.nm.finish(&self.tmp_w, &s.q, &mut s.qd, &mut s.qdd);
        s.q.copy_from_slice(&self.tmp_w);
        let uz = [dot(ws.phi.row(2), &s.q), dot(ws.phi.row(5), &s.q)];
        let t1 = Instant::now();
        let nr = [outs[0].normal_force, outs[1].normal_force];
        let (w, psid_new) = s.track.correct(nr, p);
        let t2 = Instant::now();
        self.times.wheelset += (t1 - t0).as_secs_f64();
        self.times.track += (t2 - t1).as_secs_f64();
        let rec = &mut self.record;
        let recorded = k > s.n_run_in;
        for r in 0..2 {
            if outs[r].normal_force <= 0.0 {
                rec.loss[r] += usize::from(recorded); // counted on the recorded lap
            } else {
                let gap = -uz[WHEEL_OF_RAIL[r]] - w[r] - outs[r].approach;
                rec.loop_residual = rec.loop_residual.max(gap.abs());
            }
        }
        let prev_start = s.n_run_in - rec.n_prev;
        if k > prev_start && k <= s.n_run_in {
            let j = k - prev_start - 1;
            for r in 0..2 {
                rec.prev_n[r * rec.n_prev + j] = nr[r];
            }
        }
        if recorded {
            let n_lap = s.n_lap;
            let j = k - s.n_run_in - 1;
            rec.position[j] = inp[0].x;
            for r in 0..2 {
                let o = &outs[r];
                let i = WHEEL_OF_RAIL[r];
                let vals = [
                    o.normal_force,
                    o.force_x,
                    o.force_y,
                    inp[r].roll[0],
                    inp[r].roll[1],
                    inp[r].roll[2],
                    o.approach,
                    o.area,
                    w[r],
                    uz[i],
                ];
                for (v, val) in vals.iter().enumerate() {
                    rec.data[(v * 2 + r) * n_lap + j] = *val;
                }
            }
        }
        s.psid = psid_new;
        self.slip_hist[1] = self.slip_hist[0];
        self.slip_hist[0] = [inp[0].inc, inp[1].inc];
        self.k = k;
        self.last = Some((*inp, outs));
    }
}

const IDLE: u8 = 0;
const INPUT: u8 = 1;
const OUTPUT: u8 = 2;
const QUIT: u8 = 3;

/// Spin this long for a hand-off before parking: a wait within a step (the other wheel's solve
/// finishing) is tens of µs; the worker's wait for the next step's input lasts the rest of the
/// step. Longer spins only take the core from the other thread on a loaded machine.
const SPIN: std::time::Duration = std::time::Duration::from_micros(50);

/// Wait until `flag` holds one of `want`: spin briefly, then park (the other thread unparks after
/// every store; the timeout only bounds a wait whose wake-up was consumed early).
fn wait(flag: &AtomicU8, want: &[u8]) -> u8 {
    let t0 = Instant::now();
    let mut n = 0u32;
    loop {
        let v = flag.load(Ordering::Acquire);
        if want.contains(&v) {
            return v;
        }
        n += 1;
        if n % 64 != 0 || t0.elapsed() < SPIN {
            std::hint::spin_loop();
        } else {
            std::thread::park_timeout(std::time::Duration::from_millis(5));
        }
    }
}

/// The error of step k at x on rail r, saying where (`_at_step`).
pub fn at_step(e: KernelError, k: usize, x: f64, rail: usize) -> KernelError {
    let place = format!("step {k} (x = {x:.4} m, rail {rail})");
    match e {
        KernelError::Convergence {
            solver,
            iterations,
            residual,
            tolerance,
        } => KernelError::Convergence {
            solver: format!("{place}: {solver}"),
            iterations,
            residual,
            tolerance,
        },
        KernelError::Config { field, message } => KernelError::Config {
            field,
            message: format!("{place}: {message}"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interaction::dense::Dense;
    use crate::interaction::fastsim::{HertzNormal, TransientFastsim};
    use crate::interaction::newmark::Newmark;
    use crate::interaction::track::TrackMapsData;

    /// A passage that must stay static: a uniform one-mode rail per rail (k = 0: w(x) = 1) on
    /// springs, a rigid wheelset (bounce, roll) at the static equilibrium of 2 × N₀ on a smooth
    /// rail, Hertz + FASTSIM wheels with opposite creepages. The normal forces stay N₀.
    fn static_case(n_lap: usize) -> Passage {
        let (dt, dx) = (1e-4, 1e-3);
        let (mt, kt, n0) = (100.0, 1e8, 1e5);
        let s = 1.0 / (kt + 4.0 / (dt * dt) * mt);
        // P = S⁻¹ [4/Δt² M, 4/Δt M, M] on two decoupled DOFs: two blocks of one
        let pb = [s * 4.0 / (dt * dt) * mt, s * 4.0 / dt * mt, s * mt];
        let track_nm = Newmark::new("P", &[1, 1], dt, [pb, pb].concat(), vec![s, s]).unwrap();
        let maps = TrackMapsData {
            n_dof: 2,
            length: 1.0,
            k_rad: vec![0.0],
            phase: vec![0.0],
            w_amp: vec![1.0],
            psi_amp: vec![0.0],
            position: vec![0, 1],
            c_psi: 0.0,
            correction: None,
        };
        let track = TrackLoop::new(track_nm, maps, vec![n0 / kt, n0 / kt]).unwrap();
        // rigid wheelset: u = (0, r0 θ, z + y_i θ) at y = ∓0.75 m; S_w = 4/Δt² M
        let (m, j, r0, y) = (1500.0, 400.0, 0.46, [-0.75, 0.75]);
        let mut phi = Dense::zeros(6, 2);
        for i in 0..2 {
            phi.data[(3 * i + 1) * 2 + 1] = r0;
            phi.data[(3 * i + 2) * 2] = 1.0;
            phi.data[(3 * i + 2) * 2 + 1] = y[i];
        }
        let sw = [dt * dt / 4.0 / m, dt * dt / 4.0 / j];
        let mut uw = Dense::zeros(2, 6);
        for a in 0..2 {
            for c in 0..6 {
                uw.data[a * 6 + c] = sw[a] * phi.at(c, a);
            }
        }
        let mut cw = Dense::zeros(6, 6);
        for a in 0..6 {
            for b in 0..6 {
                cw.data[a * 6 + b] = (0..2).map(|q| phi.at(a, q) * uw.at(q, b)).sum();
            }
        }
        // S_w = 4/Δt² M: P_w = [I, Δt I, Δt²/4 I] per coordinate, blocks of one
        let pw = [1.0, dt, dt * dt / 4.0];
        let hertz = HertzNormal {
            a1: 0.00016067617820399692,
            b1: 0.00011434813405617073,
            d1: 4.760932717912249e-08,
        };
        let delta0 = hertz.state(n0).approach;
        let wheel = || {
            let x: Vec<f64> = (-11..=11).map(|i| i as f64 * dx).collect();
            let yy: Vec<f64> = (-4..4).map(|j| (j as f64 + 0.5) * 1.77e-3).collect();
            let l = [
                7.031138216784672e-12,
                7.73405612522649e-12,
                5.855904139565494e-12,
            ];
            let fs = TransientFastsim::new(&x, &yy, dx, dx * 1.77e-3, 0.35, 3, 1.405, l).unwrap();
            let w = HertzFastsimWheel {
                hertz,
                fastsim: fs,
                kw: 1e-13,
                z_centre: vec![0.0; 1000],
                spacing: 1e-3,
            };
            RailSide::new(ContactModel::HertzFastsim(w), None, RailWear::new(2, 1000)).unwrap()
        };
        let setup = PassageSetup {
            track,
            wheelset: WheelsetData {
                nm: Newmark::new("P_w", &[1, 1], dt, [pw, pw].concat(), sw.to_vec()).unwrap(),
                q_const: vec![sw[0] * (-2.0 * n0), 0.0],
                uw,
                cw,
                phi,
                phi_conv: Dense::zeros(6, 2),
            },
            dx,
            length: 1.0,
            x0: 0.0,
            ic0: 0,
            nx: 1000,
            nodes_per_step: 0,
            n_run_in: 50,
            n_lap,
            mean_x: [0.002, -0.002],
            mean_y: [0.0; 2],
            spin: [0.0; 2],
            head_height: 0.09,
            slip_weights: vec![11.0 / 6.0, -7.0 / 6.0, 1.0 / 3.0],
            wear: true,
            // both contact points at −δ₀ − w: bounce only
            q: vec![-delta0 - n0 / kt, 0.0],
            qd: vec![0.0; 2],
            qdd: vec![0.0; 2],
            f6: [0.0, 0.0, n0, 0.0, 0.0, n0],
            psid: [0.0; 2],
        };
        Passage::new(setup, [wheel(), wheel()]).unwrap()
    }

    #[test]
    fn a_static_start_on_a_smooth_rail_stays_static() {
        let mut p = static_case(300);
        p.advance(1000, [None, None], false).unwrap();
        assert_eq!(p.steps_done(), 350);
        let rec = &p.core.record;
        let n = rec.position.len();
        for r in 0..2 {
            let nr = &rec.data[r * n..(r + 1) * n];
            let dev = nr.iter().map(|v| (v / 1e5 - 1.0).abs()).fold(0.0, f64::max);
            assert!(dev < 1e-9, "rail {r}: N off by {dev:e} of N0");
            // the creep force settles on the steady value (opposite signs on the two rails)
            let fx = rec.data[(2 + r) * n + n - 1];
            assert!(
                fx.abs() > 1e3 && (fx < 0.0) == (r == 0),
                "rail {r}: F_x = {fx}"
            );
        }
        assert!(rec.loop_residual < 1e-12, "{}", rec.loop_residual);
        assert_eq!(rec.loss, [0, 0]);
        // the position of the centre, x_c = k Δx mod L
        assert!((rec.position[0] - 0.051).abs() < 1e-12);
        assert!((rec.position[n - 1] - 0.35).abs() < 1e-12);
    }

    #[test]
    fn two_threads_give_the_serial_numbers_bit_for_bit() {
        let mut a = static_case(200);
        let mut b = static_case(200);
        a.advance(250, [None, None], false).unwrap();
        // in uneven chunks, to cross the hand-offs' start and end
        for n in [1, 7, 100, 500] {
            b.advance(n, [None, None], true).unwrap();
        }
        assert_eq!(b.steps_done(), 250);
        assert_eq!(a.core.record.data, b.core.record.data);
        assert_eq!(a.core.record.prev_n, b.core.record.prev_n);
    }

    #[test]
    fn an_error_names_the_step_and_the_position() {
        let e = at_step(KernelError::config("approach_m", "bad"), 12, 1.23456, 1);
        assert_eq!(e.field(), Some("approach_m"));
        assert_eq!(
            e.to_string(),
            "approach_m: step 12 (x = 1.2346 m, rail 1): bad"
        );
        let e = at_step(
            KernelError::Convergence {
                solver: "normal".into(),
                iterations: 3,
                residual: 1.0,
                tolerance: 0.1,
            },
            5,
            0.25,
            0,
        );
        assert!(e
            .to_string()
            .starts_with("step 5 (x = 0.2500 m, rail 0): normal did not"));
        // a Kalker wheel without its stepper is refused, not a panic
        let (k, w) = {
            let k = Kernel::new(1e-3, 6e-3, 5e-3, 210e9, 0.28).unwrap();
            let n = k.mesh().n();
            let sampler = crate::interaction::kalker::SurfaceSampler {
                i0: vec![0; n],
                wx: vec![0.0; n],
                r0: vec![0; n],
                r1: vec![0; n],
                wy: vec![0.0; n],
            };
            let w = KalkerWheel::new(
                vec![0.0; n],
                sampler,
                vec![0.0; 10],
                10,
                0.3,
                1e-8,
                100,
                0.0,
                String::new(),
            )
            .unwrap();
            (k, w)
        };
        let _ = k;
        let mut side = RailSide::new(ContactModel::Kalker(w), None, RailWear::new(1, 10)).unwrap();
        let e = solve(&mut side, &mut None, &StepInput::default()).unwrap_err();
        assert_eq!(e.field(), Some("stepper"));
    }
}
