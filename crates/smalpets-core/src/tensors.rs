//! Named-tensor files (safetensors) with a JSON metadata header: the container of the
//! body-model file and the avatar file. Reading checks every tensor's dtype and shape
//! and reports a problem as one sentence naming the file and the field, so the formats
//! built on top only say what they expect.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

/// A problem with a tensor file.
#[derive(Debug, thiserror::Error)]
pub enum TensorError {
    #[error("{path}: not a readable tensor file: {problem}")]
    Container { path: PathBuf, problem: String },
    #[error("{path}: field `{field}` {problem}")]
    Field {
        path: PathBuf,
        field: String,
        problem: String,
    },
}

/// Collects tensors and metadata, then serialises them.
#[derive(Debug, Default)]
pub struct TensorWriter {
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    metadata: HashMap<String, String>,
}

impl TensorWriter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an f32 tensor of `shape` (its product must equal `data.len()`).
    pub fn f32(&mut self, name: &str, shape: &[usize], data: &[f32]) -> &mut Self {
        self.push(name, Dtype::F32, shape, data.len(), f32_le_bytes(data))
    }

    /// Adds a u32 tensor.
    pub fn u32(&mut self, name: &str, shape: &[usize], data: &[u32]) -> &mut Self {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push(name, Dtype::U32, shape, data.len(), bytes)
    }

    /// Adds an i32 tensor.
    pub fn i32(&mut self, name: &str, shape: &[usize], data: &[i32]) -> &mut Self {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push(name, Dtype::I32, shape, data.len(), bytes)
    }

    /// Sets a metadata entry (safetensors metadata are string → string).
    pub fn meta(&mut self, key: &str, value: impl Into<String>) -> &mut Self {
        self.metadata.insert(key.to_string(), value.into());
        self
    }

    fn push(
        &mut self,
        name: &str,
        dtype: Dtype,
        shape: &[usize],
        n: usize,
        bytes: Vec<u8>,
    ) -> &mut Self {
        assert_eq!(
            shape.iter().product::<usize>(),
            n,
            "tensor `{name}` shape disagrees with its data"
        );
        self.tensors
            .push((name.to_string(), dtype, shape.to_vec(), bytes));
        self
    }

    /// The serialised file: the same tensors and metadata always give the same bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let views: Vec<(String, TensorView<'_>)> = self
            .tensors
            .iter()
            .map(|(n, d, s, b)| {
                (
                    n.clone(),
                    TensorView::new(*d, s.clone(), b).expect("shape checked on push"),
                )
            })
            .collect();
        let bytes = safetensors::serialize(views, Some(self.metadata.clone()))
            .expect("in-memory serialisation of checked tensors cannot fail");
        sorted_header(bytes)
    }

    /// Writes the file atomically.
    pub fn write(&self, path: &Path) -> Result<(), crate::atomic::WriteError> {
        crate::atomic::write_atomic(path, &self.to_bytes())
    }
}

/// `safetensors` writes the metadata in hash-map order, which changes from run to run
/// (so two identical fits gave different avatar files); this rewrites the JSON header
/// with every key sorted. The same keys and values re-serialised compactly take the
/// same number of bytes, so the data offsets and the header length stay as they are.
fn sorted_header(mut bytes: Vec<u8>) -> Vec<u8> {
    use std::collections::BTreeMap;
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8-byte header length")) as usize;
    let mut header: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(&bytes[8..8 + n]).expect("safetensors writes a JSON header");
    if let Some(m) = header.get_mut("__metadata__") {
        let sorted: BTreeMap<String, serde_json::Value> =
            serde_json::from_value(m.take()).expect("the metadata is an object");
        *m = serde_json::to_value(sorted).expect("strings serialise");
    }
    let mut text = serde_json::to_vec(&header).expect("JSON values serialise");
    assert!(
        text.len() <= n,
        "the sorted header is no longer than the original"
    );
    text.resize(n, b' ');
    bytes[8..8 + n].copy_from_slice(&text);
    bytes
}

fn f32_le_bytes(data: &[f32]) -> Vec<u8> {
    data.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Reads tensors from a parsed file, checking dtype and shape.
pub struct TensorReader<'a> {
    path: PathBuf,
    st: SafeTensors<'a>,
    metadata: HashMap<String, String>,
}

