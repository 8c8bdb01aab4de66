//! Record the training domain in the shipped networks (`assets/models/*.safetensors`,
//! listed in `assets/models/manifest.json`): each was trained on a data set made by the
//! documented `craneplan generate --scenario KIND …` command, i.e. the defaults of
//! `DatasetSpec` for that scenario, whose domain is `TrainingDomain::for_scenario(KIND)`.
//!
//! Only the metadata changes: the tensors are checked to be byte-identical (every tensor's
//! dtype, shape and data bytes, and the whole data section) before a file is replaced.
//!
//! `cargo run -p craneplan --example stamp_domains [-- --check]` (`--check`: only report).

use craneplan::learning::Network;
use craneplan::learning::dataset::ScenarioKind;
use craneplan::learning::domain::TrainingDomain;
use safetensors::SafeTensors;
use std::error::Error;
use std::path::PathBuf;

/// The data section (everything after the 8-byte length and the header).
fn data_section(bytes: &[u8]) -> &[u8] {
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    &bytes[8 + n..]
}

fn main() -> Result<(), Box<dyn Error>> {
    let check_only = std::env::args().any(|a| a == "--check");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/models");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json"))?)?;
    for m in manifest["models"].as_array().ok_or("manifest without models")? {
        let file = m["file"].as_str().ok_or("model without file")?;
        let name = m["scenario"].as_str().ok_or("model without scenario")?;
        let kind = ScenarioKind::from_name(name).ok_or_else(|| format!("unknown scenario {name}"))?;
        let data = m["data"].as_str().unwrap_or_default();
        if !data.contains(&format!("craneplan generate --scenario {name} ")) {
            return Err(format!(
                "{file}: its data entry does not name a `craneplan generate --scenario {name}` set"
            )
            .into());
        }
        let path = dir.join(file);
        let old = std::fs::read(&path)?;
        let domain = TrainingDomain::for_scenario(kind);
        let net = Network::from_bytes(&old)?;
        if net.domain.as_ref() == Some(&domain) {
            println!("{file}: already records {}", domain.to_json());
            continue;
        }
        let new = net.with_domain(Some(domain.clone())).to_bytes();
        let (a, b) = (SafeTensors::deserialize(&old)?, SafeTensors::deserialize(&new)?);
        let mut names: Vec<_> = a.names();
        names.sort();
        let mut names_b: Vec<_> = b.names();
        names_b.sort();
        if names != names_b {
            return Err(format!("{file}: the tensor names would change").into());
        }
        for n in &names {
            let (x, y) = (a.tensor(n)?, b.tensor(n)?);
            if x.dtype() != y.dtype() || x.shape() != y.shape() || x.data() != y.data() {
                return Err(format!("{file}: tensor {n} would change").into());
            }
        }
        if data_section(&old) != data_section(&new) {
            return Err(format!("{file}: the data section would change").into());
        }
        println!(
            "{file}: {} tensors and the {}-byte data section unchanged; domain {}",
            names.len(),
            data_section(&old).len(),
            domain.to_json()
        );
        if !check_only {
            std::fs::write(&path, &new)?;
        }
    }
    Ok(())
}
