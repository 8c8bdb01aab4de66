//! What training takes and reports: the optimiser, [`TrainConfig`] (thesis settings by
//! default), per-epoch losses and the errors.

use crate::learning::network::NetworkError;
use crate::learning::samples::Split;

/// Optimiser: Adam (β₁ 0.9, β₂ 0.999, ε 1e-8, as PyTorch) or plain SGD.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Optimizer {
    Adam,
    Sgd,
}

impl Optimizer {
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Adam => "adam",
            Optimizer::Sgd => "sgd",
        }
    }
}

impl std::str::FromStr for Optimizer {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "adam" => Ok(Optimizer::Adam),
            "sgd" => Ok(Optimizer::Sgd),
            _ => Err(format!("unknown optimizer '{s}' (adam or sgd)")),
        }
    }
}

/// What to train and how. [`TrainConfig::new`] gives the thesis settings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Stored in the network file (`via-point`, `control`).
    pub policy: String,
    /// Hidden layers.
    pub layers: usize,
    /// Units per hidden layer.
    pub width: usize,
    /// Epochs in all; a resumed run continues up to this count.
    pub epochs: usize,
    pub seed: u64,
    pub optimizer: Optimizer,
    pub learning_rate: f64,
    pub batch_size: usize,
    /// Share of samples held out for validation (of the rows, or of the groups).
    pub validation_fraction: f64,
    /// What the validation split holds out: rows, or whole groups of the samples
    /// ([`Samples::with_groups`](crate::learning::Samples::with_groups): trajectories, tree layouts).
    pub split: Split,
    /// Recorded in the network file: the region of the training data (`None`: unknown).
    pub domain: Option<crate::learning::domain::TrainingDomain>,
}

impl TrainConfig {
    /// Adam, learning rate 1e-3, batch 100, 10 % validation (of the rows), seed 0.
    pub fn new(policy: impl Into<String>, layers: usize, width: usize, epochs: usize) -> Self {
        TrainConfig {
            policy: policy.into(),
            layers,
            width,
            epochs,
            seed: 0,
            optimizer: Optimizer::Adam,
            learning_rate: 1e-3,
            batch_size: 100,
            validation_fraction: 0.1,
            split: Split::Rows,
            domain: None,
        }
    }
}

/// Losses of one epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochStats {
    /// 1-based.
    pub epoch: usize,
    /// Epochs in the whole run.
    pub epochs: usize,
    /// Mean over the epoch's batches (weighted by batch size) of the MSE of the
    /// standardised targets, each measured before that batch's update.
    pub train_loss: f64,
    /// MSE of the standardised targets on the validation split after the epoch.
    pub val_loss: f64,
    /// Wall-clock time of the epoch, s.
    pub seconds: f64,
}

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("{0}")]
    BadConfig(String),
    #[error("cannot resume: {0}")]
    CheckpointMismatch(String),
    #[error("training diverged in epoch {epoch}: the loss is {loss} (try a smaller --lr)")]
    Diverged { epoch: usize, loss: f64 },
    #[error("stopped after epoch {epoch}: {reason}")]
    Stopped { epoch: usize, reason: String },
    #[error("candle: {0}")]
    Candle(candle_core::Error),
    #[error(transparent)]
    Network(#[from] NetworkError),
}

impl From<candle_core::Error> for TrainError {
    fn from(e: candle_core::Error) -> Self {
        TrainError::Candle(e)
    }
}
