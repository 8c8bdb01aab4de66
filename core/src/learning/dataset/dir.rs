//! A data-set directory on disk ([`DatasetDir`]): its spec file, recorded once and checked
//! on every restart, and its shard files, written atomically and checked against the spec
//! when read back.

use super::{DATASET_FORMAT, DatasetError, DatasetSpec, ShardData, shard_file_name};
use crate::io::write_atomic;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io { path: path.to_path_buf(), source }
}

/// Paths of a data-set directory.
#[derive(Clone, Debug)]
pub struct DatasetDir {
    pub dir: PathBuf,
}

impl DatasetDir {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        DatasetDir { dir: dir.into() }
    }

    pub fn spec_path(&self) -> PathBuf {
        self.dir.join("spec.json")
    }

    pub fn manifest_path(&self) -> PathBuf {
        self.dir.join("manifest.json")
    }

    pub fn shard_path(&self, i: usize) -> PathBuf {
        self.dir.join(shard_file_name(i))
    }

    /// Create the directory and record `spec`, or check that it matches the spec already
    /// recorded there (a restart, or another shard worker of the same job).
    pub fn prepare(&self, spec: &DatasetSpec) -> Result<(), DatasetError> {
        spec.check()?;
        std::fs::create_dir_all(&self.dir).map_err(io_err(&self.dir))?;
        let path = self.spec_path();
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let existing: DatasetSpec = serde_json::from_str(&text)
                    .map_err(|e| DatasetError::Invalid { path: path.clone(), detail: e.to_string() })?;
                if &existing != spec {
                    return Err(DatasetError::SpecMismatch {
                        dir: self.dir.clone(),
                        existing: existing.summary(),
                        requested: spec.summary(),
                    });
                }
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let text = serde_json::to_string_pretty(spec).expect("spec serialises");
                write_atomic(&path, text.as_bytes()).map_err(io_err(&path))
            }
            Err(e) => Err(DatasetError::Io { path, source: e }),
        }
    }

    /// The recorded spec.
    pub fn spec(&self) -> Result<DatasetSpec, DatasetError> {
        let path = self.spec_path();
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        serde_json::from_str(&text).map_err(|e| DatasetError::Invalid { path, detail: e.to_string() })
    }

    /// Read and check shard `i` against `spec`: `Ok(None)` when it does not exist yet.
    pub fn read_shard(&self, spec: &DatasetSpec, i: usize) -> Result<Option<ShardData>, DatasetError> {
        let path = self.shard_path(i);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(DatasetError::Io { path, source: e }),
        };
        let invalid = |detail: String| DatasetError::Invalid { path: path.clone(), detail };
        let (data, meta) = ShardData::from_bytes(&bytes).map_err(invalid)?;
        let want = shard_metadata(spec, i);
        for key in ["format", "spec", "shard"] {
            if meta.get(key) != want.get(key) {
                return Err(invalid(format!(
                    "metadata {key} is {:?}, expected {:?}",
                    meta.get(key),
                    want.get(key)
                )));
            }
        }
        let range = spec.shard_problems(i);
        let mut seen: Vec<i64> = data.problem.iter().chain(&data.failed).copied().collect();
        seen.sort_unstable();
        if seen != range.clone().map(|k| k as i64).collect::<Vec<_>>() {
            return Err(invalid(format!("does not account for exactly the problems {range:?}")));
        }
        Ok(Some(data))
    }

    /// Write shard `i` atomically (temporary file, fsync, rename).
    pub fn write_shard(
        &self,
        spec: &DatasetSpec,
        i: usize,
        data: &ShardData,
        extra: &[(&str, String)],
    ) -> Result<(), DatasetError> {
        let mut meta = shard_metadata(spec, i);
        meta.insert("rows".into(), data.rows().to_string());
        meta.insert("succeeded".into(), data.problem.len().to_string());
        meta.insert("failed".into(), data.failed.len().to_string());
        for (k, v) in extra {
            meta.insert(k.to_string(), v.clone());
        }
        let path = self.shard_path(i);
        let bytes =
            data.to_bytes(&meta).map_err(|detail| DatasetError::Invalid { path: path.clone(), detail })?;
        write_atomic(&path, &bytes).map_err(io_err(&path))
    }
}

/// The metadata every shard of `spec` carries (checked when it is read back).
fn shard_metadata(spec: &DatasetSpec, i: usize) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("format".into(), DATASET_FORMAT.into());
    m.insert("spec".into(), serde_json::to_string(spec).expect("spec serialises"));
    m.insert("shard".into(), format!("{i}/{}", spec.num_shards()));
    m.insert("policy".into(), spec.expert.policy().name().into());
    m.insert("code_version".into(), crate::VERSION.into());
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::dataset::{Expert, ScenarioKind};

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("craneplan-dataset-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        dir
    }

    /// A restart with another clearance is refused, naming both; the directory is untouched.
    #[test]
    fn restart_with_another_clearance_is_refused() {
        let dir = temp_dir("clearance");
        let ds = DatasetDir::new(&dir);
        let spec = DatasetSpec {
            vpsto_clearance: 0.1,
            ..DatasetSpec::new(ScenarioKind::None, Expert::Vpsto, 10, 1)
        };
        ds.prepare(&spec).unwrap();
        ds.prepare(&spec).unwrap();
        let before = std::fs::read(ds.spec_path()).unwrap();
        let other = DatasetSpec { vpsto_clearance: 0.01, ..spec.clone() };
        let err = ds.prepare(&other).unwrap_err().to_string();
        assert!(err.contains("clearance 0.1 m") && err.contains("already holds"), "{err}");
        assert_eq!(std::fs::read(ds.spec_path()).unwrap(), before);
        std::fs::remove_dir_all(&dir).ok();
    }
}
