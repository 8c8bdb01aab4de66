//! Data generation: run the expert on every problem of this worker's missing shards (one
//! queue in problem order for all threads of the rayon pool), keep the successful runs as
//! training rows, and write each shard atomically as its last problem finishes; complete shards are skipped on a restart, so a killed job resumes where
//! it stopped and never trusts a half-written file.
//!
//! Work split: shard `i` belongs to worker `i mod N` of `--shard I/N`, so many machines
//! (a Slurm job array, a Kubernetes Indexed Job) can fill one directory together.

use crate::collision::CollisionChecker;
use crate::dynamics::join_state;
use crate::kinematics::hanging_configuration;
use crate::learning::dataset::{DatasetDir, DatasetError, DatasetSpec, Expert, Record, ShardData};
use crate::learning::features::{control_input, via_point_input, via_point_target};
use crate::model::Model;
use crate::planners::RunControl;
use crate::planners::validation::Validation;
use crate::planning::{NetworkChoice, PlanDetails, Planner, PlannerSettings, Problem, plan};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Which shards this worker generates: those with `index % count == worker`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShardAssignment {
    pub worker: usize,
    pub count: usize,
}

impl ShardAssignment {
    pub const ALL: ShardAssignment = ShardAssignment { worker: 0, count: 1 };

    /// Parse `I/N` (0 ≤ I < N).
    pub fn parse(s: &str) -> Result<Self, String> {
        let (i, n) = s.split_once('/').ok_or_else(|| format!("--shard must be I/N (e.g. 0/4), got {s:?}"))?;
        let (worker, count): (usize, usize) = (
            i.trim().parse().map_err(|_| format!("--shard {s:?}: I is not a number"))?,
            n.trim().parse().map_err(|_| format!("--shard {s:?}: N is not a number"))?,
        );
        if count == 0 || worker >= count {
            return Err(format!("--shard {s:?}: need 0 ≤ I < N"));
        }
        Ok(ShardAssignment { worker, count })
    }

    pub fn shards(&self, spec: &DatasetSpec) -> Vec<usize> {
        (0..spec.num_shards()).filter(|i| i % self.count == self.worker).collect()
    }
}

/// The planner that is a data set's expert.
pub fn expert_planner(expert: Expert) -> Planner {
    match expert {
        Expert::Vpsto => Planner::Vpsto,
        Expert::Ilqr => Planner::Ilqr,
    }
}

/// The settings of `spec`'s expert as recorded in every shard (`expert_settings`, JSON):
/// problem `k` runs them with VP-STO seeded by `spec.expert_seed(k)`
/// ([`PlannerSettings::for_problem`]).
fn describe(spec: &DatasetSpec) -> String {
    let s = PlannerSettings::for_dataset(spec);
    match spec.expert {
        Expert::Vpsto => serde_json::to_string(&s.vpsto),
        Expert::Ilqr => serde_json::to_string(&s.mpc),
    }
    .expect("settings serialise")
}

/// Does a validated expert trajectory count as a success (collision-free, within every
/// limit)?
pub fn expert_succeeded(v: &Validation) -> bool {
    const ROUNDING: f64 = 1e-6;
    v.collision_free
        && v.max_position_violation == 0.0
        && v.max_velocity_ratio <= 1.0 + ROUNDING
        && v.max_acceleration_ratio <= 1.0 + ROUNDING
}

