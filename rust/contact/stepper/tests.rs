//! The stepper against the iterative solvers, step by step, on every path (set changes,
//! fallbacks, no contact, full sliding, approach control, two patches).
use super::tangential::SLIP_BLOCKS;
use super::*;
use crate::contact::influence::Block;
use crate::error::KernelError;
use crate::{solve_normal, solve_transient};

/// h of the paper's wheel on rail with a 10 µm, 40 mm sinusoid under the patch, shifted.
/// The paper's rolling: ξ = 0.2 %, no lateral creepage or spin, μ = 0.35.
fn paper_rolling() -> Rolling {
    Rolling {
        creep_x: 0.002,
        creep_y: 0.0,
        spin: 0.0,
        friction: 0.35,
    }
}

fn h_at(k: &Kernel, shift: f64, amp: f64) -> Vec<f64> {
    let m = &k.mesh;
    (0..m.n())
        .map(|q| {
            let (x, y) = (m.x[q], m.y[q]);
            x * x / (2.0 * 0.5)
                + y * y / (2.0 * 0.3)
                + amp * (2.0 * std::f64::consts::PI * (x + shift) / 0.04).sin()
        })
        .collect()
}

/// Runs `steps` steps with the stepper and with the iterative solvers (each warm-started
/// from its own previous step) and returns the largest differences of pressure and
/// tractions relative to p_max and μ p_max, and the stepper.
fn compare(
    k: &Kernel,
    steps: usize,
    load: impl Fn(usize) -> NormalLoad,
    roll: impl Fn(usize) -> Rolling,
    amp: f64,
    tol: f64,
) -> (f64, f64, Stepper) {
    let h = |s: usize| h_at(k, s as f64 * k.mesh.l, amp);
    compare_with(k, Stepper::new(k), steps, h, load, roll, tol)
}

/// `compare` for any undeformed distance h(step) and a given (possibly reconfigured)
/// stepper. Beyond pressures and tractions it checks, at every step: both residuals, the
/// gap, F_x, the slip S (it drives the wear; relative to d μ p_max, d the self-coefficient)
/// and the stick flags, which may differ only at nodes on their traction bound to within
/// the tolerance (either classification is then within it). Steps without contact must
/// give zero everywhere.
fn compare_with(
    k: &Kernel,
    mut st: Stepper,
    steps: usize,
    h: impl Fn(usize) -> Vec<f64>,
    load: impl Fn(usize) -> NormalLoad,
    roll: impl Fn(usize) -> Rolling,
    tol: f64,
) -> (f64, f64, Stepper) {
    let d = k.tables.get(Block::B11, 0, 0);
    let (mut dp, mut dt) = (0.0f64, 0.0f64);
    let mut p_ref: Option<Vec<f64>> = None;
    // (the iterative solver's history: its last steps' tractions, most recent first)
    let mut t_ref: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    let scheme = st.scheme();
    let mut gmax_prev = [0.0f64; 3];
    // (S carries the displacements of up to three earlier steps, with the weights a_j: its
    // rounding scales with Σ|a_j| and with the largest of their traction bounds)
    let a_sum: f64 = scheme.coefficients(3).iter().map(|v| v.abs()).sum::<f64>() / 2.0;
    for s in 1..=steps {
        let h = h(s);
        let (nr, tr) = st
            .step(k, &h, load(s), &roll(s), tol, 20_000, true)
            .unwrap();
        let rn = solve_normal(k, &h, load(s), p_ref.as_deref(), tol, 20_000).unwrap();
        let hist: Vec<(&[f64], &[f64])> = t_ref.iter().map(|(x, y)| (&x[..], &y[..])).collect();
        let rt =
            solve_transient(k, &rn.pressure, &roll(s), &hist, None, scheme, tol, 20_000).unwrap();
        let pm = rn.max_pressure;
        let mu = roll(s).friction;
        assert!(
            nr.residual <= tol && tr.residual <= tol,
            "step {s}: residuals"
        );
        if pm == 0.0 {
            let zero = |v: &[f64]| v.iter().all(|&x| x == 0.0);
            assert!(zero(&nr.pressure) && zero(&tr.tx) && zero(&tr.ty) && zero(&tr.sx));
            assert_eq!((tr.force_x, tr.force_y), (0.0, 0.0), "step {s}");
        }
        let gmax = mu * pm;
        let s_scale = a_sum * d * gmax_prev.iter().fold(gmax, |m, &v| m.max(v));
        gmax_prev.rotate_right(1);
        gmax_prev[0] = gmax;
        for q in 0..k.mesh.n() {
            if pm > 0.0 {
                dp = dp.max((nr.pressure[q] - rn.pressure[q]).abs() / pm);
                dt = dt.max((tr.tx[q] - rt.tx[q]).hypot(tr.ty[q] - rt.ty[q]) / gmax);
                let both = nr.pressure[q] > 0.0 && rn.pressure[q] > 0.0;
                if both {
                    let ds = (tr.sx[q] - rt.sx[q]).hypot(tr.sy[q] - rt.sy[q]) / s_scale;
                    assert!(
                        ds <= 50.0 * tol,
                        "step {s}, node {q}: slip differs by {ds:e}"
                    );
                } else {
                    // (contact sets differ only where the pressure is within tol of zero)
                    let pq = nr.pressure[q].max(rn.pressure[q]) / pm;
                    assert!(pq <= 10.0 * tol, "step {s}, node {q}: contact, p {pq:e}");
                }
            }
            if tr.stick[q] != rt.stick[q] {
                let off = (rt.tx[q].hypot(rt.ty[q]) - mu * rn.pressure[q]).abs() / gmax;
                assert!(
                    off <= 1e2 * tol,
                    "step {s}, node {q}: stick flag, {off:e} off"
                );
            }
            assert!(
                (nr.gap[q] - rn.gap[q]).abs() <= (10.0 * tol).max(1e-6) * rn.approach.abs(),
                "gap at {q}"
            );
        }
        // (the traction differences, ≤ ~20 tol μ p_max per node, summed over the patch)
        let f_tol = (30.0 * tol).max(1e-6) * mu * rn.normal_force;
        assert!((tr.force_x - rt.force_x).abs() <= f_tol, "step {s}: F_x");
        p_ref = Some(rn.pressure);
        t_ref.insert(0, (rt.tx, rt.ty));
        t_ref.truncate(scheme.order());
    }
    (dp, dt, st)
}

