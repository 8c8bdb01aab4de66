//! A trained network as the planners use it: the MLP, the standardisation of its inputs
//! and outputs, and what it was trained for and how — all in one `safetensors` file.
//!
//! File layout (format `craneplan-mlp`, version 1):
//!
//! | tensor | dtype | shape |
//! |---|---|---|
//! | `layers.{i}.weight`, i = 0..=L | F32 | `[out, in]` (`in` = inputs for i = 0, else width; `out` = outputs for i = L, else width) |
//! | `layers.{i}.bias` | F32 | `[out]` |
//! | `norm.input_mean`, `norm.input_std` | F32 | `[inputs]` |
//! | `norm.output_mean`, `norm.output_std` | F32 | `[outputs]` |
//!
//! `__metadata__` (all strings): `format`, `format_version`, `policy`, `inputs`, `outputs`,
//! `layers`, `width`, `activation` (`relu`), and the training record `epochs`, `seed`,
//! `optimizer`, `learning_rate`, `batch_size`, `train_samples`, `val_samples`,
//! `train_loss`, `val_loss` (MSE of standardised targets), `train_seconds`, and optionally
//! `domain`: the region of problems it was trained on ([`TrainingDomain`], JSON); a file
//! without it has no recorded domain.

use super::domain::{DOMAIN_METADATA_KEY, TrainingDomain};
use super::mlp::{Architecture, Dense, Mlp, Workspace};
use super::normalize::{Standardizer, StandardizerError};
use super::tensor_file::{self, TensorEntry};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Value of the `format` metadata entry.
pub const FORMAT: &str = "craneplan-mlp";
/// Value of the `format_version` metadata entry this code writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// How a network was trained (the numbers users see in manifests and reports).
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingInfo {
    /// Epochs trained in all (across resumed runs).
    pub epochs: usize,
    pub seed: u64,
    /// `adam` or `sgd`.
    pub optimizer: String,
    pub learning_rate: f64,
    pub batch_size: usize,
    pub train_samples: usize,
    pub val_samples: usize,
    /// Mean squared error of the standardised targets over the last epoch's batches.
    pub train_loss: f64,
    /// Mean squared error of the standardised targets on the validation split after the
    /// last epoch.
    pub val_loss: f64,
    /// Wall-clock training time, s (summed over resumed runs). The only value that differs
    /// between two runs with the same seed.
    pub train_seconds: f64,
    /// What the validation split held out: `rows`, `trajectories` or `layouts`
    /// ([`Split`](super::samples::Split)). Files written before it existed read as `rows`.
    pub split: String,
}

/// An MLP with its standardisation and description, ready for inference.
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    /// Which policy the network implements (`via-point`, `control`, …); checked by the
    /// policy that loads it.
    pub policy: String,
    pub training: TrainingInfo,
    /// The region of problems the network was trained on; `None`: unknown (not recorded).
    pub domain: Option<TrainingDomain>,
    mlp: Mlp,
    input_norm: Standardizer,
    output_norm: Standardizer,
}

