//! The contact solvers against each other at CONTACT's benchmark sizes: the paper's wheel on
//! rail (R 0.5 / 0.3 m, 100 kN, E 210 GPa, ν 0.3, ξ = 0.2 %, μ = 0.35), element side l = a/m
//! (a = 7.46 mm, b = 5.31 mm the Hertz semi-axes), the automatic potential area of
//! `railcorr.contact` (margin 1.3 on the ellipse's hexagon, + 2 l).
//!
//! Per size: the product times (FFT over the area, tables over the contact set), the steady
//! solvers from rest (Newton–GMRES on either product; the pseudo-time solver where asked), and a
//! start-up from rest over `crossings` × 2a with every transient solver (the step's
//! tangential part; the normal problem is the same for all and solved once per step).
//!
//! `cargo run --release --example bench_solvers [m=10,20,40] [tol=1e-6] [amp_um=0]
//! [crossings=2] [solvers=all]`
//! `solvers`: a comma list of `gs` (projected Gauss–Seidel), `cg-tables`, `cg-fft`,
//! `steady-old` (pseudo-time), `steady-tables`, `steady-fft` (Newton–GMRES), the stepper with
//! its normal problem: `stepper` (active sets), `kstep` (the stepper's Krylov mode), `auto` (the
//! mode [`Stepper::with_scheme`] chooses), or `all`. `RC_REPS` repeats the stepper runs,
//! interleaved (A/B on a loaded machine).
use railcorr::contact::{
    solve_steady_krylov, solve_steady_pseudo_time, solve_transient_krylov, ProductKind, Scheme,
    StepperMode,
};
use railcorr::{solve_normal, solve_transient, Kernel, NormalLoad, Rolling, Stepper};
use std::time::Instant;

const A: f64 = 7.46e-3;
const B: f64 = 5.31e-3;

