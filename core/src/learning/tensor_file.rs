//! Reading and writing `safetensors` files with byte-exact, deterministic output.
//!
//! Reading goes through the `safetensors` crate. Writing does not: the crate serialises
//! the `__metadata__` map from a `HashMap`, so its key order (and the file's bytes) changes
//! from run to run. Here the header is built from sorted maps, so the same tensors and
//! metadata always give the same bytes. The layout is the standard one (8-byte
//! little-endian header length, JSON header padded with spaces to a multiple of 8, then
//! the data in header order), so `safetensors` readers in any language load these files.

use std::collections::BTreeMap;

/// Element type of a tensor this module writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    F32,
    F64,
}

impl Dtype {
    fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "F32",
            Dtype::F64 => "F64",
        }
    }
}

/// One tensor to write: name, shape and little-endian data bytes.
#[derive(Clone, Debug)]
pub struct TensorEntry {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub bytes: Vec<u8>,
}

impl TensorEntry {
    /// An `f32` tensor; `values.len()` must equal the product of `shape`.
    pub fn f32(name: impl Into<String>, shape: &[usize], values: &[f32]) -> Self {
        assert_eq!(shape.iter().product::<usize>(), values.len(), "tensor shape and data disagree");
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        TensorEntry { name: name.into(), dtype: Dtype::F32, shape: shape.to_vec(), bytes }
    }

    /// An `f64` tensor; `values.len()` must equal the product of `shape`.
    pub fn f64(name: impl Into<String>, shape: &[usize], values: &[f64]) -> Self {
        assert_eq!(shape.iter().product::<usize>(), values.len(), "tensor shape and data disagree");
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        TensorEntry { name: name.into(), dtype: Dtype::F64, shape: shape.to_vec(), bytes }
    }
}

/// Serialise tensors (stored in name order) and string metadata into `safetensors` bytes.
pub fn write(tensors: &[TensorEntry], metadata: &BTreeMap<String, String>) -> Vec<u8> {
    let mut order: Vec<&TensorEntry> = tensors.iter().collect();
    order.sort_by(|a, b| a.name.cmp(&b.name));
    let mut header = serde_json::Map::new();
    if !metadata.is_empty() {
        let meta: serde_json::Map<String, serde_json::Value> =
            metadata.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect();
        header.insert("__metadata__".into(), meta.into());
    }
    let mut offset = 0usize;
    for t in &order {
        let end = offset + t.bytes.len();
        header.insert(
            t.name.clone(),
            serde_json::json!({ "dtype": t.dtype.name(), "shape": t.shape, "data_offsets": [offset, end] }),
        );
        offset = end;
    }
    // serde_json's map keeps keys sorted (or in insertion order with `preserve_order`);
    // both are fixed for fixed input, so the header text is deterministic.
    let mut json = serde_json::to_string(&serde_json::Value::Object(header)).expect("strings and numbers");
    while !json.len().is_multiple_of(8) {
        json.push(' ');
    }
    let mut out = Vec::with_capacity(8 + json.len() + offset);
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(json.as_bytes());
    for t in &order {
        out.extend_from_slice(&t.bytes);
    }
    out
}

/// Little-endian `f32` values from raw tensor bytes (no alignment needed).
pub fn f32_values(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

/// Little-endian `f64` values from raw tensor bytes (no alignment needed).
pub fn f64_values(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect()
}