/// The block the stepper carries across set changes (the slip–slip block of `sblock_list`)
/// equals the influence tables entry by entry.
fn check_caches(st: &Stepper, k: &Kernel) {
    let m = &k.mesh;
    let at = |blk: usize, a: usize, b: usize| {
        let (ia, ja) = m.index[a];
        let (ib, jb) = m.index[b];
        k.tables.get(SLIP_BLOCKS[blk], ia - ib, ja - jb)
    };
    let ns = st.sblock_list.len();
    assert_eq!(st.sblock.len(), 3 * ns * ns);
    for (blk, a, b) in
        (0..3).flat_map(|x| (0..ns).flat_map(move |a| (0..ns).map(move |b| (x, a, b))))
    {
        let (qa, qb) = (st.sblock_list[a], st.sblock_list[b]);
        assert_eq!(
            st.sblock[blk * ns * ns + a * ns + b],
            at(blk, qa, qb) as f32
        );
    }
    assert!(ns > 0, "nothing cached: the test would not test anything");
}

#[test]
fn stepper_equals_the_iterative_solvers_over_a_corrugated_rail() {
    // Paper case (100 kN, ξ = 0.2 %, μ = 0.35) from rest over 36 mm of a 40 mm sinusoid:
    // start-up transient, then a moving patch; both solvers to tol 1e-9.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let roll = paper_rolling();
    let (dp, dt, st) = compare(&k, 36, |_| NormalLoad::Force(100e3), |_| roll, 10e-6, 1e-9);
    // Two solutions each within the residual 1e-9 of the same problem: differences of a
    // few 1e-9 relative (the residual bounds each one's distance to the exact solution
    // through the conditioning of D, ~10 here).
    assert!(dp < 2e-8, "pressure difference {dp:e}");
    assert!(dt < 2e-8, "traction difference {dt:e}");
    assert_eq!(st.stats.steps, 36);
    assert_eq!(st.stats.normal_fallbacks + st.stats.tangential_fallbacks, 0);
    // Once started, a step is a few passes, not a solve from scratch.
    assert!(st.stats.refactorisations <= 3, "{:?}", st.stats);
    check_caches(&st, &k);
}

#[test]
fn steps_after_fallbacks_equal_the_iterative_solvers() {
    // Active-set loops cut at one pass: many steps fall back to the iterative solvers
    // (measured: 5 normal and 30 tangential fallbacks in 30 steps),
    // whose results the factors are then rebuilt from; those steps and the ones after them
    // must still equal the iterative solution.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let mut st = Stepper::new(&k);
    st.max_outer = 1;
    let h = |s: usize| h_at(&k, s as f64 * k.mesh.l, 10e-6);
    let (dp, dt, st) = compare_with(
        &k,
        st,
        30,
        h,
        |_| NormalLoad::Force(100e3),
        |_| paper_rolling(),
        1e-9,
    );
    let f = (st.stats.normal_fallbacks, st.stats.tangential_fallbacks);
    assert!(f.0 >= 1 && f.1 >= 5, "fallbacks (normal, tangential) {f:?}");
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e} {:?}", st.stats);
}