/// Run the expert of `spec` on problem `k` (with [`PlannerSettings::for_problem`]).
pub fn run_problem(model: &Model, spec: &DatasetSpec, k: usize) -> Record {
    let Some(sampled) = spec.problem(model, k) else {
        return Record::Failed { reason: "no valid goal found".into() };
    };
    let obstacles = sampled.scenario.obstacle_parameters();
    let problem = match Problem::new(model, sampled.scenario, None, sampled.goal) {
        Ok(p) => p,
        Err(e) => return Record::Failed { reason: e.to_string() },
    };
    let planner = expert_planner(spec.expert);
    let settings = PlannerSettings::for_problem(spec, k);
    let outcome =
        match plan(model, planner, &problem, &settings, NetworkChoice::Shipped, &RunControl::default()) {
            Ok(o) => o,
            Err(e) => return Record::Failed { reason: e.to_string() },
        };
    let mut checker = CollisionChecker::new(model, &problem.scenario.scene());
    let v = outcome.validation(model, &problem, &mut checker);
    let (start, goal, t) = (&problem.start_qa, &problem.goal_qa, &outcome.trajectory);
    match outcome.details {
        PlanDetails::Vpsto { duration, .. } => {
            if !expert_succeeded(&v) {
                return Record::Failed { reason: format!("VP-STO: {v:?}") };
            }
            let via = outcome.via_points.as_deref().unwrap_or(&[]);
            let row = (via_point_input(start, goal, &obstacles), via_point_target(via));
            Record::Ok { rows: vec![row], goal: *goal, obstacles, duration, steps: t.len() }
        }
        PlanDetails::Ilqr { success, .. } => {
            if !success || !expert_succeeded(&v) {
                return Record::Failed { reason: format!("iLQR-MPC: {}; {v:?}", outcome.stop) };
            }
            let goal_q = hanging_configuration(model, goal);
            let us = t.u.as_deref().unwrap_or(&[]);
            let rows = us
                .iter()
                .enumerate()
                .map(|(i, u)| {
                    let x = join_state(&t.q[i], &t.qd[i]);
                    (control_input(&x, &goal_q, &obstacles), u.iter().map(|&v| v as f32).collect())
                })
                .collect();
            Record::Ok { rows, goal: *goal, obstacles, duration: t.duration(), steps: t.len() }
        }
        PlanDetails::ViaPointNet { .. }
        | PlanDetails::ControlNet { .. }
        | PlanDetails::VpstoHybrid { .. }
        | PlanDetails::OcHybrid { .. } => {
            unreachable!("a data set's expert is VP-STO or iLQR-MPC")
        }
    }
}

/// One shard's problems while they run: the records in problem order and how many are
/// still out.
struct OpenShard {
    index: usize,
    records: Vec<Option<Record>>,
    left: usize,
}

/// Run the problems of `shards` from one queue on all workers (the rayon pool's threads,
/// one when the `parallel` feature is off), in problem order, and hand each shard to
/// `complete` (with the reasons of its failed problems) on the worker that finished its last
/// problem. No worker idles at the end of a shard: it takes the next shard's problems while
/// the last ones of the previous shard run, so only the run's last problems leave cores
/// idle. At most one shard per worker is in flight, so a killed run loses at most that.
/// The first error of `complete` stops the workers and is returned.
fn run_shards(
    model: &Model,
    spec: &DatasetSpec,
    shards: &[usize],
    progress: &(dyn Fn() + Sync),
    complete: &(dyn Fn(usize, ShardData, Vec<String>) -> Result<(), DatasetError> + Sync),
) -> Result<(), DatasetError> {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let open: Vec<Mutex<OpenShard>> = shards
        .iter()
        .map(|&i| {
            let n = spec.shard_problems(i).len();
            Mutex::new(OpenShard { index: i, records: (0..n).map(|_| None).collect(), left: n })
        })
        .collect();
    // (slot in `open`, position in the shard, problem k), in problem order.
    let jobs: Vec<(usize, usize, usize)> = shards
        .iter()
        .enumerate()
        .flat_map(|(slot, &i)| spec.shard_problems(i).enumerate().map(move |(pos, k)| (slot, pos, k)))
        .collect();
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let error: Mutex<Option<DatasetError>> = Mutex::new(None);
    let worker = || {
        while !failed.load(Ordering::Relaxed) {
            let Some(&(slot, pos, k)) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
            let record = run_problem(model, spec, k);
            progress();
            let finished = {
                let mut s = open[slot].lock().unwrap();
                s.records[pos] = Some(record);
                s.left -= 1;
                (s.left == 0).then(|| (s.index, std::mem::take(&mut s.records)))
            };
            let Some((index, records)) = finished else { continue };
            let mut data = ShardData::new(spec.expert.policy(), spec.scenario);
            let mut reasons = Vec::new();
            for (k, r) in spec.shard_problems(index).zip(records) {
                let r = r.expect("every problem of a finished shard has its record");
                data.push(k, &r);
                if let Record::Failed { reason } = &r {
                    reasons.push(format!("{k}: {reason}"));
                }
            }
            if let Err(e) = complete(index, data, reasons) {
                failed.store(true, Ordering::Relaxed);
                error.lock().unwrap().get_or_insert(e);
            }
        }
    };
    #[cfg(feature = "parallel")]
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads() {
            s.spawn(|_| worker());
        }
    });
    #[cfg(not(feature = "parallel"))]
    worker();
    match error.into_inner().unwrap() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// What a [`generate`] run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GenerateReport {
    /// Shards of this worker that were already complete and skipped.
    pub skipped: usize,
    /// Shards generated by this run.
    pub generated: usize,
    /// Shards found with a final name that did not check out (regenerated), with reasons.
    pub replaced: Vec<String>,
    pub succeeded: usize,
    pub failed: usize,
    pub rows: usize,
    pub seconds: f64,
}