impl<'a> TensorReader<'a> {
    /// Parses `bytes` read from `path` (the path is only for messages).
    pub fn new(path: &Path, bytes: &'a [u8]) -> Result<Self, TensorError> {
        let container = |problem: String| TensorError::Container {
            path: path.to_path_buf(),
            problem,
        };
        let (_, meta) = SafeTensors::read_metadata(bytes).map_err(|e| container(e.to_string()))?;
        let metadata = meta.metadata().clone().unwrap_or_default();
        let st = SafeTensors::deserialize(bytes).map_err(|e| container(e.to_string()))?;
        Ok(Self {
            path: path.to_path_buf(),
            st,
            metadata,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An error about `field` of this file.
    pub fn field_error(&self, field: &str, problem: impl Into<String>) -> TensorError {
        TensorError::Field {
            path: self.path.clone(),
            field: field.to_string(),
            problem: problem.into(),
        }
    }

    /// A metadata entry, or an error saying it is missing.
    pub fn meta(&self, key: &str) -> Result<&str, TensorError> {
        self.metadata
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| self.field_error(key, "is missing from the metadata header"))
    }

    /// A metadata entry when present.
    pub fn meta_opt(&self, key: &str) -> Option<&str> {
        self.metadata.get(key).map(String::as_str)
    }

    pub fn has(&self, name: &str) -> bool {
        self.st.names().contains(&name)
    }

    /// Shape of a tensor, or an error saying it is missing.
    pub fn shape(&self, name: &str) -> Result<Vec<usize>, TensorError> {
        self.st
            .tensor(name)
            .map(|t| t.shape().to_vec())
            .map_err(|_| self.field_error(name, "is missing"))
    }

    fn raw(
        &self,
        name: &str,
        dtype: Dtype,
        shape: &[Option<usize>],
    ) -> Result<TensorView<'a>, TensorError> {
        let t = self
            .st
            .tensor(name)
            .map_err(|_| self.field_error(name, "is missing"))?;
        if t.dtype() != dtype {
            return Err(self.field_error(
                name,
                format!("has dtype {:?}, expected {dtype:?}", t.dtype()),
            ));
        }
        let got = t.shape();
        let ok = got.len() == shape.len()
            && got
                .iter()
                .zip(shape)
                .all(|(g, want)| want.is_none_or(|w| w == *g));
        if !ok {
            let want: Vec<String> = shape
                .iter()
                .map(|d| d.map_or("any".to_string(), |v| v.to_string()))
                .collect();
            return Err(self.field_error(
                name,
                format!("has shape {got:?}, expected [{}]", want.join(", ")),
            ));
        }
        Ok(t)
    }

    /// An f32 tensor whose shape matches `shape` (`None` = any size on that axis).
    pub fn f32(&self, name: &str, shape: &[Option<usize>]) -> Result<Vec<f32>, TensorError> {
        let t = self.raw(name, Dtype::F32, shape)?;
        let v: Vec<f32> = t
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(
                self.field_error(name, format!("entry {i} is {}, not a finite number", v[i]))
            );
        }
        Ok(v)
    }

    /// A u32 tensor whose shape matches `shape`.
    pub fn u32(&self, name: &str, shape: &[Option<usize>]) -> Result<Vec<u32>, TensorError> {
        let t = self.raw(name, Dtype::U32, shape)?;
        Ok(t.data()
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    /// An i32 tensor whose shape matches `shape`.
    pub fn i32(&self, name: &str, shape: &[Option<usize>]) -> Result<Vec<i32>, TensorError> {
        let t = self.raw(name, Dtype::I32, shape)?;
        Ok(t.data()
            .chunks_exact(4)
            .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_content_same_bytes() {
        let write = || {
            let mut w = TensorWriter::new();
            w.f32("a", &[2], &[1.0, 2.0]).u32("b", &[1], &[3]);
            for k in [
                "format",
                "version",
                "name",
                "hash",
                "provenance",
                "sh",
                "x",
                "y",
            ] {
                w.meta(k, format!("value of {k}"));
            }
            w.to_bytes()
        };
        let first = write();
        // Each writer's hash map has its own random order.
        for _ in 0..20 {
            assert!(write() == first, "the bytes depend on hash-map order");
        }
        let r = TensorReader::new(Path::new("x"), &first).unwrap();
        assert_eq!(r.meta("hash").unwrap(), "value of hash");
        assert_eq!(r.f32("a", &[Some(2)]).unwrap(), vec![1.0, 2.0]);
    }

    #[test]
    fn round_trip_and_field_errors() {
        let mut w = TensorWriter::new();
        w.f32("a", &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
            .u32("b", &[2], &[7, 8])
            .i32("c", &[1], &[-1])
            .meta("format", "test");
        let bytes = w.to_bytes();
        let p = Path::new("x.safetensors");
        let r = TensorReader::new(p, &bytes).unwrap();
        assert_eq!(r.f32("a", &[Some(2), None]).unwrap()[5], 6.0);
        assert_eq!(r.u32("b", &[Some(2)]).unwrap(), vec![7, 8]);
        assert_eq!(r.i32("c", &[None]).unwrap(), vec![-1]);
        assert_eq!(r.meta("format").unwrap(), "test");
        let e = r.f32("a", &[Some(3), None]).unwrap_err().to_string();
        assert_eq!(
            e,
            "x.safetensors: field `a` has shape [2, 3], expected [3, any]"
        );
        let e = r.f32("b", &[None]).unwrap_err().to_string();
        assert!(e.contains("field `b` has dtype U32"), "{e}");
        assert!(
            r.f32("zz", &[None])
                .unwrap_err()
                .to_string()
                .contains("`zz` is missing")
        );
        assert!(TensorReader::new(p, b"garbage").is_err());
    }

    #[test]
    fn non_finite_values_are_named() {
        let mut w = TensorWriter::new();
        w.f32("v", &[2], &[1.0, f32::NAN]);
        let bytes = w.to_bytes();
        let r = TensorReader::new(Path::new("m"), &bytes).unwrap();
        let e = r.f32("v", &[None]).unwrap_err().to_string();
        assert_eq!(e, "m: field `v` entry 1 is NaN, not a finite number");
    }
}
