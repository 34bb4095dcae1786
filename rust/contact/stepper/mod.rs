//! Transient rolling, step after step, by active sets on updated Cholesky factors.
//!
//! One step of non-steady rolling (paper eqs 5–11) differs from the previous one only by a
//! small change of h and of the creepages, so the contact set and the stick set change by a few
//! nodes at the edges of the patch. [`Stepper`] keeps, from one step to the next:
//!
//! * the contact set C with the Cholesky factor of D33 restricted to it; the pressure on C is
//!   then a direct solve, D_CC p = δ − h_C (δ from the prescribed force: p = δ z₁ − z₂ with
//!   z₁ = D_CC⁻¹ 1, z₂ = D_CC⁻¹ h_C). A primal–dual active-set loop drops nodes with p < 0 and
//!   admits nodes with a negative gap (only nodes with h − δ < 0 can penetrate, the
//!   displacements being positive), each change an O(n²) update of the factor; it starts from
//!   the last step's set, changed where the last two steps' gaps and pressures, extrapolated,
//!   change sign;
//! * the stick set with the factor of the tangential 2×2-block matrix restricted to it. With the
//!   slip tractions p_I = g_I e_I (g = μ p_z, e_I the slip direction), the stick tractions solve
//!   D_St,St p_St = −b_St − D_St,Sl p_Sl (S = 0 in stick, b = W − u′ of eqs 8–9); from the slip
//!   shifts S_Sl, projected Gauss–Seidel sweeps over the slip nodes (leading edge first) turn
//!   the directions, Anderson-accelerated, and nodes move between the sets when their natural
//!   residual exceeds the tolerance (a stick traction outside its disc; a slip node whose
//!   block update falls inside it);
//! * the tangential displacement D p at the contact nodes: u′ of the next step at node I is the
//!   displacement of the node one element ahead, (D p_prev)(x_I + l), read from it (computed
//!   directly only where that node was outside the contact set).
//!
//! Convergence is the natural residual of the kernel's other solvers, so the results are
//! interchangeable with [`crate::solve_normal`] / [`crate::solve_transient`] to the tolerance.
//! If an active-set loop has not settled after [`MAX_OUTER`] passes (cycling), the step falls
//! back to those iterative solvers, warm-started, and the factors are rebuilt from their result.
//!
//! * [`normal`](self::normal): the contact set, its factor and the pass loop of the normal problem;
//! * [`tangential`](self::tangential): u′ carried from the last step, the seeding of the stick and
//!   slip sets, the stick solve, the residual and set changes, the slip sweeps;
//! * [`sets`](self::sets): the ordered node sets of the factors and the carried slip–slip block.
mod krylov;
mod normal;
mod sets;
mod tangential;
#[cfg(test)]
mod tests;

use crate::contact::influence::Segments;
use crate::contact::normal::{NormalLoad, NormalResult};
use crate::contact::tangential::{
    solve_steady, validate_rolling, Rolling, Scheme, TangentialResult,
};
use crate::contact::Kernel;
use crate::error::{KernelError, Result};
use crate::linalg::Cholesky;
use sets::NodeSet;

fn kernel_id(k: &Kernel) -> [f64; 5] {
    [
        k.mesh.l,
        k.mesh.half_length,
        k.mesh.half_width,
        k.youngs_modulus,
        k.poisson_ratio,
    ]
}

/// How a [`Stepper`] solves its steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepperMode {
    /// Active sets on updated Cholesky factors (small areas: few direct solves per step).
    ActiveSet,
    /// Conjugate gradients on FFT products, warm-started (large areas: O(N log N) per
    /// iteration, O(N) memory).
    Krylov,
}

impl StepperMode {
    /// The mode by name ("active-set" or "krylov").
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "active-set" => Ok(StepperMode::ActiveSet),
            "krylov" => Ok(StepperMode::Krylov),
            other => Err(KernelError::config(
                "mode",
                format!("expected \"auto\", \"active-set\" or \"krylov\", got {other:?}"),
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            StepperMode::ActiveSet => "active-set",
            StepperMode::Krylov => "krylov",
        }
    }
}

