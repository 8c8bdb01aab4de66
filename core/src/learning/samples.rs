//! Training samples in memory, and reading them from `safetensors` shards.
//!
//! A shard holds two F32 tensors: `inputs` `[n, in]` and `targets` `[n, out]` (other
//! tensors and metadata are ignored). A folder of shards is read in file-name order.

use super::tensor_file;
use std::path::{Path, PathBuf};

/// Borrowed training samples: row-major `inputs` `[n, n_inputs]` and `targets`
/// `[n, n_targets]`, every value finite (checked by [`Samples::new`]).
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    inputs: &'a [f32],
    targets: &'a [f32],
    n_inputs: usize,
    n_targets: usize,
}

/// Why samples cannot be used for training.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("cannot read {path}: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("no *.safetensors shards in {0}")]
    NoShards(PathBuf),
    #[error("{path}: {reason}")]
    BadShard { path: PathBuf, reason: String },
    #[error("{path}: {what} has {found} columns, but {first} has {expected}")]
    DimensionMismatch { path: PathBuf, what: &'static str, found: usize, expected: usize, first: PathBuf },
    #[error("{0}")]
    BadShape(String),
    #[error("{what} row {row} column {col} is {value}: every value must be finite")]
    NonFinite { what: &'static str, row: usize, col: usize, value: f32 },
}

impl<'a> Samples<'a> {
    /// Check shapes (whole rows, the same row count, at least one column each) and that
    /// every value is finite; errors name the first bad row and column.
    pub fn new(
        inputs: &'a [f32],
        targets: &'a [f32],
        n_inputs: usize,
        n_targets: usize,
    ) -> Result<Self, DataError> {
        if n_inputs == 0 || n_targets == 0 {
            return Err(DataError::BadShape(format!(
                "samples need at least one input and one target column (got {n_inputs} and {n_targets})"
            )));
        }
        if !inputs.len().is_multiple_of(n_inputs) || !targets.len().is_multiple_of(n_targets) {
            return Err(DataError::BadShape(format!(
                "{} input values are not whole rows of {n_inputs}, or {} target values not of {n_targets}",
                inputs.len(),
                targets.len()
            )));
        }
        if inputs.len() / n_inputs != targets.len() / n_targets {
            return Err(DataError::BadShape(format!(
                "{} input rows but {} target rows",
                inputs.len() / n_inputs,
                targets.len() / n_targets
            )));
        }
        for (what, v, cols) in [("inputs", inputs, n_inputs), ("targets", targets, n_targets)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(DataError::NonFinite { what, row: i / cols, col: i % cols, value: v[i] });
            }
        }
        Ok(Samples { inputs, targets, n_inputs, n_targets })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.inputs.len() / self.n_inputs
    }

    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty()
    }

    pub fn inputs(&self) -> &'a [f32] {
        self.inputs
    }

    pub fn targets(&self) -> &'a [f32] {
        self.targets
    }

    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    pub fn n_targets(&self) -> usize {
        self.n_targets
    }

    /// 64-bit FNV-1a over the shape and every value's bits: a checkpoint remembers it, so
    /// a resumed run refuses different data.
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut mix = |w: u32| {
            h ^= u64::from(w);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        };
        mix(self.n_inputs as u32);
        mix(self.n_targets as u32);
        for v in self.inputs.iter().chain(self.targets) {
            mix(v.to_bits());
        }
        h
    }
}

/// Samples read from a folder of shards, owned.
#[derive(Clone, Debug, PartialEq)]
pub struct ShardSet {
    pub inputs: Vec<f32>,
    pub targets: Vec<f32>,
    pub n_inputs: usize,
    pub n_targets: usize,
    /// The shard files read, in order.
    pub files: Vec<PathBuf>,
}

impl ShardSet {
    /// Read every `*.safetensors` file in `dir` (not those whose names start with `.` or
    /// end in `.tmp`: unfinished writes), in name order. Column counts must agree across
    /// shards, and every value must be finite.
    pub fn read_dir(dir: &Path) -> Result<Self, DataError> {
        let io = |cause| DataError::Io { path: dir.to_path_buf(), cause };
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| {
                let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                !name.starts_with('.')
                    && !name.ends_with(".tmp")
                    && name.ends_with(".safetensors")
                    && p.is_file()
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(DataError::NoShards(dir.to_path_buf()));
        }
        let mut set = ShardSet {
            inputs: Vec::new(),
            targets: Vec::new(),
            n_inputs: 0,
            n_targets: 0,
            files: Vec::new(),
        };
        for path in files {
            let bytes = std::fs::read(&path).map_err(|cause| DataError::Io { path: path.clone(), cause })?;
            let (x, y, ni, nt) =
                read_shard(&bytes).map_err(|reason| DataError::BadShard { path: path.clone(), reason })?;
            if let Some(first) = set.files.first() {
                for (what, found, expected) in [("inputs", ni, set.n_inputs), ("targets", nt, set.n_targets)]
                {
                    if found != expected {
                        return Err(DataError::DimensionMismatch {
                            path,
                            what,
                            found,
                            expected,
                            first: first.clone(),
                        });
                    }
                }
            } else {
                (set.n_inputs, set.n_targets) = (ni, nt);
            }
            for (what, v, cols) in [("inputs", &x, ni), ("targets", &y, nt)] {
                if let Some(i) = v.iter().position(|v| !v.is_finite()) {
                    let reason = format!(
                        "{what} row {} column {} is {}: every value must be finite",
                        i / cols,
                        i % cols,
                        v[i]
                    );
                    return Err(DataError::BadShard { path, reason });
                }
            }
            set.inputs.extend_from_slice(&x);
            set.targets.extend_from_slice(&y);
            set.files.push(path);
        }
        Ok(set)
    }

    /// The samples, checked.
    pub fn samples(&self) -> Result<Samples<'_>, DataError> {
        Samples::new(&self.inputs, &self.targets, self.n_inputs, self.n_targets)
    }
}

/// `inputs`, `targets` and their column counts from shard bytes.
fn read_shard(bytes: &[u8]) -> Result<(Vec<f32>, Vec<f32>, usize, usize), String> {
    let st =
        safetensors::SafeTensors::deserialize(bytes).map_err(|e| format!("not a safetensors file: {e}"))?;
    let get = |name: &str| -> Result<(Vec<f32>, usize, usize), String> {
        let t = st.tensor(name).map_err(|_| format!("missing tensor '{name}'"))?;
        if t.dtype() != safetensors::Dtype::F32 {
            return Err(format!("tensor '{name}' has dtype {:?}, expected F32", t.dtype()));
        }
        let &[rows, cols] = t.shape() else {
            return Err(format!("tensor '{name}' has shape {:?}, expected [rows, columns]", t.shape()));
        };
        Ok((tensor_file::f32_values(t.data()), rows, cols))
    };
    let (x, nx, ni) = get("inputs")?;
    let (y, ny, nt) = get("targets")?;
    if nx != ny {
        return Err(format!("'inputs' has {nx} rows but 'targets' has {ny}"));
    }
    if ni == 0 || nt == 0 {
        return Err(format!("'inputs' has {ni} columns and 'targets' {nt}: both need at least one"));
    }
    Ok((x, y, ni, nt))
}