/// Why a network file cannot be used; each names exactly what does not fit.
#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    #[error("cannot read {path}: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("file truncated: {0}")]
    Truncated(String),
    #[error("not a safetensors file: {0}")]
    NotSafetensors(String),
    #[error("not a craneplan network file (format is '{0}', expected '{FORMAT}')")]
    WrongFormat(String),
    #[error("network file format version {0} is not supported (this build reads {FORMAT_VERSION})")]
    UnsupportedVersion(String),
    #[error("missing metadata '{0}'")]
    MissingMetadata(&'static str),
    #[error("metadata '{key}' = '{value}' is not {expected}")]
    BadMetadata { key: &'static str, value: String, expected: &'static str },
    #[error("architecture {0}")]
    BadArchitecture(String),
    #[error("missing tensor {0}")]
    MissingTensor(String),
    #[error("unexpected tensor {name} (architecture {arch} has no such tensor)")]
    UnexpectedTensor { name: String, arch: Architecture },
    #[error("tensor {name} has dtype {dtype}, expected {expected}")]
    WrongDtype { name: String, dtype: String, expected: &'static str },
    #[error("{what} has shape {found:?}, architecture says {expected:?}")]
    WrongShape { what: String, found: Vec<usize>, expected: Vec<usize> },
    #[error("{name} holds {value} at index {index}: NaN or infinite {kind}")]
    NonFinite { name: String, index: usize, value: f32, kind: &'static str },
    #[error("{0}")]
    WrongUse(String),
    #[error("{name}: {cause}")]
    BadNormalization { name: &'static str, cause: StandardizerError },
}

/// Human name of a tensor for messages: `layers.2.weight` → `layer 2 weight`.
fn describe(name: &str) -> String {
    match name.strip_prefix("layers.").and_then(|r| r.split_once('.')) {
        Some((i, part)) => format!("layer {i} {part}"),
        None => name.to_string(),
    }
}

impl Network {
    /// Assemble a network from its parts; checks that every shape agrees with `arch` and
    /// every value is finite. `weights` and `biases` are row-major, input side first.
    pub fn from_parts(
        arch: Architecture,
        weights: Vec<Vec<f32>>,
        biases: Vec<Vec<f32>>,
        input_norm: Standardizer,
        output_norm: Standardizer,
        policy: String,
        training: TrainingInfo,
    ) -> Result<Self, NetworkError> {
        arch.check().map_err(NetworkError::BadArchitecture)?;
        let shapes = arch.weight_shapes();
        if weights.len() != shapes.len() || biases.len() != shapes.len() {
            return Err(NetworkError::BadArchitecture(format!(
                "{arch} has {} layers of weights, got {} weights and {} biases",
                shapes.len(),
                weights.len(),
                biases.len()
            )));
        }
        let mut dense = Vec::with_capacity(shapes.len());
        for (i, ((w, b), [o, n])) in weights.into_iter().zip(biases).zip(shapes).enumerate() {
            if w.len() != o * n {
                return Err(NetworkError::WrongShape {
                    what: format!("layer {i} weight"),
                    found: vec![w.len()],
                    expected: vec![o, n],
                });
            }
            if b.len() != o {
                return Err(NetworkError::WrongShape {
                    what: format!("layer {i} bias"),
                    found: vec![b.len()],
                    expected: vec![o],
                });
            }
            check_finite(&format!("layers.{i}.weight"), &w, "weight")?;
            check_finite(&format!("layers.{i}.bias"), &b, "weight")?;
            dense.push(Dense { weight: w, bias: b, inputs: n, outputs: o });
        }
        for (what, norm, expected) in
            [("input", &input_norm, arch.inputs), ("output", &output_norm, arch.outputs)]
        {
            if norm.len() != expected {
                return Err(NetworkError::WrongShape {
                    what: format!("{what} normalisation"),
                    found: vec![norm.len()],
                    expected: vec![expected],
                });
            }
        }
        Ok(Network {
            policy,
            training,
            domain: None,
            mlp: Mlp::from_dense(arch, dense),
            input_norm,
            output_norm,
        })
    }

    /// The network with its training domain set to `domain`.
    pub fn with_domain(mut self, domain: Option<TrainingDomain>) -> Self {
        self.domain = domain;
        self
    }

    pub fn architecture(&self) -> &Architecture {
        self.mlp.architecture()
    }

    /// Input values per sample.
    pub fn inputs(&self) -> usize {
        self.mlp.architecture().inputs
    }

    /// Output values per sample.
    pub fn outputs(&self) -> usize {
        self.mlp.architecture().outputs
    }

    /// The layers, acting on standardised values.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    pub fn input_norm(&self) -> &Standardizer {
        &self.input_norm
    }

    pub fn output_norm(&self) -> &Standardizer {
        &self.output_norm
    }

    /// Check that this network is for `policy` with `inputs` → `outputs` values, as the
    /// caller (a policy) needs; the error says what differs.
    pub fn expect(&self, policy: &str, inputs: usize, outputs: usize) -> Result<(), NetworkError> {
        if self.policy != policy {
            return Err(NetworkError::WrongUse(format!(
                "this is a '{}' network, not a '{policy}' one",
                self.policy
            )));
        }
        if (self.inputs(), self.outputs()) != (inputs, outputs) {
            return Err(NetworkError::WrongUse(format!(
                "the network maps {} inputs to {} outputs; this {policy} policy needs {inputs} → {outputs}",
                self.inputs(),
                self.outputs()
            )));
        }
        Ok(())
    }

    /// A workspace sized for this network.
    pub fn workspace(&self) -> Workspace {
        Workspace::new(self.architecture())
    }

    /// Predict one sample in the data's own units: standardise `input`, run the MLP,
    /// un-standardise into `output`. Allocates nothing.
    ///
    /// # Panics
    /// If `input.len() != inputs()` or `output.len() != outputs()`.
    #[inline]
    pub fn predict(&self, input: &[f32], output: &mut [f32], ws: &mut Workspace) {
        assert_eq!(input.len(), self.inputs(), "network input length");
        self.input_norm.standardize(input, self.mlp.input_buffer(ws));
        self.mlp.forward_from_workspace(output, ws);
        for ((o, &m), &s) in output.iter_mut().zip(self.output_norm.mean()).zip(self.output_norm.std()) {
            *o = *o * s + m;
        }
    }

    /// [`Network::predict`] for `f64` values (the planners' type); computes in `f32`.
    pub fn predict_f64(&self, input: &[f64], output: &mut [f64], ws: &mut Workspace) {
        assert_eq!(input.len(), self.inputs(), "network input length");
        assert_eq!(output.len(), self.outputs(), "network output length");
        let buf = self.mlp.input_buffer(ws);
        for (((b, &x), &m), &s) in
            buf.iter_mut().zip(input).zip(self.input_norm.mean()).zip(self.input_norm.std())
        {
            *b = (x as f32 - m) / s;
        }
        let mut out = [0.0f32; 64];
        let mut heap;
        let y: &mut [f32] = if self.outputs() <= out.len() {
            &mut out[..self.outputs()]
        } else {
            heap = vec![0.0f32; self.outputs()];
            &mut heap
        };
        self.mlp.forward_from_workspace(y, ws);
        for (((o, &z), &m), &s) in
            output.iter_mut().zip(y.iter()).zip(self.output_norm.mean()).zip(self.output_norm.std())
        {
            *o = f64::from(z * s + m);
        }
    }

    /// Predict many samples: `inputs` row-major `[n, inputs()]`, `outputs` `[n, outputs()]`.
    /// Samples go through the layers in blocks (weights stay in cache); each result
    /// equals [`Network::predict`] on that sample bit for bit.
    ///
    /// # Panics
    /// If the slice lengths are not whole rows of the same count.
    pub fn predict_batch(&self, inputs: &[f32], outputs: &mut [f32], ws: &mut Workspace) {
        const BLOCK: usize = 16;
        let (ni, no) = (self.inputs(), self.outputs());
        assert!(inputs.len().is_multiple_of(ni) && outputs.len().is_multiple_of(no), "whole rows");
        assert_eq!(inputs.len() / ni, outputs.len() / no, "as many output rows as input rows");
        for (x, y) in inputs.chunks(BLOCK * ni).zip(outputs.chunks_mut(BLOCK * no)) {
            let rows = x.len() / ni;
            let buf = self.mlp.block_input(ws, rows);
            for (b, xr) in buf.chunks_exact_mut(ni).zip(x.chunks_exact(ni)) {
                self.input_norm.standardize(xr, b);
            }
            self.mlp.forward_block(y, rows, ws);
            for yr in y.chunks_exact_mut(no) {
                for ((o, &m), &s) in yr.iter_mut().zip(self.output_norm.mean()).zip(self.output_norm.std()) {
                    *o = *o * s + m;
                }
            }
        }
    }

    /// Tensors and metadata of the file format (shared with training checkpoints).
    pub(crate) fn file_parts(&self) -> (Vec<TensorEntry>, BTreeMap<String, String>) {
        let arch = self.architecture();
        let mut t = Vec::new();
        for (i, d) in self.mlp.dense().iter().enumerate() {
            t.push(TensorEntry::f32(format!("layers.{i}.weight"), &[d.outputs, d.inputs], &d.weight));
            t.push(TensorEntry::f32(format!("layers.{i}.bias"), &[d.outputs], &d.bias));
        }
        t.push(TensorEntry::f32("norm.input_mean", &[arch.inputs], self.input_norm.mean()));
        t.push(TensorEntry::f32("norm.input_std", &[arch.inputs], self.input_norm.std()));
        t.push(TensorEntry::f32("norm.output_mean", &[arch.outputs], self.output_norm.mean()));
        t.push(TensorEntry::f32("norm.output_std", &[arch.outputs], self.output_norm.std()));
        let tr = &self.training;
        let mut m: BTreeMap<String, String> = [
            ("format", FORMAT.to_string()),
            ("format_version", FORMAT_VERSION.to_string()),
            ("policy", self.policy.clone()),
            ("inputs", arch.inputs.to_string()),
            ("outputs", arch.outputs.to_string()),
            ("layers", arch.layers.to_string()),
            ("width", arch.width.to_string()),
            ("activation", "relu".to_string()),
            ("epochs", tr.epochs.to_string()),
            ("seed", tr.seed.to_string()),
            ("optimizer", tr.optimizer.clone()),
            ("learning_rate", tr.learning_rate.to_string()),
            ("batch_size", tr.batch_size.to_string()),
            ("train_samples", tr.train_samples.to_string()),
            ("val_samples", tr.val_samples.to_string()),
            ("train_loss", tr.train_loss.to_string()),
            ("val_loss", tr.val_loss.to_string()),
            ("train_seconds", tr.train_seconds.to_string()),
            ("split", tr.split.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        if let Some(d) = &self.domain {
            m.insert(DOMAIN_METADATA_KEY.to_string(), d.to_json());
        }
        (t, m)
    }

    /// The network as `safetensors` bytes; the same network gives the same bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let (t, m) = self.file_parts();
        tensor_file::write(&t, &m)
    }

    /// Read and check a network file.
    pub fn load(path: &Path) -> Result<Self, NetworkError> {
        let bytes =
            std::fs::read(path).map_err(|cause| NetworkError::Io { path: path.to_path_buf(), cause })?;
        Self::from_bytes(&bytes)
    }

    /// Parse and check network file bytes: format, metadata, every tensor's presence,
    /// dtype and shape against the stated architecture, no extra tensors, finite values,
    /// positive standard deviations.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, NetworkError> {
        let file = SafetensorsFile::parse(bytes)?;
        Self::from_file(&file, &|_| false)
    }

    /// [`Network::from_bytes`] on an already parsed file; tensors for which `extra` is
    /// true are left to the caller (checkpoints keep optimiser state beside the network).
    pub(crate) fn from_file(
        file: &SafetensorsFile,
        extra: &dyn Fn(&str) -> bool,
    ) -> Result<Self, NetworkError> {
        let format = file.meta_str("format")?;
        if format != FORMAT {
            return Err(NetworkError::WrongFormat(format.to_string()));
        }
        let version = file.meta_str("format_version")?;
        if version != FORMAT_VERSION.to_string() {
            return Err(NetworkError::UnsupportedVersion(version.to_string()));
        }
        let arch = Architecture {
            inputs: file.meta_parse("inputs", "a whole number")?,
            outputs: file.meta_parse("outputs", "a whole number")?,
            layers: file.meta_parse("layers", "a whole number")?,
            width: file.meta_parse("width", "a whole number")?,
        };
        arch.check().map_err(NetworkError::BadArchitecture)?;
        let activation = file.meta_str("activation")?;
        if activation != "relu" {
            return Err(NetworkError::BadMetadata {
                key: "activation",
                value: activation.to_string(),
                expected: "relu (the only activation this build has)",
            });
        }
        let training = TrainingInfo {
            epochs: file.meta_parse("epochs", "a whole number")?,
            seed: file.meta_parse("seed", "a whole number")?,
            optimizer: file.meta_str("optimizer")?.to_string(),
            learning_rate: file.meta_parse("learning_rate", "a number")?,
            batch_size: file.meta_parse("batch_size", "a whole number")?,
            train_samples: file.meta_parse("train_samples", "a whole number")?,
            val_samples: file.meta_parse("val_samples", "a whole number")?,
            train_loss: file.meta_parse("train_loss", "a number")?,
            val_loss: file.meta_parse("val_loss", "a number")?,
            train_seconds: file.meta_parse("train_seconds", "a number")?,
            split: match file.meta_str("split") {
                Ok(s) => s
                    .parse::<super::samples::Split>()
                    .map_err(|_| NetworkError::BadMetadata {
                        key: "split",
                        value: s.to_string(),
                        expected: "rows, trajectories or layouts",
                    })?
                    .name()
                    .to_string(),
                Err(NetworkError::MissingMetadata(_)) => "rows".to_string(),
                Err(e) => return Err(e),
            },
        };
        let policy = file.meta_str("policy")?.to_string();

        let shapes = arch.weight_shapes();
        let mut expected: Vec<(String, Vec<usize>)> = Vec::new();
        for (i, [o, n]) in shapes.iter().enumerate() {
            expected.push((format!("layers.{i}.weight"), vec![*o, *n]));
            expected.push((format!("layers.{i}.bias"), vec![*o]));
        }
        for (name, n) in [
            ("norm.input_mean", arch.inputs),
            ("norm.input_std", arch.inputs),
            ("norm.output_mean", arch.outputs),
            ("norm.output_std", arch.outputs),
        ] {
            expected.push((name.to_string(), vec![n]));
        }
        if let Some(name) = file.names().find(|n| !extra(n) && !expected.iter().any(|(e, _)| e == n)) {
            return Err(NetworkError::UnexpectedTensor { name: name.to_string(), arch });
        }
        let mut values: HashMap<String, Vec<f32>> = HashMap::new();
        for (name, shape) in &expected {
            let kind = if name.starts_with("norm.") { "normalisation value" } else { "weight" };
            values.insert(name.clone(), file.f32_tensor(name, shape, kind)?);
        }
        let mut take = |n: &str| values.remove(n).expect("checked above");
        let weights = (0..shapes.len()).map(|i| take(&format!("layers.{i}.weight"))).collect();
        let biases = (0..shapes.len()).map(|i| take(&format!("layers.{i}.bias"))).collect();
        let input_norm = Standardizer::new(take("norm.input_mean"), take("norm.input_std"))
            .map_err(|cause| NetworkError::BadNormalization { name: "input normalisation", cause })?;
        let output_norm = Standardizer::new(take("norm.output_mean"), take("norm.output_std"))
            .map_err(|cause| NetworkError::BadNormalization { name: "output normalisation", cause })?;
        let domain = match file.meta_str(DOMAIN_METADATA_KEY) {
            Ok(text) => Some(TrainingDomain::from_json(text).map_err(|e| NetworkError::BadMetadata {
                key: DOMAIN_METADATA_KEY,
                value: format!("{text} ({e})"),
                expected: "a training domain (JSON)",
            })?),
            Err(NetworkError::MissingMetadata(_)) => None,
            Err(e) => return Err(e),
        };
        let mut net = Network::from_parts(arch, weights, biases, input_norm, output_norm, policy, training)?;
        net.domain = domain;
        Ok(net)
    }
}

fn check_finite(name: &str, v: &[f32], kind: &'static str) -> Result<(), NetworkError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(NetworkError::NonFinite { name: name.to_string(), index, value: v[index], kind }),
        None => Ok(()),
    }
}

/// A parsed `safetensors` file with checked accessors (metadata by key, f32/f64 tensors
/// by name and expected shape).
pub(crate) struct SafetensorsFile<'a> {
    tensors: safetensors::SafeTensors<'a>,
    metadata: HashMap<String, String>,
}