/// CPU time of this thread, ms (`/proc/thread-self/schedstat`: ns on the CPU): on a loaded
/// machine the wall time counts the waits for a core too.
fn cpu_ms() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-6)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn maxdiff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ms: Vec<f64> = a
        .get(1)
        .map_or("10,20,40", String::as_str)
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let arg = |i: usize, d: f64| a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let tol = arg(2, 1e-6);
    let amp = arg(3, 0.0) * 1e-6;
    let crossings = arg(4, 2.0);
    let solvers: Vec<String> = a
        .get(5)
        .map_or("all", String::as_str)
        .split(',')
        .map(str::to_string)
        .collect();
    let want = |s: &str| solvers.iter().any(|x| x == s || x == "all");
    let scheme = Scheme::parse(&std::env::var("RC_SCHEME").unwrap_or("bdf3".into())).unwrap();
    let roll = Rolling {
        creep_x: 0.002,
        creep_y: 0.0,
        spin: 0.0,
        friction: 0.35,
    };
    println!("tol {tol:e}, amp {:.1} um, scheme {:?}", amp * 1e6, scheme);
    for &m in &ms {
        let l = A / m;
        let hl = (A * A + B * B / 3.0).sqrt() * 1.3 + 2.0 * l;
        let hw = B * 1.3 + 2.0 * l;
        let k = Kernel::new(l, hl, hw, 210e9, 0.3).unwrap();
        let mesh = k.mesh();
        let n = mesh.n();
        let h_at = |s: f64| -> Vec<f64> {
            (0..n)
                .map(|q| {
                    let (x, y) = (mesh.x[q], mesh.y[q]);
                    x * x + y * y / 0.6 + amp * (2.0 * std::f64::consts::PI * (x + s) / 0.04).sin()
                })
                .collect()
        };
        let h0 = h_at(0.0);
        let t = Instant::now();
        let nr = solve_normal(&k, &h0, NormalLoad::Force(100e3), None, 1e-10, 5000).unwrap();
        let t_normal = t.elapsed().as_secs_f64();
        let pz = nr.pressure.clone();
        let nc = pz.iter().filter(|&&v| v > 0.0).count();
        println!(
            "\na/{m}: l {:.4} mm, N {n}, contact {nc}, FFT grid {} x {}, set-up \
             {:.1} ms, normal (PK, cold, 1e-10) {:.2} ms in {} it",
            l * 1e3,
            k.fft().mi,
            k.fft().mj,
            k.setup_time() * 1e3,
            t_normal * 1e3,
            nr.iterations
        );
        // product times
        {
            let mut w = k.fft().work();
            let px: Vec<f64> = pz.iter().map(|v| 0.2 * v).collect();
            let py: Vec<f64> = pz.iter().map(|v| 0.1 * v).collect();
            let mut ts = Vec::new();
            for _ in 0..30 {
                let t = Instant::now();
                k.fft().tangential(&mut w, &px, &py);
                ts.push(t.elapsed().as_secs_f64() * 1e6);
            }
            let mut tn = Vec::new();
            for _ in 0..30 {
                let t = Instant::now();
                k.fft().normal(&mut w, &px);
                tn.push(t.elapsed().as_secs_f64() * 1e6);
            }
            println!(
                "  products: FFT tangential {:.1} us, FFT normal {:.1} us",
                median(&mut ts),
                median(&mut tn)
            );
        }
        // steady from rest
        let mut fx_ref = None;
        for (name, kind) in [
            ("steady-tables", Some(ProductKind::Tables)),
            ("steady-fft", Some(ProductKind::Fft)),
            ("steady-old", None),
        ] {
            if !want(name) {
                continue;
            }
            let mut times = Vec::new();
            let mut cpu = Vec::new();
            let mut res = None;
            for _ in 0..3 {
                let (t, c) = (Instant::now(), cpu_ms());
                let r = match kind {
                    Some(kd) => solve_steady_krylov(&k, &pz, &roll, None, scheme, tol, 5000, kd),
                    None => solve_steady_pseudo_time(&k, &pz, &roll, None, scheme, tol, 100000),
                };
                times.push(t.elapsed().as_secs_f64() * 1e3);
                cpu.push(cpu_ms() - c);
                res = Some(r);
                if times[0] > 2000.0 {
                    break;
                }
            }
            match res.unwrap() {
                Ok(r) => {
                    let d = fx_ref.get_or_insert((r.tx.clone(), r.ty.clone()));
                    let gmax = 0.35 * nr.max_pressure;
                    println!(
                        "  {name:14} {:9.3} ms (CPU {:9.3})  it {:5}  F_x {:9.1} N  res {:.1e}  \
                         |dt|/g {:.1e}",
                        median(&mut times),
                        median(&mut cpu),
                        r.iterations,
                        r.force_x,
                        r.residual,
                        maxdiff(&r.tx, &d.0).max(maxdiff(&r.ty, &d.1)) / gmax
                    );
                }
                Err(e) => println!("  {name:14} failed: {e}"),
            }
        }
        // start-up from rest: the tangential step of every solver on the same pressures
        let steps = (crossings * 2.0 * A / l).ceil() as usize;
        let hs: Vec<Vec<f64>> = (1..=steps).map(|s| h_at(s as f64 * l)).collect();
        let mut pzs = Vec::with_capacity(steps);
        let mut prev: Option<Vec<f64>> = None;
        for h in &hs {
            let r =
                solve_normal(&k, h, NormalLoad::Force(100e3), prev.as_deref(), tol, 5000).unwrap();
            prev = Some(r.pressure.clone());
            pzs.push(r.pressure);
        }
        let mut reference: Option<Vec<(Vec<f64>, Vec<f64>)>> = None;
        for (name, kind) in [
            ("cg-fft", Some(ProductKind::Fft)),
            ("cg-tables", Some(ProductKind::Tables)),
            ("gs", None),
        ] {
            if !want(name) {
                continue;
            }
            let mut levels: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
            let mut out = Vec::new();
            let (mut tsum, mut its) = (0.0, 0usize);
            let mut tw = Vec::new();
            let t_all = Instant::now();
            for pz in &pzs {
                let hist: Vec<(&[f64], &[f64])> =
                    levels.iter().map(|(x, y)| (&x[..], &y[..])).collect();
                let t = Instant::now();
                let r = match kind {
                    Some(kd) => {
                        solve_transient_krylov(&k, pz, &roll, &hist, None, scheme, tol, 5000, kd)
                    }
                    None => solve_transient(&k, pz, &roll, &hist, None, scheme, tol, 100000),
                }
                .unwrap();
                let dt = t.elapsed().as_secs_f64() * 1e3;
                tsum += dt;
                tw.push(dt);
                its += r.iterations;
                levels.insert(0, (r.tx.clone(), r.ty.clone()));
                levels.truncate(3);
                out.push((r.tx, r.ty));
                if t_all.elapsed().as_secs_f64() > 120.0 {
                    break;
                }
            }
            let done = out.len();
            let diff = reference.as_ref().map_or(0.0, |rf| {
                rf.iter()
                    .zip(&out)
                    .map(|(a, b)| maxdiff(&a.0, &b.0).max(maxdiff(&a.1, &b.1)))
                    .fold(0.0, f64::max)
                    / (0.35 * nr.max_pressure)
            });
            let warm = tw[done / 2..].to_vec();
            let mut warm = warm;
            println!(
                "  {name:10} start-up {done} steps: mean {:8.3} ms/step (warm half median {:8.3}), \
                 {:6.1} it/step, max |dt|/g vs first {:.1e}",
                tsum / done as f64,
                median(&mut warm),
                its as f64 / done as f64,
                diff
            );
            if reference.is_none() {
                reference = Some(out);
            }
        }
        // The stepper (normal problem included), each mode, interleaved `reps` times; the
        // tractions compared with the first mode run.
        let mut first: Option<Vec<(Vec<f64>, Vec<f64>)>> = None;
        let reps = std::env::var("RC_REPS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1);
        for rep in 0..reps {
            for (name, mode) in [
                ("stepper", Some(StepperMode::ActiveSet)),
                ("kstep", Some(StepperMode::Krylov)),
                ("auto", None),
            ] {
                if !want(name) {
                    continue;
                }
                let mut st = match mode {
                    Some(md) => Stepper::with_mode(&k, scheme, md),
                    None => Stepper::with_scheme(&k, scheme),
                };
                let t = Instant::now();
                let (mut tw, mut out, mut tc) = (Vec::new(), Vec::new(), Vec::new());
                let mut passes = Vec::new();
                for h in &hs {
                    let (p0, t0, c0) = (st.stats.tangential_passes, Instant::now(), cpu_ms());
                    let (_, tr) = st
                        .step(&k, h, NormalLoad::Force(100e3), &roll, tol, 5000, false)
                        .unwrap();
                    tw.push(t0.elapsed().as_secs_f64() * 1e3);
                    tc.push(cpu_ms() - c0);
                    passes.push(st.stats.tangential_passes - p0);
                    out.push((tr.tx, tr.ty));
                    if t.elapsed().as_secs_f64() > 120.0 {
                        break;
                    }
                }
                let done = out.len();
                let diff = first.as_ref().map_or(0.0, |rf| {
                    rf.iter()
                        .zip(&out)
                        .map(|(a, b)| maxdiff(&a.0, &b.0).max(maxdiff(&a.1, &b.1)))
                        .fold(0.0, f64::max)
                        / (0.35 * nr.max_pressure)
                });
                let mut warm = tw[done / 2..].to_vec();
                let mut warm_cpu = tc[done / 2..].to_vec();
                let wp = passes[done / 2..].iter().sum::<usize>() as f64 / (done - done / 2) as f64;
                println!(
                    "  {name:10} [{rep}] start-up {done} steps: mean {:8.3} ms/step (CPU {:8.3}), \
                     second half median {:8.3} ms (CPU {:8.3}; {:.1} passes/products), {:.1} per \
                     step overall, mode {:?}, max |dt|/g vs first {diff:.1e}",
                    tw.iter().sum::<f64>() / done as f64,
                    tc.iter().sum::<f64>() / done as f64,
                    median(&mut warm),
                    median(&mut warm_cpu),
                    wp,
                    st.stats.tangential_passes as f64 / done as f64,
                    st.mode()
                );
                if first.is_none() {
                    first = Some(out);
                }
            }
        }
    }
}
