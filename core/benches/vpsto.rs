//! Reference-mirror benchmark (docs/PERFORMANCE.md): VP-STO on a 5-DoF point robot,
//! q0 = 0 → qT = 1, velocity limits [1, 1, 1, 0.8, 0.8], acceleration limits [4, 4, 4, 6, 6],
//! an axis-aligned box centred at 0.5 with half-extent 0.25 in every joint, cost
//! T + 1000·(points in the box)/K + 1000·(limit violations)/(D·K), λ = 50, 8 free
//! via-points, K = 100, 1000 generations, seeds 1–5; single-threaded.
//!
//! `cargo bench -p craneplan --bench vpsto` prints a table (CPU time per plan, final T).
//! With `crane` as an argument it also plans crane motions for sampled goals per scenario.

use craneplan::planners::vpsto::cmaes::CmaesOptions;
use craneplan::planners::vpsto::{Rollouts, mirror, optimize};
use std::time::Instant;

/// Returns (final T, cost, CPU seconds, generations, stop key).
fn mirror(seed: u64, iterations: usize, hist: Option<f64>) -> (f64, f64, f64, usize, &'static str) {
    let space = mirror::counting_space();
    let opts = CmaesOptions {
        popsize: Some(50),
        sigma0: std::env::var("MIRROR_SIGMA").ok().and_then(|v| v.parse().ok()).unwrap_or(0.5),
        max_iterations: iterations,
        tol_fun: 1e-6,
        tol_x: 1e-11,
        tol_fun_hist: hist,
        active: true,
        seed,
    };
    let t0 = cpu_time();
    let cost = |ro: &Rollouts, out: &mut [f64]| mirror::cost_batch(&space, ro, out);
    let r = optimize(&space, &vec![0.0; space.dim()], opts, false, cost);
    let cpu = cpu_time() - t0;
    let ro = space.rollout(&r.x);
    let t = ro.duration(0, &space.v_max, &space.a_max);
    (t, r.cost, cpu, r.iterations, r.stop.kind.key())
}

/// CPU time of this thread, s: the scheduler's run time in /proc (nanoseconds), else the
/// process's user + system ticks (10 ms), else wall time.
fn cpu_time() -> f64 {
    if let Ok(s) = std::fs::read_to_string("/proc/thread-self/schedstat")
        && let Some(ns) = s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok())
    {
        return ns * 1e-9;
    }
    if let Ok(s) = std::fs::read_to_string("/proc/self/stat") {
        let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
        if f.len() > 13 {
            let ticks: f64 = f[11].parse::<f64>().unwrap_or(0.0) + f[12].parse::<f64>().unwrap_or(0.0);
            return ticks / 100.0;
        }
    }
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

/// CPU time of this process, s: the scheduler's run time of each of its threads in /proc
/// (nanoseconds; the rayon workers included), else [`cpu_time`]. Less sensitive than the
/// wall time to other jobs on a shared machine.
fn process_cpu_time() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return cpu_time();
    };
    let mut ns = 0.0;
    for task in dir.flatten() {
        if let Ok(s) = std::fs::read_to_string(task.path().join("schedstat"))
            && let Some(v) = s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok())
        {
            ns += v;
        }
    }
    ns * 1e-9
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    println!("reference mirror: 5-DoF point robot, box obstacle, λ = 50, K = 100, 1000 generations");
    println!(
        "{:>4} {:>9} {:>9} {:>10} {:>10} {:>6} {:>14}",
        "seed", "T [s]", "cost", "CPU [ms]", "wall [ms]", "gens", "stop"
    );
    let mut ts = Vec::new();
    let mut cpus = Vec::new();
    let hist = if args.iter().any(|a| a == "full") { None } else { Some(1e-6) };
    println!("stop rules: iteration cap 1000, tolfun 1e-6, tolfunhist {hist:?} (`full` turns it off)");
    for seed in 1..=5 {
        let w = Instant::now();
        let (t, c, cpu, gens, stop) = mirror(seed, 1000, hist);
        let wall = w.elapsed().as_secs_f64();
        println!("{seed:>4} {t:>9.6} {c:>9.6} {:>10.1} {:>10.1} {gens:>6} {stop:>14}", cpu * 1e3, wall * 1e3);
        ts.push(t);
        cpus.push(cpu);
    }
    ts.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    println!("median T {:.6} s, median CPU per plan (single thread) {:.1} ms", ts[2], cpus[2] * 1e3);
    if args.iter().any(|a| a == "profile") {
        println!("convergence profile: final T after a cap of G generations (no early stop)");
        for gens in [100, 200, 300, 400, 500, 600, 800] {
            let t: Vec<String> = (1..=5).map(|seed| format!("{:.4}", mirror(seed, gens, None).0)).collect();
            println!("G {gens:>4}: {}", t.join(" "));
        }
    }
    if args.iter().any(|a| a == "crane") {
        crane();
    }
}