#[test]
fn a_rejected_step_leaves_the_stepper_as_it_was() {
    // Bad rolling input is refused before the normal problem moves any state: the next
    // step equals that of a copy that never saw the bad one.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let mut st = Stepper::new(&k);
    let load = NormalLoad::Force(100e3);
    for s in 1..=6 {
        let h = h_at(&k, s as f64 * k.mesh.l, 10e-6);
        st.step(&k, &h, load, &paper_rolling(), 1e-9, 20_000, false)
            .unwrap();
    }
    let mut copy = st.clone();
    let h = h_at(&k, 7.0 * k.mesh.l, 10e-6);
    for (bad, field) in [
        (
            Rolling {
                friction: 0.0,
                ..paper_rolling()
            },
            "friction",
        ),
        (
            Rolling {
                creep_y: f64::NAN,
                ..paper_rolling()
            },
            "creepage_y",
        ),
    ] {
        let e = st.step(&k, &h, load, &bad, 1e-9, 20_000, false);
        assert!(
            matches!(e, Err(KernelError::Config { field: ref f, .. }) if f == field),
            "{e:?}"
        );
    }
    let a = st
        .step(&k, &h, load, &paper_rolling(), 1e-9, 20_000, false)
        .unwrap();
    let b = copy
        .step(&k, &h, load, &paper_rolling(), 1e-9, 20_000, false)
        .unwrap();
    assert_eq!(
        (a.0.pressure, a.1.tx, a.1.ty),
        (b.0.pressure, b.1.tx, b.1.ty)
    );
    // The history the next guess extrapolates from, and the counters, too (a normal
    // problem run for the rejected step would have made its pressure the "previous" one).
    assert_eq!(st.pressure_prev, copy.pressure_prev);
    assert_eq!(st.stats.normal_passes, copy.stats.normal_passes);
}

#[test]
fn two_patches_share_the_load() {
    // Two paraboloids 10 mm apart under 20 kN, a 5 µm, 20 mm corrugation moving under
    // both: two separate patches (half-length ~3.5 mm each), each with its own stick zone.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let m = &k.mesh;
    let h = |s: usize| -> Vec<f64> {
        (0..m.n())
            .map(|q| {
                let (x, y) = (m.x[q], m.y[q]);
                let c = 5e-3f64.copysign(x);
                let w = 2.0 * std::f64::consts::PI * (x + s as f64 * m.l) / 0.02;
                (x - c).powi(2) / 1.0 + y * y / 0.6 + 5e-6 * w.sin()
            })
            .collect()
    };
    let load = |_| NormalLoad::Force(20e3);
    let (dp, dt, st) = compare_with(&k, Stepper::new(&k), 24, h, load, |_| paper_rolling(), 1e-9);
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e} {:?}", st.stats);
    let side = |pos: bool| {
        (0..m.n())
            .filter(|&q| st.pressure[q] > 0.0 && (m.x[q] > 0.0) == pos)
            .count()
    };
    let middle = (0..m.n()).filter(|&q| st.pressure[q] > 0.0 && m.x[q].abs() < 1e-3);
    assert!(
        side(true) > 10 && side(false) > 10,
        "{} {}",
        side(true),
        side(false)
    );
    assert_eq!(middle.count(), 0, "the patches must stay apart");
    assert_eq!(st.stats.normal_fallbacks + st.stats.tangential_fallbacks, 0);
}

#[test]
fn loads_down_to_no_contact_and_single_nodes_creepage_from_stick_to_sliding() {
    // Load and creepage vary as over a dip: no contact by the approach's trivial path
    // (h − δ ≥ 0 everywhere), loads of a few newtons (one to a few nodes in contact, where
    // the iterative solver has its own one-node path), and the creepage from zero (full
    // stick but at the rear edge) to full sliding and reversed.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let load = |s: usize| match s {
        1..=6 => NormalLoad::Force(100e3),
        7 | 8 => NormalLoad::Approach(-1e-4),
        9..=12 => NormalLoad::Force(60e3),
        13 | 14 => NormalLoad::Force(2.0),
        15 => NormalLoad::Force(0.05),
        16..=20 => NormalLoad::Force(100e3),
        21 => NormalLoad::Force(1e-3),
        _ => NormalLoad::Force(80e3),
    };
    let roll = |s: usize| Rolling {
        creep_x: match s {
            1..=10 => 0.002,
            11..=17 => 0.0,
            18..=21 => 0.05,
            _ => -0.001,
        },
        ..paper_rolling()
    };
    let h = |s: usize| h_at(&k, s as f64 * k.mesh.l, 10e-6);
    let (dp, dt, st) = compare_with(&k, Stepper::new(&k), 26, h, load, roll, 1e-9);
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e} {:?}", st.stats);
}

#[test]
fn coarse_tolerances_hold_their_residuals() {
    // At tol 1e-4 and 1e-3 (stick flags may then differ at nodes within tol of their
    // bound): each solution is within its residual of the exact one, through the
    // conditioning of D (~10), so the two differ by at most ~2·10·tol.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    for tol in [1e-4, 1e-3] {
        let load = |_| NormalLoad::Force(100e3);
        let (dp, dt, st) = compare(&k, 40, load, |_| paper_rolling(), 10e-6, tol);
        assert!(
            dp < 20.0 * tol && dt < 20.0 * tol,
            "tol {tol:e}: dp {dp:e} dt {dt:e}"
        );
        assert_eq!(st.stats.normal_fallbacks + st.stats.tangential_fallbacks, 0);
    }
}