/// The tangential problem of each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RollingMode {
    /// Non-steady rolling: the tractions of the earlier steps carried by one element (eq 8).
    #[default]
    Transient,
    /// Quasi-steady: each step is steady rolling for its own pressure and creepages (the
    /// non-steady term switched off; the paper's contrast), warm-started from the last step.
    Steady,
}

impl RollingMode {
    /// "transient" or "steady".
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "transient" => Ok(RollingMode::Transient),
            "steady" => Ok(RollingMode::Steady),
            other => Err(KernelError::config(
                "rolling",
                format!("expected \"transient\" or \"steady\", got {other:?}"),
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RollingMode::Transient => "transient",
            RollingMode::Steady => "steady",
        }
    }
}

/// From this many nodes on, [`Stepper::with_scheme`] starts from rest in
/// [`StepperMode::Krylov`] (the crossover of the start-up from rest measured in
/// docs/benchmarks.md, "CONTACT-class solvers").
pub const KRYLOV_MIN_NODES: usize = 1000;

/// Below this many nodes a [`Stepper::with_scheme`] that started in Krylov mode hands over to
/// active sets once warm ([`HANDOVER_HALF_LENGTHS`]): rolling on, with sets that change by a
/// few nodes a step, the active sets win on a corrugated rail (2.5× at 1453 nodes, 3× at
/// 2291, 1.2× at 3007) and stay within 20 % on a smooth one at 2709 (docs/benchmarks.md,
/// "The warm step at fine meshes").
pub const ACTIVE_WARM_MAX_NODES: usize = 3000;

/// Rolled distance from rest, in half-lengths of the potential area, after which such a
/// stepper hands over: the start-up's transient has then crossed the area one and a half
/// times and the sets change slowly.
pub const HANDOVER_HALF_LENGTHS: f64 = 3.0;

/// Passes of an active-set loop before the step falls back to the iterative solver.
pub const MAX_OUTER: usize = 40;

/// Counters over the stepper's life (diagnostics and benchmarks).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    pub steps: usize,
    pub normal_passes: usize,
    pub tangential_passes: usize,
    pub factor_updates: usize,
    pub refactorisations: usize,
    pub normal_fallbacks: usize,
    pub tangential_fallbacks: usize,
    /// Wall time in the normal and the tangential problems, s.
    pub normal_s: f64,
    pub tangential_s: f64,
    /// The same for the last step alone, s.
    pub last_normal_s: f64,
    pub last_tangential_s: f64,
}

/// One earlier step, as the transport of the next steps reads it.
#[derive(Debug, Clone)]
struct Level {
    tx: Vec<f64>,
    ty: Vec<f64>,
    /// D p at that step's contact nodes (valid where `contact`): S′ − b′ there.
    ux: Vec<f64>,
    uy: Vec<f64>,
    contact: Vec<bool>,
    /// The row segments of its nonzero tractions (the products where `ux` is not known).
    segs: Segments,
}

/// What the next step reads of the earlier ones: their tractions and displacements (the
/// transport of eq 8) and the quasi-steady warm start. Taken before a step and put back with
/// [`Stepper::restore`], it lets the same step be solved again with other inputs (the
/// vehicle–track step's implicit coupling); the sets and factors are only warm starts and stay.
#[derive(Debug, Clone)]
pub struct StepperHistory {
    levels: Vec<Level>,
    grid_levels: Vec<krylov::GridLevel>,
    steady_tx: Vec<f64>,
    steady_ty: Vec<f64>,
    /// (when a Krylov-mode stepper hands over to active sets)
    steps_from_rest: usize,
}

