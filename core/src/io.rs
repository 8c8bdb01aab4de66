//! Writing files safely: a failed or interrupted write never leaves a truncated file
//! behind, and an existing file is only ever replaced by a complete new one.

use std::ffi::OsStr;
use std::hash::{BuildHasher, Hasher};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Write `bytes` to `path` through a temporary file in the same directory
/// ([`temporary_name`]), fsynced and renamed over `path`: readers see either the old file
/// or the complete new one. On failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} is not a file path", path.display()),
        )
    })?;
    let tmp = dir.join(temporary_name(name));
    let result = (|| {
        let mut f = std::fs::File::create_new(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result
}

/// The temporary name for a file `name` that is about to be written:
/// `.NAME.tmp-HOST-PID-RANDOM`. Many writers share one directory in a scale-out run (a
/// Slurm job array on NFS, the pods of a Kubernetes Job on one volume, where every pod's
/// process can be PID 1), so the name carries the host name, the process id and 64 random
/// bits (fresh for every call). Cleanup of a killed writer's leftovers matches the prefix
/// `.NAME.tmp-`.
pub fn temporary_name(name: &OsStr) -> String {
    format!(".{}.tmp-{}-{}-{:016x}", name.to_string_lossy(), host_name(), std::process::id(), random_u64())
}

/// This machine's (or container's) host name, reduced to characters that are safe in a
/// file name; `host` where it cannot be read.
fn host_name() -> String {
    let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .unwrap_or_default();
    let safe: String = raw
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .take(64)
        .collect();
    if safe.is_empty() { "host".into() } else { safe }
}

/// 64 random bits without a random-number crate's OS source: std's `RandomState` is keyed
/// from the operating system's randomness once per thread and advanced for every new
/// instance; a process-wide counter is hashed in so that two calls never share an input.
fn random_u64() -> u64 {
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(CALLS.fetch_add(1, Ordering::Relaxed));
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_differ_within_one_process_and_name_host_and_pid() {
        let name = OsStr::new("shard-00003.safetensors");
        let names: Vec<String> = (0..1000).map(|_| temporary_name(name)).collect();
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "a temporary name repeated");
        let host = host_name();
        let prefix = format!(".shard-00003.safetensors.tmp-{host}-{}-", std::process::id());
        for n in &names {
            let random = n.strip_prefix(&prefix).unwrap_or_else(|| panic!("{n} lacks {prefix}"));
            assert!(random.len() == 16 && random.chars().all(|c| c.is_ascii_hexdigit()), "{n}");
        }
        // The random parts are not a counter: their bits vary (a counter from 0 would
        // leave the high 48 bits of all 1000 values zero).
        let high_bits_set = names
            .iter()
            .map(|n| u64::from_str_radix(&n[n.len() - 16..], 16).unwrap() >> 16)
            .filter(|&v| v != 0)
            .count();
        assert!(high_bits_set > 990, "{high_bits_set}");
        assert!(!host.is_empty() && !host.contains('/') && !host.contains('.'));
    }

    #[test]
    fn write_atomic_replaces_whole_files_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("craneplan-io-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(names, vec![OsStr::new("out.json").to_os_string()]);
        assert!(write_atomic(&dir.join("missing/out.json"), b"x").is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
