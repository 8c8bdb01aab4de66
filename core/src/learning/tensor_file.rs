//! Writing `safetensors` files with byte-exact, deterministic output — the one writer for
//! models and data shards.
//!
//! Reading goes through the `safetensors` crate. Writing does not: the crate serialises
//! the `__metadata__` map from a `HashMap`, so with several keys their order (and the
//! file's bytes) changes from run to run. Here the metadata keys are sorted; everything
//! else is laid out exactly as the crate does it (tensors by descending dtype alignment,
//! then name, so every tensor's data is aligned; header `{"__metadata__": …, tensors in
//! data order}` padded with spaces to a multiple of 8), so with at most one metadata key
//! the bytes equal the crate's (a test checks), and `safetensors` readers in any language
//! load these files.

use std::collections::BTreeMap;

/// Element type of a tensor this module writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    F32,
    F64,
    I64,
}

impl Dtype {
    fn name(self) -> &'static str {
        match self {
            Dtype::F32 => "F32",
            Dtype::F64 => "F64",
            Dtype::I64 => "I64",
        }
    }

    /// Bytes per element (the alignment the layout keeps).
    fn size(self) -> usize {
        match self {
            Dtype::F32 => 4,
            Dtype::F64 | Dtype::I64 => 8,
        }
    }

    /// The safetensors crate's dtype order (its enum order; it sorts by it, descending).
    fn rank(self) -> u8 {
        match self {
            Dtype::F32 => 0,
            Dtype::F64 => 1,
            Dtype::I64 => 2,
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

    /// An `i64` tensor; `values.len()` must equal the product of `shape`.
    pub fn i64(name: impl Into<String>, shape: &[usize], values: &[i64]) -> Self {
        assert_eq!(shape.iter().product::<usize>(), values.len(), "tensor shape and data disagree");
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        TensorEntry { name: name.into(), dtype: Dtype::I64, shape: shape.to_vec(), bytes }
    }
}

/// Serialise tensors and string metadata into `safetensors` bytes (layout above).
pub fn write(tensors: &[TensorEntry], metadata: &BTreeMap<String, String>) -> Vec<u8> {
    let mut order: Vec<&TensorEntry> = tensors.iter().collect();
    order.sort_by(|a, b| b.dtype.rank().cmp(&a.dtype.rank()).then(a.name.cmp(&b.name)));
    let quote = |s: &str| serde_json::to_string(s).expect("a string");
    let mut fields = Vec::with_capacity(order.len() + 1);
    if !metadata.is_empty() {
        let meta: Vec<String> = metadata.iter().map(|(k, v)| format!("{}:{}", quote(k), quote(v))).collect();
        fields.push(format!("\"__metadata__\":{{{}}}", meta.join(",")));
    }
    let mut offset = 0usize;
    for t in &order {
        debug_assert_eq!(t.bytes.len() % t.dtype.size(), 0, "whole elements");
        let end = offset + t.bytes.len();
        let shape: Vec<String> = t.shape.iter().map(usize::to_string).collect();
        fields.push(format!(
            "{}:{{\"dtype\":\"{}\",\"shape\":[{}],\"data_offsets\":[{offset},{end}]}}",
            quote(&t.name),
            t.dtype.name(),
            shape.join(",")
        ));
        offset = end;
    }
    let mut json = format!("{{{}}}", fields.join(","));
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

/// Little-endian `i64` values from raw tensor bytes (no alignment needed).
pub fn i64_values(bytes: &[u8]) -> Vec<i64> {
    bytes
        .chunks_exact(8)
        .map(|c| i64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// With one metadata key the bytes equal the `safetensors` crate's own serialiser, and
    /// the crate reads back every tensor.
    #[test]
    fn equals_the_crate_with_one_metadata_key() {
        let tensors = vec![
            TensorEntry::f32("b_inputs", &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5]),
            TensorEntry::i64("a_rows", &[3], &[7, -1, 9]),
            TensorEntry::f64("goal", &[1, 2], &[0.25, -3.0]),
            TensorEntry::f32("a_odd", &[1], &[0.5]),
        ];
        let meta =
            BTreeMap::from([("craneplan".to_string(), "{\"seed\":1,\"name\":\"x \\\" y\"}".to_string())]);
        let ours = write(&tensors, &meta);
        let dtype = |d: Dtype| match d {
            Dtype::F32 => safetensors::Dtype::F32,
            Dtype::F64 => safetensors::Dtype::F64,
            Dtype::I64 => safetensors::Dtype::I64,
        };
        let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
            .iter()
            .map(|t| {
                (
                    t.name.clone(),
                    safetensors::tensor::TensorView::new(dtype(t.dtype), t.shape.clone(), &t.bytes).unwrap(),
                )
            })
            .collect();
        let theirs = safetensors::serialize(views, Some(HashMap::from_iter(meta.clone()))).unwrap();
        assert_eq!(String::from_utf8_lossy(&ours[8..]), String::from_utf8_lossy(&theirs[8..]));
        assert_eq!(ours, theirs);
        let st = safetensors::SafeTensors::deserialize(&ours).unwrap();
        assert_eq!(i64_values(st.tensor("a_rows").unwrap().data()), vec![7, -1, 9]);
        assert_eq!(f64_values(st.tensor("goal").unwrap().data()), vec![0.25, -3.0]);
        // Aligned: every tensor starts at a multiple of its element size.
        for (name, info) in st.tensors() {
            let start = info.data().as_ptr() as usize - ours.as_ptr() as usize;
            let size = if name == "b_inputs" || name == "a_odd" { 4 } else { 8 };
            assert_eq!(start % size, 0, "{name} at {start}");
        }
    }
}
