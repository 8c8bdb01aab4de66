//! Training samples in memory, and reading them from `safetensors` shards.
//!
//! A shard holds two F32 tensors: `inputs` `[n, in]` and `targets` `[n, out]` (other
//! tensors and metadata are ignored). A folder of shards is read in file-name order.

use super::tensor_file;
use std::path::{Path, PathBuf};

/// What the validation split of training holds out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Split {
    /// A random share of the rows. A control net's data has one row per step, so steps of
    /// one trajectory land on both sides and the validation loss is optimistic
    /// (docs/REPRODUCTION.md measures by how much); the split of the shipped nets.
    #[default]
    Rows,
    /// A random share of the trajectories, each with all its rows.
    Trajectories,
    /// A random share of the tree layouts, each with all its problems (trees data).
    Layouts,
}

impl Split {
    pub fn name(self) -> &'static str {
        match self {
            Split::Rows => "rows",
            Split::Trajectories => "trajectories",
            Split::Layouts => "layouts",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rows" => Ok(Split::Rows),
            "trajectories" => Ok(Split::Trajectories),
            "layouts" => Ok(Split::Layouts),
            _ => Err(format!("unknown split '{s}' (rows, trajectories or layouts)")),
        }
    }
}

/// Borrowed training samples: row-major `inputs` `[n, n_inputs]` and `targets`
/// `[n, n_targets]`, every value finite (checked by [`Samples::new`]).
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    inputs: &'a [f32],
    targets: &'a [f32],
    n_inputs: usize,
    n_targets: usize,
    /// Group of every row (its trajectory, or its tree layout), for a split that keeps
    /// each group on one side ([`Split`]).
    groups: Option<&'a [u64]>,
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
        Ok(Samples { inputs, targets, n_inputs, n_targets, groups: None })
    }

    /// The same samples with the group of every row (a trajectory or a tree layout index).
    pub fn with_groups(self, groups: &'a [u64]) -> Result<Self, DataError> {
        if groups.len() != self.len() {
            return Err(DataError::BadShape(format!(
                "{} group indices for {} samples: one per row is needed",
                groups.len(),
                self.len()
            )));
        }
        Ok(Samples { groups: Some(groups), ..self })
    }

    /// The group of every row, if given ([`Samples::with_groups`]).
    pub fn groups(&self) -> Option<&'a [u64]> {
        self.groups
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
    /// The problem (trajectory) index of every row: shards of `craneplan generate` carry
    /// it as `row_problem`; empty if any shard does not.
    pub row_problem: Vec<u64>,
    /// Problems per tree layout, when the shards' data set draws several goals per layout
    /// (the trees scenario; from the `spec` in every shard's metadata, which must agree).
    pub per_layout: Option<usize>,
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
            row_problem: Vec::new(),
            per_layout: None,
        };
        let mut all_have_problems = true;
        for path in files {
            let bytes = std::fs::read(&path).map_err(|cause| DataError::Io { path: path.clone(), cause })?;
            let Shard { inputs: x, targets: y, n_inputs: ni, n_targets: nt, row_problem, per_layout } =
                read_shard(&bytes).map_err(|reason| DataError::BadShard { path: path.clone(), reason })?;
            if set.files.is_empty() {
                set.per_layout = per_layout;
            } else if set.per_layout != per_layout {
                let reason = format!(
                    "its data set has {} problems per tree layout, but {} has {}",
                    per_layout.map_or("no".into(), |n| n.to_string()),
                    set.files[0].display(),
                    set.per_layout.map_or("none".into(), |n| n.to_string())
                );
                return Err(DataError::BadShard { path, reason });
            }
            match row_problem {
                Some(p) if all_have_problems => set.row_problem.extend(p),
                _ => all_have_problems = false,
            }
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
        if !all_have_problems {
            set.row_problem.clear();
        }
        Ok(set)
    }

    /// The group of every row for `split`: its trajectory, or its tree layout
    /// (`problem / per_layout`); `None` for [`Split::Rows`].
    pub fn groups(&self, split: Split) -> Result<Option<Vec<u64>>, String> {
        let problems = || {
            if self.row_problem.is_empty() {
                Err(format!(
                    "a split by {} needs the problem index of every row (`row_problem`, written by \
                     `craneplan generate`), which these shards do not all have",
                    split.name()
                ))
            } else {
                Ok(self.row_problem.iter())
            }
        };
        match split {
            Split::Rows => Ok(None),
            Split::Trajectories => Ok(Some(problems()?.copied().collect())),
            Split::Layouts => {
                let per = self.per_layout.ok_or_else(|| {
                    "a split by layouts needs a trees data set (several problems per tree layout)".to_string()
                })?;
                Ok(Some(problems()?.map(|p| p / per as u64).collect()))
            }
        }
    }

    /// The split that holds out what a new problem would be new in: layouts for a trees
    /// data set, else trajectories where every row names its problem, else rows.
    pub fn natural_split(&self) -> Split {
        match (self.per_layout, self.row_problem.is_empty()) {
            (_, true) => Split::Rows,
            (Some(_), false) => Split::Layouts,
            (None, false) => Split::Trajectories,
        }
    }

    /// The samples, checked.
    pub fn samples(&self) -> Result<Samples<'_>, DataError> {
        Samples::new(&self.inputs, &self.targets, self.n_inputs, self.n_targets)
    }
}

/// What [`ShardSet::read_dir`] takes from one shard.
struct Shard {
    inputs: Vec<f32>,
    targets: Vec<f32>,
    n_inputs: usize,
    n_targets: usize,
    row_problem: Option<Vec<u64>>,
    per_layout: Option<usize>,
}

/// `inputs`, `targets`, their column counts, and (where present) `row_problem` and the
/// data set's problems per tree layout, from shard bytes.
fn read_shard(bytes: &[u8]) -> Result<Shard, String> {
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
    let row_problem = match st.tensor("row_problem") {
        Err(_) => None,
        Ok(t) => {
            if t.dtype() != safetensors::Dtype::I64 || t.shape() != [nx] {
                return Err(format!(
                    "tensor 'row_problem' has dtype {:?} and shape {:?}, expected I64 [{nx}]",
                    t.dtype(),
                    t.shape()
                ));
            }
            let values: Vec<i64> = t
                .data()
                .chunks_exact(8)
                .map(|b| i64::from_le_bytes(b.try_into().expect("8 bytes")))
                .collect();
            if let Some(v) = values.iter().find(|v| **v < 0) {
                return Err(format!("'row_problem' holds {v}: problem indices are not negative"));
            }
            Some(values.into_iter().map(|v| v as u64).collect())
        }
    };
    // The data set's spec, as `craneplan generate` records it in every shard.
    let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| e.to_string())?;
    let per_layout = match super::dataset::unpack_metadata(meta.metadata().as_ref()) {
        Err(_) => None,
        Ok(m) => match m.get("spec") {
            None => None,
            Some(text) => {
                let spec: super::dataset::DatasetSpec =
                    serde_json::from_str(text).map_err(|e| format!("metadata 'spec': {e}"))?;
                let trees = spec.scenario == super::dataset::ScenarioKind::Trees;
                if trees && spec.per_layout == 0 {
                    return Err("metadata 'spec': a trees data set with 0 problems per layout".into());
                }
                trees.then_some(spec.per_layout)
            }
        },
    };
    Ok(Shard { inputs: x, targets: y, n_inputs: ni, n_targets: nt, row_problem, per_layout })
}
