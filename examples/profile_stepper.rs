//! Profiling harness for the transient stepper alone (rust/stepper.rs): the paper's wheel on
//! rail (R 0.5 / 0.3 m, 100 kN, ξ = 0.2 %, μ = 0.35) over a rail with a 40 mm sinusoid, after a
//! start-up of 3 potential-area half-lengths; prints the best-of-`RC_REPS` (default 3) median
//! step time with its normal / tangential parts and the passes per step.
//!
//! `cargo run --release --example profile_stepper [l_mm=1.0] [steps=400] [tol=1e-6] [amp_um=10]
//! [scheme=bdf3]`
//! e.g. under `perf record` (amp_um = 0 gives the smooth rail: the same problem every step).
//! `RC_MODE=active|krylov` forces the stepper's mode (default: the one `Stepper::with_scheme`
//! chooses by the area's size); the mean step time is printed beside the median, since a
//! passage pays the mean.
use railcorr::contact::Scheme;
use railcorr::contact::StepperMode;
use railcorr::{Kernel, NormalLoad, Rolling, Stepper};
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let l = arg(1, 1.0) * 1e-3;
    let steps = arg(2, 400.0) as usize;
    let tol = arg(3, 1e-6);
    let amp = arg(4, 10.0) * 1e-6;
    let scheme = Scheme::parse(a.get(5).map_or("bdf3", String::as_str)).unwrap();
    let reps: usize = std::env::var("RC_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let mode = match std::env::var("RC_MODE").as_deref() {
        Ok("active") => Some(StepperMode::ActiveSet),
        Ok("krylov") => Some(StepperMode::Krylov),
        Ok(other) => panic!("RC_MODE = {other:?}: allowed are active, krylov"),
        Err(_) => None,
    };
    let k = Kernel::new(l, 12e-3, 9e-3, 210e9, 0.3).unwrap();
    let roll = Rolling {
        creep_x: 0.002,
        creep_y: 0.0,
        spin: 0.0,
        friction: 0.35,
    };
    let m = &k.mesh();
    let h_at = |shift: f64| -> Vec<f64> {
        (0..m.n())
            .map(|q| {
                let (x, y) = (m.x[q], m.y[q]);
                x * x / 1.0
                    + y * y / 0.6
                    + amp * (2.0 * std::f64::consts::PI * (x + shift) / 0.04).sin()
            })
            .collect()
    };
    let warm = (3.0 * 12e-3 / l).ceil() as usize;
    // The h of the timed steps, computed beforehand (the caller's cost, not the step's).
    let hs: Vec<Vec<f64>> = (warm + 1..=warm + steps)
        .map(|s| h_at(s as f64 * l))
        .collect();
    let mut best = (f64::INFINITY, 0.0, 0.0);
    let mut best_mean = f64::INFINITY;
    let mut per_step = (0.0, 0.0, 0.0);
    for _ in 0..reps.max(1) {
        let mut stp = match mode {
            Some(md) => Stepper::with_mode(&k, scheme, md),
            None => Stepper::with_scheme(&k, scheme),
        };
        for s in 1..=warm {
            let h = h_at(s as f64 * l);
            stp.step(&k, &h, NormalLoad::Force(100e3), &roll, tol, 5000, false)
                .unwrap();
        }
        let s0 = stp.stats;
        let (mut ts, mut tn, mut tt) = (Vec::new(), Vec::new(), Vec::new());
        for h in &hs {
            let t = Instant::now();
            stp.step(&k, h, NormalLoad::Force(100e3), &roll, tol, 5000, false)
                .unwrap();
            ts.push(t.elapsed().as_secs_f64() * 1e3);
            tn.push(stp.stats.last_normal_s * 1e3);
            tt.push(stp.stats.last_tangential_s * 1e3);
        }
        let st = stp.stats;
        best_mean = best_mean.min(ts.iter().sum::<f64>() / ts.len() as f64);
        let med = (median(&mut ts), median(&mut tn), median(&mut tt));
        if med.0 < best.0 {
            best = med;
        }
        let d = steps as f64;
        per_step = (
            (st.normal_passes - s0.normal_passes) as f64 / d,
            (st.tangential_passes - s0.tangential_passes) as f64 / d,
            (st.factor_updates - s0.factor_updates) as f64 / d,
        );
        assert_eq!(st.normal_fallbacks + st.tangential_fallbacks, 0);
    }
    println!(
        "N {} step_ms {:.4} normal_ms {:.4} tang_ms {:.4} normal_passes {:.2} tang_passes {:.2} updates/step {:.2} mean_ms {:.4}",
        k.mesh().n(),
        best.0,
        best.1,
        best.2,
        per_step.0,
        per_step.1,
        per_step.2,
        best_mean
    );
}
