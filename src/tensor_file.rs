//! Reading and writing the project's safetensors files: named f32/i64 tensors plus string metadata.
//! One error type with readable messages serves every file the project loads (datasets, weights).

use safetensors::tensor::{Dtype, TensorView};
use safetensors::SafeTensors;
use std::collections::HashMap;

#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("not a valid safetensors file ({0}); is it truncated or of another format?")]
    Format(String),
    #[error("missing tensor `{0}`")]
    MissingTensor(String),
    #[error("missing metadata key `{0}`")]
    MissingMeta(String),
    #[error("tensor `{name}` has shape {got:?}, expected {expected:?}")]
    Shape { name: String, got: Vec<usize>, expected: Vec<usize> },
    #[error("tensor `{name}` has dtype {got}, expected {expected}")]
    Dtype { name: String, got: String, expected: String },
    #[error("metadata `{key}` is invalid: {msg}")]
    BadMeta { key: String, msg: String },
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T> = std::result::Result<T, FileError>;

/// An owned tensor read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Array<T> {
    pub shape: Vec<usize>,
    pub data: Vec<T>,
}

/// A parsed safetensors file.
pub struct TensorFile {
    pub f32s: HashMap<String, Array<f32>>,
    pub i64s: HashMap<String, Array<i64>>,
    pub meta: HashMap<String, String>,
}

impl TensorFile {
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| FileError::Format(e.to_string()))?;
        let st = SafeTensors::deserialize(bytes).map_err(|e| FileError::Format(e.to_string()))?;
        let mut f32s = HashMap::new();
        let mut i64s = HashMap::new();
        for (name, view) in st.tensors() {
            let shape = view.shape().to_vec();
            let raw = view.data();
            // No file this project writes holds NaN or infinity: one that does is corrupt, and
            // would otherwise poison everything computed from it.
            let finite = |data: Vec<f32>, name: String| match data.iter().all(|v| v.is_finite()) {
                true => Ok((name, data)),
                false => Err(FileError::Invalid(format!("tensor `{name}` holds a non-finite value"))),
            };
            match view.dtype() {
                Dtype::F32 => {
                    let (name, data) = finite(raw.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect(), name)?;
                    f32s.insert(name, Array { shape, data });
                }
                Dtype::F16 => {
                    let (name, data) =
                        finite(raw.chunks_exact(2).map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32()).collect(), name)?;
                    f32s.insert(name, Array { shape, data });
                }
                Dtype::I64 => {
                    let data = raw.chunks_exact(8).map(|b| i64::from_le_bytes(b.try_into().unwrap())).collect();
                    i64s.insert(name, Array { shape, data });
                }
                other => return Err(FileError::Dtype { name, got: format!("{other:?}"), expected: "F32, F16 or I64".into() }),
            }
        }
        let meta = header.metadata().clone().unwrap_or_default();
        Ok(Self { f32s, i64s, meta })
    }

    pub fn f32(&self, name: &str) -> Result<&Array<f32>> {
        self.f32s.get(name).ok_or_else(|| FileError::MissingTensor(name.into()))
    }

    /// An f32 tensor whose shape must equal `expected`.
    pub fn f32_shaped(&self, name: &str, expected: &[usize]) -> Result<&Array<f32>> {
        let a = self.f32(name)?;
        if a.shape != expected {
            return Err(FileError::Shape { name: name.into(), got: a.shape.clone(), expected: expected.to_vec() });
        }
        Ok(a)
    }

    pub fn i64(&self, name: &str) -> Result<&Array<i64>> {
        self.i64s.get(name).ok_or_else(|| FileError::MissingTensor(name.into()))
    }

    pub fn meta(&self, key: &str) -> Result<&str> {
        self.meta.get(key).map(|s| s.as_str()).ok_or_else(|| FileError::MissingMeta(key.into()))
    }

    /// Metadata value decoded from JSON.
    pub fn meta_json<T: serde::de::DeserializeOwned>(&self, key: &str) -> Result<T> {
        serde_json::from_str(self.meta(key)?).map_err(|e| FileError::BadMeta { key: key.into(), msg: e.to_string() })
    }
}

/// Builder for a file to write.
#[derive(Default)]
pub struct TensorFileWriter {
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    meta: HashMap<String, String>,
}

impl TensorFileWriter {
    /// A writer holding all that `f` holds (f16 tensors as f32), to write it again with some of it
    /// changed: how the tests make files that are valid but for one field.
    pub fn copy_of(f: &TensorFile) -> Self {
        let mut w = Self::default();
        for (n, a) in &f.f32s {
            w.f32(n, &a.shape, &a.data);
        }
        for (n, a) in &f.i64s {
            w.i64(n, &a.shape, &a.data);
        }
        for (k, v) in &f.meta {
            w.meta(k, v.clone());
        }
        w
    }

