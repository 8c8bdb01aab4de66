//! Writing result files safely: a failed or interrupted write never leaves a truncated
//! file behind, and an existing file is only replaced by a complete new one.

use anyhow::{Context, Result};
use std::path::Path;

/// Write `bytes` to `path` through a temporary file in the same folder and a rename
/// ([`craneplan::io::write_atomic`]), with the path in the error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    craneplan::io::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_files_and_keeps_the_old_one_on_failure() {
        let dir = std::env::temp_dir().join(format!("craneplan-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        // Writing into a folder that does not exist fails and touches nothing else.
        assert!(write_atomic(&dir.join("missing/out.json"), b"x").is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let leftovers = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(leftovers, 1, "no temporary files left behind");
        std::fs::remove_dir_all(&dir).ok();
    }
}