/// The state carried from one transient step to the next.
#[derive(Debug, Clone)]
pub struct Stepper {
    n: usize,
    /// (l, half-length, half-width, E, ν) of the kernel the factors belong to.
    kernel_id: [f64; 5],
    // Normal problem: contact set (factor order), its factor D_CC = L Lᵀ, w1 = L⁻¹ 1.
    cset: NodeSet,
    nf: Cholesky,
    w1: Vec<f64>,
    w1_ok: bool,
    pressure: Vec<f64>,
    /// Pressure of the step before the last (for the contact-set prediction).
    pressure_prev: Vec<f64>,
    /// Gap (m) at the last step's admission candidates, by node, and this pass's list being filled.
    gap_last: Vec<(usize, f64)>,
    gap_now: Vec<(usize, f64)>,
    /// Gap at the candidates of the step before the last, node-indexed (NaN elsewhere), and
    /// those nodes (to reset them without sweeping all N).
    gap_prev: Vec<f64>,
    gap_prev_nodes: Vec<usize>,
    /// Whether to guess each step's contact set (off only in the tests that measure the guess).
    predict: bool,
    /// Passes of an active-set loop before the fallback ([`MAX_OUTER`]; lowered only in the
    /// tests that force fallbacks).
    max_outer: usize,
    // Tangential problem: stick set (factor order, 2 rows per node: x then y), slip directions.
    sset: NodeSet,
    tf: Cholesky,
    dir_x: Vec<f64>,
    dir_y: Vec<f64>,
    /// Slip directions at the end of the step before the last (zero where not slipping).
    pdir_x: Vec<f64>,
    pdir_y: Vec<f64>,
    /// The transport scheme of the local shift, and the earlier steps it reads, most recent
    /// first (at most the scheme's order; none at rest).
    scheme: Scheme,
    levels: Vec<Level>,
    /// The slip–slip blocks (D11, D12, D22) of `sblock_list` (slip nodes in sweep order), in
    /// single precision: they only steer the sweeps (S, which decides convergence, is recomputed
    /// from the f64 tables every pass), and half the bytes leave more of the L2 cache to the
    /// stick factor.
    sblock: Vec<f32>,
    sblock_list: Vec<usize>,
    /// The buffer the next merged block is written into (the previous block's storage).
    sblock_spare: Vec<f32>,
    /// n-sized index scratch (all `usize::MAX` between uses).
    scratch: Vec<usize>,
    /// All nodes in slip-sweep order (fixed by the mesh; see [`Stepper::new`]).
    sweep_order: Vec<usize>,
    /// Active-set or Krylov steps; in Krylov mode the last steps' tractions and displacements.
    mode: StepperMode,
    /// Steps from rest after which Krylov mode hands over to active sets (None: the mode stays),
    /// and the steps taken since rest.
    handover: Option<usize>,
    steps_from_rest: usize,
    grid_levels: Vec<krylov::GridLevel>,
    /// Products of a Krylov-mode CG before its fallback (`usize::MAX`, i.e. `max_iter`;
    /// lowered only in the tests that force fallbacks).
    max_products: usize,
    /// Transient or quasi-steady steps; in steady steps the last step's tractions (the warm
    /// start of the next; empty at rest).
    rolling: RollingMode,
    steady_tx: Vec<f64>,
    steady_ty: Vec<f64>,
    pub stats: StepStats,
}

impl Stepper {
    /// A stepper at rest for the kernel `k` (its node count fixes the state size), with the
    /// default transport scheme (BDF3).
    pub fn new(k: &Kernel) -> Self {
        Self::with_scheme(k, Scheme::default())
    }

    /// The same with the transport scheme `scheme` of the local shift.
    /// The mode is chosen by the size of the area: active sets below [`KRYLOV_MIN_NODES`];
    /// Krylov from rest and active sets once warm below [`ACTIVE_WARM_MAX_NODES`]; Krylov above.
    pub fn with_scheme(k: &Kernel, scheme: Scheme) -> Self {
        let n = k.mesh.n();
        if n < KRYLOV_MIN_NODES {
            return Self::with_mode(k, scheme, StepperMode::ActiveSet);
        }
        let mut s = Self::with_mode(k, scheme, StepperMode::Krylov);
        if n < ACTIVE_WARM_MAX_NODES {
            let m = &k.mesh;
            s.handover = Some((HANDOVER_HALF_LENGTHS * m.half_length / m.l).ceil() as usize);
        }
        s
    }

    /// The same in the given `mode`, kept for every step.
    pub fn with_mode(k: &Kernel, scheme: Scheme, mode: StepperMode) -> Self {
        let mut s = Self::new_sized(k.mesh.n());
        s.mode = mode;
        s.kernel_id = kernel_id(k);
        s.scheme = scheme;
        // Sweep order of the slip nodes: leading edge first (x descending), nodes of equal x
        // from the centre line outwards (fewest passes of the orders measured:
        // docs/measurement-log.md).
        let m = &k.mesh;
        s.sweep_order.sort_by(|&a, &b| {
            m.x[b]
                .total_cmp(&m.x[a])
                .then(m.y[a].abs().total_cmp(&m.y[b].abs()))
                .then(a.cmp(&b))
        });
        s
    }