    pub fn f32(&mut self, name: &str, shape: &[usize], data: &[f32]) -> &mut Self {
        assert_eq!(shape.iter().product::<usize>(), data.len(), "tensor {name}: shape does not match data");
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensors.push((name.into(), Dtype::F32, shape.to_vec(), bytes));
        self
    }

    /// Store as IEEE half precision (halves the download; read back as f32).
    pub fn f16(&mut self, name: &str, shape: &[usize], data: &[f32]) -> &mut Self {
        assert_eq!(shape.iter().product::<usize>(), data.len(), "tensor {name}: shape does not match data");
        let bytes = data.iter().flat_map(|v| half::f16::from_f32(*v).to_le_bytes()).collect();
        self.tensors.push((name.into(), Dtype::F16, shape.to_vec(), bytes));
        self
    }

    pub fn i64(&mut self, name: &str, shape: &[usize], data: &[i64]) -> &mut Self {
        assert_eq!(shape.iter().product::<usize>(), data.len(), "tensor {name}: shape does not match data");
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensors.push((name.into(), Dtype::I64, shape.to_vec(), bytes));
        self
    }

    pub fn meta(&mut self, key: &str, value: impl Into<String>) -> &mut Self {
        self.meta.insert(key.into(), value.into());
        self
    }

    pub fn meta_json<T: serde::Serialize>(&mut self, key: &str, value: &T) -> &mut Self {
        self.meta(key, serde_json::to_string(value).expect("metadata serialises"))
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let views: Vec<(String, TensorView)> =
            self.tensors.iter().map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).expect("valid tensor view"))).collect();
        let mut bytes = safetensors::serialize(views, Some(self.meta.clone())).expect("safetensors serialisation");
        // safetensors writes the metadata in a HashMap's random order; written again with its keys
        // sorted (serde_json's maps are ordered) the header keeps its length, so identical content
        // gives identical files.
        let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
        let header: serde_json::Value = serde_json::from_slice(bytes[8..8 + n].trim_ascii_end()).expect("safetensors writes JSON");
        let sorted = serde_json::to_vec(&header).expect("JSON serialises");
        assert!(sorted.len() <= n, "a sorted header is no longer");
        bytes[8..8 + sorted.len()].copy_from_slice(&sorted);
        bytes[8 + sorted.len()..8 + n].fill(b' ');
        bytes
    }
}

/// FNV-1a (64 bit): stable across Rust versions and machines, unlike `DefaultHasher`; names files
/// and data in metadata (a policy's decoder, a checkpoint's dataset).
pub fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_content_gives_the_same_bytes() {
        let write = || {
            let mut w = TensorFileWriter::default();
            for k in 0..20 {
                w.meta(&format!("key{k}"), format!("value {k}"));
            }
            w.f32("b", &[2], &[1.0, 2.0]).i64("a", &[1], &[3]);
            w.to_bytes()
        };
        let first = write();
        assert!((0..10).all(|_| write() == first), "metadata written in another order");
        let back = TensorFile::from_bytes(&first).unwrap();
        assert_eq!((back.meta("key7").unwrap(), back.f32("b").unwrap().data.as_slice()), ("value 7", &[1.0, 2.0][..]));
    }

    #[test]
    fn round_trip_with_metadata_and_f16() {
        let mut w = TensorFileWriter::default();
        w.f32("a", &[2, 2], &[1.0, -2.0, 3.5, 0.0]).f16("h", &[3], &[0.1, -65504.0, 1e-6]).i64("i", &[2], &[7, -1]);
        w.meta("k", "v");
        let f = TensorFile::from_bytes(&w.to_bytes()).unwrap();
        assert_eq!(f.f32("a").unwrap().data, vec![1.0, -2.0, 3.5, 0.0]);
        let h = &f.f32("h").unwrap().data;
        assert!((h[0] - 0.1).abs() < 1e-4 && h[1] == -65504.0 && (h[2] - 1e-6).abs() < 1e-7);
        assert_eq!(f.i64("i").unwrap().data, vec![7, -1]);
        assert_eq!(f.meta("k").unwrap(), "v");
        assert!(matches!(f.f32_shaped("a", &[4]), Err(FileError::Shape { .. })));
    }

    #[test]
    fn non_finite_values_are_errors() {
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for half in [false, true] {
                let mut w = TensorFileWriter::default();
                if half {
                    w.f16("w", &[2], &[1.0, bad]);
                } else {
                    w.f32("w", &[2], &[1.0, bad]);
                }
                let e = TensorFile::from_bytes(&w.to_bytes()).err().expect("a non-finite value");
                assert!(e.to_string().contains("`w` holds a non-finite"), "{e}");
            }
        }
    }

    #[test]
    fn truncated_file_is_an_error() {
        let mut w = TensorFileWriter::default();
        w.f32("a", &[4], &[1.0, 2.0, 3.0, 4.0]);
        let bytes = w.to_bytes();
        for cut in [0, 5, bytes.len() / 2, bytes.len() - 1] {
            assert!(TensorFile::from_bytes(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }
}