fn crane() {
    use craneplan::Model;
    use craneplan::collision::CollisionChecker;
    use craneplan::planners::goals::GoalSampler;
    use craneplan::planners::vpsto::{VpstoSettings, plan};
    use craneplan::scene::Scenario;
    let n: usize = std::env::var("VPSTO_GOALS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let model = Model::default_crane();
    // VPSTO_SCENARIOS=trees (comma-separated) plans only those scenarios (profiling).
    let only = std::env::var("VPSTO_SCENARIOS").ok();
    for name in ["none", "wall", "trees"] {
        if only.as_deref().is_some_and(|o| !o.split(',').any(|s| s == name)) {
            continue;
        }
        let scenario = Scenario::builtin(name).expect("builtin scenario");
        let scene = scenario.scene();
        let checker = CollisionChecker::new(&model, &scene);
        let mut goals = GoalSampler::new(&model, &scene, 42);
        let start = scenario.start_qa_or_default(&model);
        let mut times = Vec::new();
        let mut cpus = Vec::new();
        let mut free = 0;
        let mut durs = Vec::new();
        for i in 0..n {
            let goal = goals.sample().expect("goal");
            let mut s = VpstoSettings { seed: i as u64 + 1, ..VpstoSettings::default() };
            if let Some(v) = std::env::var("VPSTO_SIGMA").ok().and_then(|v| v.parse().ok()) {
                s.sigma0 = v;
            }
            if let Some(v) = std::env::var("VPSTO_ITERS").ok().and_then(|v| v.parse().ok()) {
                s.max_iterations = v;
            }
            // VPSTO_SERIAL=1: one thread (the CPU time then measures the work alone, for A/B
            // comparisons on a loaded machine).
            if std::env::var("VPSTO_SERIAL").is_ok_and(|v| v == "1") {
                s.parallel = false;
            }
            let c0 = process_cpu_time();
            let r = plan(&model, &checker, &start, &goal, &s);
            cpus.push(process_cpu_time() - c0);
            times.push(r.compute_time_s);
            durs.push(r.duration);
            if r.validation.collision_free {
                free += 1;
            }
            eprintln!(
                "{name} goal {i}: T {:.2} s, {:.3} s, {} gens, {}, collision-free {}, min clearance {:.3}",
                r.duration,
                r.compute_time_s,
                r.iterations,
                r.stop.kind.key(),
                r.validation.collision_free,
                r.validation.min_clearance
            );
        }
        times.sort_by(f64::total_cmp);
        durs.sort_by(f64::total_cmp);
        cpus.sort_by(f64::total_cmp);
        println!(
            "crane {name}: {n} goals, median compute {:.3} s (max {:.3}), median T {:.2} s, collision-free {free}/{n}, \
             median CPU (all threads) {:.3} s, total CPU {:.2} s",
            times[n / 2],
            times[n - 1],
            durs[n / 2],
            cpus[n / 2],
            cpus.iter().sum::<f64>()
        );
    }
}