    /// The transport scheme of the local shift.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// How the next step is solved (after a handover to active sets, see
    /// [`Stepper::with_scheme`]: [`StepperMode::ActiveSet`]).
    pub fn mode(&self) -> StepperMode {
        if self.mode == StepperMode::Krylov
            && self.handover.is_some_and(|s| self.steps_from_rest >= s)
        {
            StepperMode::ActiveSet
        } else {
            self.mode
        }
    }

    /// Steps from rest after which this stepper hands over from Krylov mode to active sets
    /// (None: its mode stays).
    pub fn handover_steps(&self) -> Option<usize> {
        self.handover
    }

    /// The same stepper with each step's tangential problem posed as `rolling` (at rest).
    pub fn with_rolling(mut self, rolling: RollingMode) -> Self {
        self.reset();
        self.rolling = rolling;
        self
    }

    /// Transient or quasi-steady steps.
    pub fn rolling(&self) -> RollingMode {
        self.rolling
    }

    /// The history the next step will read ([`StepperHistory`]).
    pub fn history(&self) -> StepperHistory {
        StepperHistory {
            levels: self.levels.clone(),
            grid_levels: self.grid_levels.clone(),
            steady_tx: self.steady_tx.clone(),
            steady_ty: self.steady_ty.clone(),
            steps_from_rest: self.steps_from_rest,
        }
    }

    /// Back to the history `h` taken from this stepper: the next step is solved as if the
    /// steps after `h` had not been taken (to the tolerance: the warm starts are kept).
    pub fn restore(&mut self, h: &StepperHistory) -> Result<()> {
        if h.levels.iter().any(|l| l.tx.len() != self.n)
            || h.grid_levels.len() > self.scheme.order()
            || h.levels.len() > self.scheme.order()
        {
            return Err(KernelError::config(
                "history",
                "taken from a stepper of another size or scheme",
            ));
        }
        self.levels.clone_from(&h.levels);
        self.grid_levels.clone_from(&h.grid_levels);
        self.steady_tx.clone_from(&h.steady_tx);
        self.steady_ty.clone_from(&h.steady_ty);
        self.steps_from_rest = h.steps_from_rest;
        Ok(())
    }

    /// Back to rest: zero tractions, no warm start (the factors are dropped; counters and the
    /// scheme kept). The transport's order ramps up again from the next step, and a stepper
    /// that handed over to active sets starts again in Krylov mode.
    pub fn reset(&mut self) {
        let (stats, id, scheme, handover) =
            (self.stats, self.kernel_id, self.scheme, self.handover);
        let mode = if handover.is_some() {
            StepperMode::Krylov
        } else {
            self.mode
        };
        let rolling = self.rolling;
        let order = std::mem::take(&mut self.sweep_order);
        *self = Self::new_sized(self.n);
        self.rolling = rolling;
        self.stats = stats;
        self.kernel_id = id;
        self.scheme = scheme;
        self.mode = mode;
        self.handover = handover;
        self.sweep_order = order;
    }

    fn new_sized(n: usize) -> Self {
        Stepper {
            n,
            kernel_id: [0.0; 5],
            cset: NodeSet::new(n),
            nf: Cholesky::new(),
            w1: Vec::new(),
            w1_ok: false,
            pressure: vec![0.0; n],
            pressure_prev: vec![0.0; n],
            gap_last: Vec::new(),
            gap_now: Vec::new(),
            gap_prev: vec![f64::NAN; n],
            gap_prev_nodes: Vec::new(),
            predict: true,
            max_outer: MAX_OUTER,
            sset: NodeSet::new(n),
            tf: Cholesky::new(),
            dir_x: vec![0.0; n],
            dir_y: vec![0.0; n],
            pdir_x: vec![0.0; n],
            pdir_y: vec![0.0; n],
            scheme: Scheme::default(),
            levels: Vec::new(),
            sblock: Vec::new(),
            sblock_list: Vec::new(),
            sblock_spare: Vec::new(),
            scratch: vec![usize::MAX; n],
            sweep_order: (0..n).collect(),
            mode: StepperMode::ActiveSet,
            handover: None,
            steps_from_rest: 0,
            grid_levels: Vec::new(),
            max_products: usize::MAX,
            rolling: RollingMode::Transient,
            steady_tx: Vec::new(),
            steady_ty: Vec::new(),
            stats: StepStats::default(),
        }
    }

