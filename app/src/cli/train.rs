//! `craneplan train`: fit a policy network to training shards, with a progress bar, a
//! checkpoint after every epoch, and the model, a loss CSV and a loss plot at the end.

use super::Globals;
use super::output::write_atomic;
use anyhow::{Context, Result, bail};
use craneplan::learning::{
    Checkpoint, EpochStats, Optimizer, ShardSet, Split, TrainConfig, TrainMonitor, train,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Policy {
    /// Trajectory level: start, goal, obstacles → 40 via-point values.
    ViaPoint,
    /// State–action: state, goal, obstacles → 5 controls.
    Control,
}

impl Policy {
    fn name(self) -> &'static str {
        match self {
            Policy::ViaPoint => "via-point",
            Policy::Control => "control",
        }
    }
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum OptimizerArg {
    Adam,
    Sgd,
}

/// `--split`: what the 10 % validation set holds out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    /// What a new problem is new in: tree layouts for trees data, else trajectories.
    Auto,
    /// Random rows: a control net's steps of one trajectory land on both sides (the
    /// shipped nets' split; their validation loss is optimistic).
    Rows,
    /// Whole trajectories.
    Trajectories,
    /// Whole tree layouts (trees data).
    Layouts,
}

impl SplitArg {
    /// The split on these shards.
    pub fn resolve(self, shards: &ShardSet) -> Split {
        match self {
            SplitArg::Auto => shards.natural_split(),
            SplitArg::Rows => Split::Rows,
            SplitArg::Trajectories => Split::Trajectories,
            SplitArg::Layouts => Split::Layouts,
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Folder of shards: every *.safetensors file with F32 tensors `inputs` [n, in] and
    /// `targets` [n, out] (names starting with '.' or ending in .tmp are skipped).
    #[arg(long, value_name = "DIR")]
    pub(super) data: PathBuf,
    /// Which policy the network is for (stored in the model file).
    #[arg(long, value_enum)]
    pub(super) policy: Policy,
    /// Hidden layers.
    #[arg(long)]
    pub(super) layers: usize,
    /// Units per hidden layer.
    #[arg(long)]
    pub(super) width: usize,
    /// Epochs in all (a resumed run continues up to this count).
    #[arg(long)]
    pub(super) epochs: usize,
    /// Model file to write; the loss CSV, plot and checkpoint go next to it
    /// (NAME.loss.csv, NAME.loss.png, NAME.ckpt.safetensors).
    #[arg(long, value_name = "FILE")]
    pub(super) out: PathBuf,
    /// Seed of initialisation, split and shuffling.
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// Learning rate.
    #[arg(long, default_value_t = DEFAULT_LEARNING_RATE)]
    pub(super) lr: f64,
    #[arg(long, value_enum, default_value = "adam")]
    pub(super) optimizer: OptimizerArg,
    /// What the validation set holds out (10 % of it): whole trajectories or tree layouts,
    /// so that its loss is that of problems the net never saw, or random rows.
    #[arg(long, value_enum, default_value = "auto")]
    pub(super) split: SplitArg,
    /// Continue from the checkpoint next to --out if there is one (else start afresh).
    #[arg(long)]
    pub(super) resume: bool,
}

/// `--lr` when none is given.
pub const DEFAULT_LEARNING_RATE: f64 = 1e-3;

/// `model.safetensors` → `model.<suffix>`, in the same folder.
fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    out.with_file_name(format!("{stem}.{suffix}"))
}

/// Draws the bar and persists each epoch's checkpoint.
struct Progress {
    bar: ProgressBar,
    checkpoint: PathBuf,
}

impl TrainMonitor for Progress {
    fn batch_done(&mut self, done: u64, total: u64) {
        if self.bar.length() != Some(total) {
            self.bar.set_length(total);
        }
        self.bar.set_position(done);
    }