/// Events for a progress display.
#[derive(Clone, Copy, Debug)]
pub enum Progress {
    /// Total problems this run will attempt (after skipping complete shards) and how many
    /// of this worker's problems were already done.
    Start { todo: usize, already_done: usize },
    /// One more problem finished.
    Problem,
    /// Shard `index` written.
    Shard { index: usize },
}

/// Generate this worker's missing shards of `spec` into `dir` and rebuild the manifest.
pub fn generate(
    model: &Model,
    dir: &Path,
    spec: &DatasetSpec,
    assignment: ShardAssignment,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<GenerateReport, DatasetError> {
    let t0 = web_time::Instant::now();
    let ds = DatasetDir::new(dir);
    ds.prepare(spec)?;
    remove_stale_temporaries(&ds, spec, assignment);
    let mut report = GenerateReport::default();
    let mut todo = Vec::new();
    let mut done_problems = 0;
    for i in assignment.shards(spec) {
        match ds.read_shard(spec, i) {
            Ok(Some(_)) => {
                report.skipped += 1;
                done_problems += spec.shard_problems(i).len();
            }
            Ok(None) => todo.push(i),
            Err(e) => {
                report.replaced.push(e.to_string());
                todo.push(i);
            }
        }
    }
    let todo_problems = todo.iter().map(|&i| spec.shard_problems(i).len()).sum();
    progress(Progress::Start { todo: todo_problems, already_done: done_problems });
    let describe = describe(spec);
    let tick = || progress(Progress::Problem);
    let report = std::sync::Mutex::new(report);
    let write = |i: usize, data: ShardData, reasons: Vec<String>| {
        let failed: Vec<String> = data.failed.iter().map(|k| k.to_string()).collect();
        ds.write_shard(
            spec,
            i,
            &data,
            &[
                ("expert_settings", describe.clone()),
                ("failed_problems", failed.join(",")),
                ("failure_reasons", reasons.join("\n")),
            ],
        )?;
        let mut r = report.lock().unwrap();
        r.generated += 1;
        r.succeeded += data.problem.len();
        r.failed += data.failed.len();
        r.rows += data.rows();
        drop(r);
        progress(Progress::Shard { index: i });
        Ok(())
    };
    run_shards(model, spec, &todo, &tick, &write)?;
    let mut report = report.into_inner().unwrap();
    write_settled_manifest(&ds)?;
    report.seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// Temporary files of this worker's shards left by a killed run (never of other
/// workers' shards, which may be in flight).
fn remove_stale_temporaries(ds: &DatasetDir, spec: &DatasetSpec, assignment: ShardAssignment) {
    let mine: Vec<String> = assignment
        .shards(spec)
        .iter()
        .map(|&i| format!(".{}.tmp-", crate::learning::dataset::shard_file_name(i)))
        .collect();
    if let Ok(entries) = std::fs::read_dir(&ds.dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if mine.iter().any(|m| name.starts_with(m.as_str())) {
                std::fs::remove_file(e.path()).ok();
            }
        }
    }
}

/// Summary of a data-set directory, rebuilt from the shard headers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Manifest {
    pub format: &'static str,
    pub spec: DatasetSpec,
    pub complete: bool,
    pub shards_total: usize,
    pub shards_present: usize,
    pub missing_shards: Vec<usize>,
    pub succeeded: usize,
    pub failed: usize,
    pub rows: usize,
    /// Problems whose expert run failed (left out of the rows).
    pub failed_problems: Vec<usize>,
    pub code_versions: Vec<String>,
    pub expert_settings: Vec<String>,
}