#[test]
fn stepper_equals_the_iterative_solvers_for_every_transport_scheme() {
    // Each scheme over a corrugated rail with spin and η (slip directions far from uniform,
    // both components of the carried displacements in play), from rest: the stepper's own
    // history and the iterative solver's, handed in, give the same steps to the tolerance.
    // The stepper keeps the scheme's order of levels, and reset clears them.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let roll = |s: usize| Rolling {
        creep_x: 0.0015 * (1.0 + 0.3 * (s as f64 * 0.4).sin()),
        creep_y: 0.0008,
        spin: 0.4,
        friction: 0.3,
    };
    let h = |s: usize| h_at(&k, s as f64 * k.mesh.l, 8e-6);
    for scheme in [Scheme::Paper, Scheme::Bdf2, Scheme::Bdf3] {
        let st = Stepper::with_scheme(&k, scheme);
        let load = |_| NormalLoad::Force(100e3);
        let (dp, dt, mut st) = compare_with(&k, st, 20, h, load, roll, 1e-9);
        assert!(
            dp < 2e-8 && dt < 2e-8,
            "{scheme:?}: dp {dp:e} dt {dt:e} {:?}",
            st.stats
        );
        assert_eq!(st.stats.normal_fallbacks + st.stats.tangential_fallbacks, 0);
        assert_eq!(st.levels.len(), scheme.order(), "{scheme:?}");
        check_caches(&st, &k);
        st.reset();
        assert!(st.levels.is_empty());
        assert_eq!(st.scheme(), scheme, "reset keeps the scheme");
    }
}

#[test]
fn stepper_with_spin_lateral_creepage_and_prescribed_approach() {
    // Slip directions far from uniform (spin and η), varying creepage, approach control.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let roll = |s: usize| Rolling {
        creep_x: 0.001 * (1.0 + 0.3 * (s as f64 * 0.4).sin()),
        creep_y: 0.0008,
        spin: 0.4,
        friction: 0.3,
    };
    let (dp, dt, st) = compare(&k, 24, |_| NormalLoad::Approach(8e-5), roll, 5e-6, 1e-9);
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e} {:?}", st.stats);
    check_caches(&st, &k);
}

#[test]
fn a_series_compliance_in_the_stepper_equals_the_iterative_solver() {
    // The free approach δ₀ and the compliance c vary step by step over a corrugated rail (the
    // vehicle–track loop's load), from no compliance to one that takes a third of the approach;
    // every step must equal the PK solver's (δ = δ₀ − c Fn, exact within the step) and close
    // the loop, δ + c Fn = δ₀.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.3).unwrap();
    let load = |s: usize| NormalLoad::Compliant {
        approach: 1.2e-4 + 1e-5 * (0.5 * s as f64).sin(),
        compliance: [0.0, 1e-10, 3e-10, 1e-11][s % 4],
    };
    let (dp, dt, st) = compare(&k, 30, load, |_| paper_rolling(), 10e-6, 1e-9);
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e} {:?}", st.stats);
    assert_eq!(st.stats.normal_fallbacks, 0, "{:?}", st.stats);
    let mut st = Stepper::new(&k);
    for s in 1..=12 {
        let h = h_at(&k, s as f64 * k.mesh.l, 10e-6);
        let (nr, _) = st
            .step(&k, &h, load(s), &paper_rolling(), 1e-9, 5000, false)
            .unwrap();
        let NormalLoad::Compliant {
            approach,
            compliance,
        } = load(s)
        else {
            unreachable!()
        };
        let miss = (nr.approach + compliance * nr.normal_force - approach).abs();
        assert!(miss < 1e-12 * approach, "step {s}: {miss:e}");
    }
}

#[test]
fn the_contact_set_guess_saves_normal_passes_and_changes_no_result() {
    // Paper case over a corrugated rail, once started: with the guess from the last two
    // steps most steps take one normal pass (measured 1.18 per step against 1.55 without,
    // l = 1 mm, 400 steps); the passes still decide, so both give the same solution.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.3).unwrap();
    let roll = paper_rolling();
    let run = |predict: bool| {
        let mut st = Stepper::new(&k);
        st.predict = predict;
        let mut out = Vec::new();
        let mut s0 = st.stats;
        for s in 1..=120 {
            if s == 41 {
                s0 = st.stats;
            }
            let h = h_at(&k, s as f64 * k.mesh.l, 10e-6);
            let (nr, _) = st
                .step(&k, &h, NormalLoad::Force(100e3), &roll, 1e-9, 5000, false)
                .unwrap();
            assert!(nr.residual <= 1e-9);
            out.push(nr);
        }
        assert_eq!(st.stats.normal_fallbacks + st.stats.tangential_fallbacks, 0);
        let passes = (st.stats.normal_passes - s0.normal_passes) as f64 / 80.0;
        (passes, out)
    };
    let (with, a) = run(true);
    let (without, b) = run(false);
    assert!(
        with <= 1.35 && without >= 1.4,
        "{with} / {without} passes per step"
    );
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra.contact, rb.contact);
        let dp = ra
            .pressure
            .iter()
            .zip(&rb.pressure)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(dp <= 1e-9 * ra.max_pressure, "{dp:e}");
    }
}