    fn epoch_done(&mut self, s: &EpochStats, checkpoint: &Checkpoint) -> Result<(), String> {
        write_atomic(&self.checkpoint, &checkpoint.to_bytes()).map_err(|e| format!("{e:#}"))?;
        self.bar.set_message(format!(
            "epoch {}/{}  train {:.3e}  val {:.3e}",
            s.epoch, s.epochs, s.train_loss, s.val_loss
        ));
        Ok(())
    }
}

/// What one training wrote, for the command's message.
pub(super) struct Trained {
    network: craneplan::learning::network::Network,
    samples: usize,
    shards: usize,
    resumed_after: usize,
    checkpoint: PathBuf,
    csv: PathBuf,
    png: PathBuf,
}

/// Train as `args` say and write the model, the loss CSV and plot (a checkpoint after
/// every epoch): `craneplan train` without its message, and every cell of
/// `craneplan sweep`.
pub(super) fn train_to_files(args: &TrainArgs) -> Result<Trained> {
    for (flag, v) in [("--epochs", args.epochs), ("--layers", args.layers), ("--width", args.width)] {
        if v == 0 {
            bail!("{flag} must be at least 1");
        }
    }
    if !(args.lr.is_finite() && args.lr > 0.0) {
        bail!("--lr {} must be a positive number", args.lr);
    }
    let out_dir = args.out.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !out_dir.is_dir() {
        bail!("--out {}: folder {} does not exist", args.out.display(), out_dir.display());
    }
    if args.out.is_dir() {
        bail!("--out {} is a folder, not a file", args.out.display());
    }
    let shards = ShardSet::read_dir(&args.data).context("--data")?;
    let split = args.split.resolve(&shards);
    let groups = shards.groups(split).map_err(|e| anyhow::anyhow!("--split {}: {e}", split.name()))?;
    let samples = shards.samples().context("--data")?;
    let samples = match &groups {
        Some(g) => samples.with_groups(g).context("--data")?,
        None => samples,
    };
    let checkpoint_path = sibling(&args.out, "ckpt.safetensors");
    let csv_path = sibling(&args.out, "loss.csv");
    let png_path = sibling(&args.out, "loss.png");

    let mut config = TrainConfig::new(args.policy.name(), args.layers, args.width, args.epochs);
    config.seed = args.seed;
    config.learning_rate = args.lr;
    config.split = split;
    // The region of the training data, recorded in the network file (plans outside it are flagged).
    config.domain = craneplan::learning::TrainingDomain::of_shards(&shards.files).context("--data")?;
    config.optimizer = match args.optimizer {
        OptimizerArg::Adam => Optimizer::Adam,
        OptimizerArg::Sgd => Optimizer::Sgd,
    };
    let resume = if args.resume && checkpoint_path.exists() {
        let bytes = std::fs::read(&checkpoint_path)
            .with_context(|| format!("reading checkpoint {}", checkpoint_path.display()))?;
        let c = Checkpoint::from_bytes(&bytes)
            .with_context(|| format!("checkpoint {}", checkpoint_path.display()))?;
        Some(c)
    } else {
        None
    };

    let resumed_after = resume.as_ref().map_or(0, Checkpoint::epoch);
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} batches, {per_sec}, ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("epoch {}/{}", resumed_after + 1, args.epochs));
    let mut progress = Progress { bar, checkpoint: checkpoint_path.clone() };
    let samples_len = samples.len();
    let trained = train(samples, &config, resume.as_ref(), &mut progress);
    progress.bar.finish_and_clear();
    let trained = trained.with_context(|| format!("training (checkpoint: {})", checkpoint_path.display()))?;

    let net = &trained.network;
    write_atomic(&args.out, &net.to_bytes())?;
    let mut csv = String::from("epoch,train_loss,val_loss\n");
    for s in &trained.history {
        csv.push_str(&format!("{},{},{}\n", s.epoch, s.train_loss, s.val_loss));
    }
    write_atomic(&csv_path, csv.as_bytes())?;
    let arch = net.architecture();
    let title = format!(
        "{} net {}×{}: {} train / {} validation samples",
        args.policy.name(),
        arch.layers,
        arch.width,
        net.training.train_samples,
        net.training.val_samples
    );
    crate::plots::loss::draw_png(&png_path, &trained.history, &title)?;
    Ok(Trained {
        network: trained.network,
        samples: samples_len,
        shards: shards.files.len(),
        resumed_after,
        checkpoint: checkpoint_path,
        csv: csv_path,
        png: png_path,
    })
}

pub fn train_command(ctx: &Globals, args: &TrainArgs) -> Result<ExitCode> {
    let Trained { network, samples, shards, resumed_after, checkpoint, csv, png } = train_to_files(args)?;
    let (net, checkpoint_path, csv_path, png_path) = (&network, checkpoint, csv, png);
    let arch = net.architecture();
    let t = &net.training;
    if ctx.json {
        super::print_json(&serde_json::json!({
            "model": args.out, "loss_csv": csv_path, "loss_png": png_path, "checkpoint": checkpoint_path,
            "policy": net.policy, "inputs": arch.inputs, "outputs": arch.outputs,
            "layers": arch.layers, "width": arch.width, "epochs": t.epochs, "seed": t.seed,
            "optimizer": t.optimizer, "learning_rate": t.learning_rate,
            "train_samples": t.train_samples, "val_samples": t.val_samples, "split": t.split,
            "train_loss": t.train_loss, "val_loss": t.val_loss, "train_seconds": t.train_seconds,
            "shards": shards, "resumed_after_epoch": resumed_after,
        }))
    } else {
        println!(
            "trained {} net {arch} on {} samples from {} shard{} ({} train / {} validation, split by {}), {} epochs in {:.1} s",
            net.policy,
            samples,
            shards,
            if shards == 1 { "" } else { "s" },
            t.train_samples,
            t.val_samples,
            t.split,
            t.epochs,
            t.train_seconds
        );
        if resumed_after > 0 {
            println!("resumed from {} after epoch {resumed_after}", checkpoint_path.display());
        }
        println!("final loss: train {:.4e}, validation {:.4e}", t.train_loss, t.val_loss);
        println!("wrote {}, {}, {}", args.out.display(), csv_path.display(), png_path.display());
        Ok(ExitCode::SUCCESS)
    }
}