/// Read only the header of a safetensors file and return our metadata
/// ([`crate::learning::dataset::METADATA_KEY`]).
pub fn read_safetensors_metadata(path: &Path) -> Result<BTreeMap<String, String>, DatasetError> {
    use std::io::Read;
    let invalid = |detail: String| DatasetError::Invalid { path: path.to_path_buf(), detail };
    let mut f =
        std::fs::File::open(path).map_err(|source| DatasetError::Io { path: path.to_path_buf(), source })?;
    let mut len = [0u8; 8];
    f.read_exact(&mut len).map_err(|e| invalid(format!("no safetensors header: {e}")))?;
    let n = u64::from_le_bytes(len);
    if n > 100_000_000 {
        return Err(invalid(format!("header length {n} is implausible")));
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact(&mut header).map_err(|e| invalid(format!("truncated header: {e}")))?;
    #[derive(serde::Deserialize)]
    struct Header {
        #[serde(rename = "__metadata__")]
        metadata: Option<std::collections::HashMap<String, String>>,
    }
    let h: Header = serde_json::from_slice(&header).map_err(|e| invalid(format!("header: {e}")))?;
    crate::learning::dataset::unpack_metadata(h.metadata.as_ref()).map_err(invalid)
}

/// Rebuild `manifest.json` of a data-set directory from its spec and shard headers.
pub fn write_manifest(ds: &DatasetDir) -> Result<Manifest, DatasetError> {
    let m = build_manifest(ds)?;
    let text = serde_json::to_string_pretty(&m).expect("manifest serialises");
    let path = ds.manifest_path();
    crate::io::write_atomic(&path, text.as_bytes()).map_err(|source| DatasetError::Io { path, source })?;
    Ok(m)
}

/// [`write_manifest`], then look at the shards again and rewrite it until the look agrees
/// with what was written. Workers of one job that finish together race: worker A lists the
/// shards, worker B writes its last shard and a complete manifest, and A's rename, coming
/// later, would leave A's incomplete one. With the second look, the worker whose manifest
/// rename is the last one saw every shard: any shard written after its look would be
/// followed by that shard's writer's own (later) manifest rename. The set of shards only
/// grows, so this ends after at most one more pass per shard.
fn write_settled_manifest(ds: &DatasetDir) -> Result<Manifest, DatasetError> {
    let mut written = write_manifest(ds)?;
    for _ in 0..=written.shards_total {
        if build_manifest(ds)? == written {
            break;
        }
        written = write_manifest(ds)?;
    }
    Ok(written)
}

/// The manifest of a data-set directory, from its spec and shard headers.
pub fn build_manifest(ds: &DatasetDir) -> Result<Manifest, DatasetError> {
    let spec = ds.spec()?;
    let mut m = Manifest {
        format: crate::learning::dataset::DATASET_FORMAT,
        spec: spec.clone(),
        complete: false,
        shards_total: spec.num_shards(),
        shards_present: 0,
        missing_shards: Vec::new(),
        succeeded: 0,
        failed: 0,
        rows: 0,
        failed_problems: Vec::new(),
        code_versions: Vec::new(),
        expert_settings: Vec::new(),
    };
    let count = |meta: &BTreeMap<String, String>, key: &str| {
        meta.get(key).and_then(|v| v.parse::<usize>().ok()).unwrap_or(0)
    };
    for i in 0..spec.num_shards() {
        let path = ds.shard_path(i);
        if !path.exists() {
            m.missing_shards.push(i);
            continue;
        }
        let meta = read_safetensors_metadata(&path)?;
        m.shards_present += 1;
        m.succeeded += count(&meta, "succeeded");
        m.failed += count(&meta, "failed");
        m.rows += count(&meta, "rows");
        if let Some(f) = meta.get("failed_problems") {
            m.failed_problems.extend(f.split(',').filter_map(|v| v.parse::<usize>().ok()));
        }
        for (key, list) in
            [("code_version", &mut m.code_versions), ("expert_settings", &mut m.expert_settings)]
        {
            if let Some(v) = meta.get(key)
                && !list.contains(v)
            {
                list.push(v.clone());
            }
        }
    }
    m.complete = m.missing_shards.is_empty();
    Ok(m)
}