#[test]
fn a_guess_that_would_drop_the_whole_contact_set_is_not_taken() {
    // The approach falls from 100 to 20 µm and then to 19 µm: the pressures extrapolated
    // from the last two steps (p ∝ √δ at the centre: 2·0.45 − 1 < 0) are negative at every
    // node, so the guess would empty the contact set. The step must start from the last
    // set instead (an empty one would fall back to the iterative solver), and still equal
    // the iterative solution.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.3).unwrap();
    let delta = |s: usize| match s {
        1..=3 => 1e-4,
        4 => 2e-5,
        _ => 1.9e-5,
    };
    let (dp, dt, st) = compare(
        &k,
        5,
        |s| NormalLoad::Approach(delta(s)),
        |_| paper_rolling(),
        0.0,
        1e-9,
    );
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e}");
    assert_eq!(st.stats.normal_fallbacks, 0, "{:?}", st.stats);
}

#[test]
fn steady_rolling_on_a_smooth_rail_takes_about_one_pass_per_step() {
    // Paper case on a smooth rail, once the start-up transient has died out (200 mm rolled,
    // ~13 patch lengths): every step is the same problem, so the warm start is the solution
    // to rounding. Extrapolating the slip directions' rounding-level turns (which the
    // extrapolation's tolerance rule prevents) costs a second pass per step: measured 1.00
    // tangential passes per step with the rule, 2.17 without.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.3).unwrap();
    let roll = paper_rolling();
    let h = h_at(&k, 0.0, 0.0);
    let mut st = Stepper::new(&k);
    for _ in 0..200 {
        st.step(&k, &h, NormalLoad::Force(100e3), &roll, 1e-6, 5000, false)
            .unwrap();
    }
    let s0 = st.stats;
    let steps = 60;
    let mut last = None;
    for _ in 0..steps {
        last = Some(
            st.step(&k, &h, NormalLoad::Force(100e3), &roll, 1e-6, 5000, false)
                .unwrap(),
        );
    }
    let per_step = (st.stats.tangential_passes - s0.tangential_passes) as f64 / steps as f64;
    assert!(per_step <= 1.5, "{per_step} tangential passes per step");
    assert_eq!(st.stats.tangential_fallbacks + st.stats.normal_fallbacks, 0);
    let (_, tr) = last.unwrap();
    assert!(tr.residual <= 1e-6 && tr.force_x < 0.0 && tr.stick_fraction > 0.0);
}

#[test]
fn stepper_full_sliding_and_no_contact_and_reset() {
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let roll = Rolling {
        creep_x: 0.05,
        creep_y: 0.0,
        spin: 0.0,
        friction: 0.3,
    };
    let mut st = Stepper::new(&k);
    let h = h_at(&k, 0.0, 0.0);
    let mut last = None;
    for _ in 0..20 {
        last = Some(
            st.step(&k, &h, NormalLoad::Force(80e3), &roll, 1e-9, 20_000, false)
                .unwrap(),
        );
    }
    let (nr, tr) = last.unwrap();
    assert!(nr.gap.is_empty(), "want_gap = false leaves the gap out");
    // Large creepage: everything slides, |F| = μ Fn.
    assert_eq!(tr.stick_fraction, 0.0);
    let ratio = tr.force_x.hypot(tr.force_y) / (0.3 * nr.normal_force);
    // (issue: 0.1 %; the B12 coupling turns the slip directions by ~1e-3 rad, so
    // |Σ g e| falls short of Σ g by ~5e-6)
    assert!(
        (ratio - 1.0).abs() < 1e-4,
        "ratio {ratio} stick {} {:?}",
        tr.stick_fraction,
        st.stats
    );
    assert!(tr.force_x < 0.0, "traction opposes the positive creepage");
    // No contact: zero forces, not an error; then contact again.
    let (n0, t0) = st
        .step(&k, &h, NormalLoad::Force(0.0), &roll, 1e-9, 20_000, true)
        .unwrap();
    assert_eq!(n0.normal_force, 0.0);
    assert_eq!(t0.force_x, 0.0);
    let (n1, _) = st
        .step(&k, &h, NormalLoad::Force(80e3), &roll, 1e-9, 20_000, true)
        .unwrap();
    assert!((n1.normal_force / 80e3 - 1.0).abs() < 1e-9);
    // Reset: back to rest, the first step equals a fresh stepper's.
    st.reset();
    let mut fresh = Stepper::new(&k);
    let a = st
        .step(&k, &h, NormalLoad::Force(80e3), &roll, 1e-9, 20_000, true)
        .unwrap();
    let b = fresh
        .step(&k, &h, NormalLoad::Force(80e3), &roll, 1e-9, 20_000, true)
        .unwrap();
    assert_eq!(a.1.tx, b.1.tx);
    // A kernel of another size is refused with a named error.
    let k2 = Kernel::new(2e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let e = st.step(
        &k2,
        &h_at(&k2, 0.0, 0.0),
        NormalLoad::Force(1e3),
        &roll,
        1e-9,
        10,
        true,
    );
    assert!(matches!(e, Err(KernelError::Config { ref field, .. }) if field == "kernel"));
    // So is a kernel of the same size but another material (the factors would not fit).
    let k3 = Kernel::new(1e-3, 12e-3, 9e-3, 200e9, 0.28).unwrap();
    let e = st.step(&k3, &h, NormalLoad::Force(1e3), &roll, 1e-9, 10, true);
    assert!(matches!(e, Err(KernelError::Config { ref field, .. }) if field == "kernel"));
    // Bad input is named, as in the iterative solvers.
    let mut bad = h.clone();
    bad[3] = f64::NAN;
    let e = st.step(&k, &bad, NormalLoad::Force(1e3), &roll, 1e-9, 10, true);
    assert!(matches!(e, Err(KernelError::Config { ref field, .. }) if field == "h"));
}

/// The rolling of the Krylov-mode tests: lateral creepage and spin besides ξ.
fn spin_rolling() -> Rolling {
    Rolling {
        creep_x: 1.5e-3,
        creep_y: -5e-4,
        spin: 0.4,
        friction: 0.35,
    }
}

#[test]
fn krylov_mode_equals_the_iterative_solvers_for_every_scheme() {
    // The Krylov mode (PK and TangCG on FFT products, the earlier steps' displacements read
    // on the FFT grid) from rest over 30 mm of the corrugated rail, with lateral creepage and
    // spin, through three steps without contact (the load off and on again), every scheme.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    for scheme in [Scheme::Paper, Scheme::Bdf2, Scheme::Bdf3] {
        let st = Stepper::with_mode(&k, scheme, StepperMode::Krylov);
        let h = |s: usize| h_at(&k, s as f64 * k.mesh.l, 10e-6);
        let load = |s: usize| NormalLoad::Force(if (12..15).contains(&s) { 0.0 } else { 100e3 });
        let (dp, dt, st) = compare_with(&k, st, 30, h, load, |_| spin_rolling(), 1e-9);
        assert!(dp < 2e-8 && dt < 2e-8, "{scheme:?}: dp {dp:e} dt {dt:e}");
        assert_eq!(st.mode(), StepperMode::Krylov);
        assert_eq!(st.stats.tangential_fallbacks, 0, "{:?}", st.stats);
        // (TangCG warm-started: tens of products a step, not hundreds of sweeps)
        assert!(st.stats.tangential_passes < 60 * 30, "{:?}", st.stats);
    }
}