impl<'a> SafetensorsFile<'a> {
    pub(crate) fn parse(bytes: &'a [u8]) -> Result<Self, NetworkError> {
        use safetensors::SafeTensorError as E;
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| match e {
            E::HeaderTooSmall | E::InvalidHeaderLength | E::MetadataIncompleteBuffer => {
                NetworkError::Truncated(format!(
                    "{} bytes do not hold the header and data it announces",
                    bytes.len()
                ))
            }
            other => NetworkError::NotSafetensors(other.to_string()),
        })?;
        let metadata = meta.metadata().clone().unwrap_or_default();
        let tensors = safetensors::SafeTensors::deserialize(bytes).map_err(|e| match e {
            E::MetadataIncompleteBuffer => NetworkError::Truncated(format!(
                "{} bytes are fewer than the header's tensors need",
                bytes.len()
            )),
            other => NetworkError::NotSafetensors(other.to_string()),
        })?;
        Ok(SafetensorsFile { tensors, metadata })
    }

    pub(crate) fn names(&self) -> impl Iterator<Item = &str> {
        self.tensors.iter().map(|(n, _)| n)
    }

    pub(crate) fn meta_str(&self, key: &'static str) -> Result<&str, NetworkError> {
        self.metadata.get(key).map(String::as_str).ok_or(NetworkError::MissingMetadata(key))
    }

    pub(crate) fn meta_parse<T: std::str::FromStr>(
        &self,
        key: &'static str,
        expected: &'static str,
    ) -> Result<T, NetworkError> {
        let v = self.meta_str(key)?;
        v.parse().map_err(|_| NetworkError::BadMetadata { key, value: v.to_string(), expected })
    }

    fn view(&self, name: &str, shape: &[usize], dtype: safetensors::Dtype) -> Result<&'a [u8], NetworkError> {
        let t = self.tensors.tensor(name).map_err(|_| NetworkError::MissingTensor(name.to_string()))?;
        if t.dtype() != dtype {
            return Err(NetworkError::WrongDtype {
                name: name.to_string(),
                dtype: format!("{:?}", t.dtype()),
                expected: if dtype == safetensors::Dtype::F64 { "F64" } else { "F32" },
            });
        }
        if t.shape() != shape {
            return Err(NetworkError::WrongShape {
                what: describe(name),
                found: t.shape().to_vec(),
                expected: shape.to_vec(),
            });
        }
        Ok(t.data())
    }

    /// An F32 tensor of exactly `shape`, all values finite.
    pub(crate) fn f32_tensor(
        &self,
        name: &str,
        shape: &[usize],
        kind: &'static str,
    ) -> Result<Vec<f32>, NetworkError> {
        let v = tensor_file::f32_values(self.view(name, shape, safetensors::Dtype::F32)?);
        check_finite(name, &v, kind)?;
        Ok(v)
    }

    /// An F64 tensor of exactly `shape`.
    #[cfg_attr(not(feature = "train"), allow(dead_code))]
    pub(crate) fn f64_tensor(&self, name: &str, shape: &[usize]) -> Result<Vec<f64>, NetworkError> {
        Ok(tensor_file::f64_values(self.view(name, shape, safetensors::Dtype::F64)?))
    }
}