    /// One step: the normal problem for `h` (m, without the approach) and `load`, then the
    /// transient tangential problem for `roll` with the tractions of the previous step carried
    /// by one element (from rest on the first step). `want_gap`: also compute the gap at every
    /// node (one more product over the contact set); otherwise `gap` is empty.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        k: &Kernel,
        h: &[f64],
        load: NormalLoad,
        roll: &Rolling,
        tol: f64,
        max_iter: usize,
        want_gap: bool,
    ) -> Result<(NormalResult, TangentialResult)> {
        // The factors and the carried displacements belong to one kernel: another mesh or
        // material would silently give wrong results.
        if k.mesh.n() != self.n || kernel_id(k) != self.kernel_id {
            return Err(KernelError::config(
                "kernel",
                format!(
                    "the stepper was made for another kernel ({} nodes, l, L, W, E, nu = {:?}); \
                     this one has {} nodes, {:?}",
                    self.n,
                    self.kernel_id,
                    k.mesh.n(),
                    kernel_id(k)
                ),
            ));
        }
        // The rolling parameters too, before the normal problem changes the state: an error must
        // leave the stepper as it was.
        validate_rolling(roll)?;
        if self.mode() != self.mode {
            self.hand_over_to_active_sets(k, roll.friction);
        }
        if self.mode == StepperMode::ActiveSet
            && self.levels.is_empty()
            && !self.grid_levels.is_empty()
        {
            // restored to a history taken before the handover
            self.levels_from_grid(k);
        }
        if self.rolling == RollingMode::Steady {
            return self.step_steady(k, h, load, roll, tol, max_iter, want_gap);
        }
        if self.mode == StepperMode::Krylov {
            return self.step_krylov(k, h, load, roll, tol, max_iter, want_gap);
        }
        let t0 = std::time::Instant::now();
        let nr = self.normal(k, h, load, tol, max_iter, want_gap)?;
        let t1 = std::time::Instant::now();
        let tr = self.tangential(k, &nr.pressure, roll, tol, max_iter)?;
        self.count_step(t0, t1);
        Ok((nr, tr))
    }

    /// Counts a finished step: its normal problem took t0..t1, its tangential one t1..now.
    fn count_step(&mut self, t0: std::time::Instant, t1: std::time::Instant) {
        self.stats.last_normal_s = (t1 - t0).as_secs_f64();
        self.stats.last_tangential_s = t1.elapsed().as_secs_f64();
        self.stats.normal_s += self.stats.last_normal_s;
        self.stats.tangential_s += self.stats.last_tangential_s;
        self.stats.steps += 1;
        self.steps_from_rest += 1;
    }

    /// A quasi-steady step: the normal problem as in a transient step, then steady rolling
    /// ([`solve_steady`]) for its pressure, started from the last step's tractions. The steady
    /// solution does not depend on the start, so only the cost depends on the history.
    #[allow(clippy::too_many_arguments)]
    fn step_steady(
        &mut self,
        k: &Kernel,
        h: &[f64],
        load: NormalLoad,
        roll: &Rolling,
        tol: f64,
        max_iter: usize,
        want_gap: bool,
    ) -> Result<(NormalResult, TangentialResult)> {
        let t0 = std::time::Instant::now();
        let nr = match self.mode {
            StepperMode::ActiveSet => self.normal(k, h, load, tol, max_iter, want_gap)?,
            StepperMode::Krylov => self.normal_krylov(k, h, load, tol, max_iter, want_gap)?,
        };
        let t1 = std::time::Instant::now();
        let init = (!self.steady_tx.is_empty())
            .then_some((self.steady_tx.as_slice(), self.steady_ty.as_slice()));
        let tr = solve_steady(k, &nr.pressure, roll, init, self.scheme, tol, max_iter)?;
        self.steady_tx.clone_from(&tr.tx);
        self.steady_ty.clone_from(&tr.ty);
        self.stats.tangential_passes += tr.iterations;
        self.count_step(t0, t1);
        Ok((nr, tr))
    }
}