#[test]
fn krylov_mode_falls_back_to_gauss_seidel_and_resets() {
    // CG cut at two products: every step with contact falls back to projected Gauss–Seidel
    // (from the same start and history), and the steps still equal the iterative solvers;
    // after `reset` the mode is kept and the first step is a step from rest again.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let mut st = Stepper::with_mode(&k, Scheme::Bdf3, StepperMode::Krylov);
    st.max_products = 2;
    let h = |s: usize| h_at(&k, s as f64 * k.mesh.l, 10e-6);
    let (dp, dt, mut st) = compare_with(
        &k,
        st,
        8,
        h,
        |_| NormalLoad::Force(100e3),
        |_| paper_rolling(),
        1e-9,
    );
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e}");
    assert_eq!(st.stats.tangential_fallbacks, 8, "{:?}", st.stats);
    st.reset();
    st.max_products = usize::MAX;
    assert_eq!(st.mode(), StepperMode::Krylov);
    let (dp, dt, _) = compare_with(
        &k,
        st,
        3,
        h,
        |_| NormalLoad::Force(100e3),
        |_| paper_rolling(),
        1e-9,
    );
    assert!(dp < 2e-8 && dt < 2e-8, "after reset: dp {dp:e} dt {dt:e}");
}

#[test]
fn the_mode_follows_the_size_of_the_area() {
    let small = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    assert!(small.mesh.n() < KRYLOV_MIN_NODES);
    assert_eq!(Stepper::new(&small).mode(), StepperMode::ActiveSet);
    assert_eq!(Stepper::new(&small).handover_steps(), None);
    // mid sizes start in Krylov mode and hand over to active sets after 3 half-lengths
    let mid = Kernel::new(0.4e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    assert!((KRYLOV_MIN_NODES..ACTIVE_WARM_MAX_NODES).contains(&mid.mesh.n()));
    assert_eq!(Stepper::new(&mid).mode(), StepperMode::Krylov);
    assert_eq!(Stepper::new(&mid).handover_steps(), Some(90));
    let forced = Stepper::with_mode(&mid, Scheme::default(), StepperMode::Krylov);
    assert_eq!(forced.handover_steps(), None);
    let large = Kernel::new(0.3e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    assert!(large.mesh.n() >= ACTIVE_WARM_MAX_NODES);
    assert_eq!(Stepper::new(&large).mode(), StepperMode::Krylov);
    assert_eq!(Stepper::new(&large).handover_steps(), None);
}

/// A Krylov-mode stepper that hands over to active sets after `after` steps (the handover of
/// the mid sizes, on the small test mesh).
fn handing_over(k: &Kernel, after: usize) -> Stepper {
    let mut st = Stepper::with_mode(k, Scheme::Bdf3, StepperMode::Krylov);
    st.handover = Some(after);
    st
}

#[test]
fn the_handover_from_krylov_to_active_sets_keeps_every_step_equal_to_the_iterative_solvers() {
    // Over the corrugated rail, with the handover at step 8 (the transport then reads the
    // three Krylov steps before it from the levels converted off the grid, and the slip set is
    // seeded from their tractions): every step, before and after, equals the iterative solvers
    // to the tolerance. A wrong conversion (a shift of one node, a sign) fails it by orders.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let st = handing_over(&k, 8);
    let h = |s: usize| h_at(&k, s as f64 * k.mesh.l, 10e-6);
    let (dp, dt, mut st) = compare_with(
        &k,
        st,
        20,
        h,
        |_| NormalLoad::Force(100e3),
        |_| paper_rolling(),
        1e-9,
    );
    assert!(dp < 2e-8 && dt < 2e-8, "dp {dp:e} dt {dt:e}");
    assert_eq!(st.mode(), StepperMode::ActiveSet);
    assert!(st.stats.factor_updates + st.stats.refactorisations > 0);
    assert_eq!(st.stats.tangential_fallbacks + st.stats.normal_fallbacks, 0);
    // back at rest it starts in Krylov mode again
    st.reset();
    assert_eq!(st.mode(), StepperMode::Krylov);
}

#[test]
fn a_step_retaken_across_the_handover_equals_the_step_taken_once() {
    // The history taken before the handover step holds only Krylov levels; restored after
    // the trial step has handed over, the retaken step must read them as the step taken once.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let tol = 1e-9;
    let right = |st: &mut Stepper, h: &[f64]| {
        let load = NormalLoad::Force(100e3);
        st.step(&k, h, load, &paper_rolling(), tol, 20_000, false)
            .unwrap()
            .1
    };
    let wrong = Rolling {
        creep_x: -0.001,
        ..paper_rolling()
    };
    let (mut a, mut b) = (handing_over(&k, 6), handing_over(&k, 6));
    for s in 1..=12 {
        let h = h_at(&k, s as f64 * k.mesh.l, 10e-6);
        let ta = right(&mut a, &h);
        let before = b.history();
        b.step(&k, &h, NormalLoad::Force(80e3), &wrong, tol, 20_000, false)
            .unwrap();
        b.restore(&before).unwrap();
        let tb = right(&mut b, &h);
        let g = ta.tx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = (0..k.mesh.n()).fold(0.0f64, |m, q| {
            m.max((ta.tx[q] - tb.tx[q]).abs().max((ta.ty[q] - tb.ty[q]).abs()))
        });
        assert!(worst < 1e-6 * g, "step {s}: {worst:e} of {g:e}");
        assert_eq!(a.mode(), b.mode(), "step {s}");
    }
    assert_eq!(b.mode(), StepperMode::ActiveSet);
}

#[test]
fn a_steady_step_is_the_limit_of_transient_steps_and_forgets_its_history() {
    // On a smooth rail under constant load and creepage the transient steps settle, within a
    // few patch lengths, on steady rolling: the quasi-steady stepper gives that limit at once,
    // from its first step, while the first transient step from rest carries a fraction of it.
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.3).unwrap();
    let roll = paper_rolling();
    let h = h_at(&k, 0.0, 0.0);
    let load = NormalLoad::Force(100e3);
    let mut tr_st = Stepper::new(&k);
    let (_, first) = tr_st.step(&k, &h, load, &roll, 1e-8, 5000, false).unwrap();
    let mut limit = first.force_x;
    for _ in 0..250 {
        limit = tr_st
            .step(&k, &h, load, &roll, 1e-8, 5000, false)
            .unwrap()
            .1
            .force_x;
    }
    let mut qs = Stepper::new(&k).with_rolling(RollingMode::Steady);
    assert_eq!(qs.rolling(), RollingMode::Steady);
    let one = qs.step(&k, &h, load, &roll, 1e-8, 5000, false).unwrap().1;
    let two = qs.step(&k, &h, load, &roll, 1e-8, 5000, false).unwrap().1;
    assert!(limit < 0.0 && one.force_x < 0.0);
    assert!(
        (one.force_x - limit).abs() <= 1e-4 * limit.abs(),
        "steady {} vs transient limit {limit}",
        one.force_x
    );
    assert!((two.force_x - one.force_x).abs() <= 1e-6 * limit.abs());
    assert!(
        first.force_x.abs() < 0.5 * limit.abs(),
        "the first transient step from rest ({}) carries part of the steady force ({limit})",
        first.force_x
    );
    // reset keeps the mode; the counters count the steady steps
    qs.reset();
    assert_eq!(qs.rolling(), RollingMode::Steady);
    assert_eq!(qs.stats.steps, 2);
}

#[test]
fn steady_steps_over_a_corrugated_rail_equal_cold_steady_solves_in_both_modes() {
    // The warm start changes only the cost: each step equals steady rolling solved from rest
    // for that step's pressure (to the tolerance), with the normal problem of either mode.
    for (l, mode) in [(1e-3, StepperMode::ActiveSet), (1e-3, StepperMode::Krylov)] {
        let k = Kernel::new(l, 12e-3, 9e-3, 210e9, 0.28).unwrap();
        let mut st =
            Stepper::with_mode(&k, Scheme::default(), mode).with_rolling(RollingMode::Steady);
        let roll = paper_rolling();
        let mut p_ref: Option<Vec<f64>> = None;
        for s in 0..12 {
            let h = h_at(&k, s as f64 * l, 10e-6);
            let (nr, tr) = st
                .step(&k, &h, NormalLoad::Force(100e3), &roll, 1e-8, 20_000, false)
                .unwrap();
            let rn = solve_normal(
                &k,
                &h,
                NormalLoad::Force(100e3),
                p_ref.as_deref(),
                1e-8,
                20_000,
            )
            .unwrap();
            let pmax = rn.pressure.iter().copied().fold(0.0, f64::max);
            let dp = nr
                .pressure
                .iter()
                .zip(&rn.pressure)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                dp <= 1e-5 * pmax,
                "{mode:?} step {s}: pressure differs by {dp:e}"
            );
            let cold = solve_steady(
                &k,
                &nr.pressure,
                &roll,
                None,
                Scheme::default(),
                1e-8,
                20_000,
            )
            .unwrap();
            let dt = tr
                .tx
                .iter()
                .zip(&cold.tx)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                dt <= 1e-5 * 0.28 * pmax,
                "{mode:?} step {s}: tractions differ from the cold steady solve by {dt:e}"
            );
            assert!((tr.force_x - cold.force_x).abs() <= 1e-5 * cold.force_x.abs());
            p_ref = Some(rn.pressure);
        }
    }
}

#[test]
fn the_rolling_mode_is_parsed_by_name() {
    assert_eq!(RollingMode::parse("steady").unwrap(), RollingMode::Steady);
    assert_eq!(
        RollingMode::parse("transient").unwrap(),
        RollingMode::Transient
    );
    assert_eq!(RollingMode::default(), RollingMode::Transient);
    let e = RollingMode::parse("quasi").unwrap_err();
    assert_eq!(e.field(), Some("rolling"));
    assert!(e.to_string().contains("quasi"));
}

#[test]
fn a_step_retaken_from_its_history_equals_the_step_taken_once() {
    // Two steppers over the corrugated rail: one steps straight on; the other solves each
    // step first with other creepages and load, restores the history taken before it, and
    // solves it again with the right ones. They must agree to the tolerance at every step
    // (the history carries what the transport reads; the sets are only warm starts), in
    // each mode and rolling; and a wrong retake must change the result (the test can fail).
    let k = Kernel::new(1e-3, 12e-3, 9e-3, 210e9, 0.28).unwrap();
    let tol = 1e-9;
    // the step as it should be taken: the paper's rolling at 100 kN
    let right = |st: &mut Stepper, h: &[f64]| {
        st.step(
            &k,
            h,
            NormalLoad::Force(100e3),
            &paper_rolling(),
            tol,
            20_000,
            false,
        )
        .unwrap()
        .1
    };
    for (mode, rolling) in [
        (StepperMode::ActiveSet, RollingMode::Transient),
        (StepperMode::Krylov, RollingMode::Transient),
        (StepperMode::ActiveSet, RollingMode::Steady),
    ] {
        let mut a = Stepper::with_mode(&k, Scheme::Bdf3, mode).with_rolling(rolling);
        let mut b = Stepper::with_mode(&k, Scheme::Bdf3, mode).with_rolling(rolling);
        let wrong = Rolling {
            creep_x: -0.001,
            creep_y: 0.0004,
            ..paper_rolling()
        };
        let mut worst = 0.0f64;
        for s in 1..=20 {
            let h = h_at(&k, s as f64 * k.mesh.l, 10e-6);
            let ta = right(&mut a, &h);
            let before = b.history();
            let (_, tw) = b
                .step(&k, &h, NormalLoad::Force(80e3), &wrong, tol, 20_000, false)
                .unwrap();
            assert!((tw.force_x - ta.force_x).abs() > 100.0, "the trial differs");
            b.restore(&before).unwrap();
            let tb = right(&mut b, &h);
            let g = ta
                .tx
                .iter()
                .chain(&ta.ty)
                .fold(0.0f64, |m, v| m.max(v.abs()));
            for q in 0..k.mesh.n() {
                worst = worst.max((ta.tx[q] - tb.tx[q]).abs().max((ta.ty[q] - tb.ty[q]).abs()));
            }
            assert!(
                worst < 1e-6 * g,
                "{mode:?} {rolling:?} step {s}: {worst:e} of {g:e}"
            );
        }
        // without the restore, the trial's tractions would be carried into the next step
        let h = h_at(&k, 21.0 * k.mesh.l, 10e-6);
        let before = b.history();
        let mut c = b.clone();
        c.step(&k, &h, NormalLoad::Force(80e3), &wrong, tol, 20_000, false)
            .unwrap();
        let tc = right(&mut c, &h);
        b.restore(&before).unwrap();
        let tb = right(&mut b, &h);
        if rolling == RollingMode::Transient {
            assert!(
                (tc.force_x - tb.force_x).abs() > 10.0,
                "{mode:?}: the history matters"
            );
        }
    }
}
