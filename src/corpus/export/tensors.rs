//! Writing the safetensors file: little-endian F32 and I64 tensors, string metadata.

pub use crate::models::tensor::{Data, Tensor};
use crate::{Error, Result};
use safetensors::{Dtype, View};
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

impl View for &Tensor {
    fn dtype(&self) -> Dtype {
        match self.data {
            Data::F32(_) => Dtype::F32,
            Data::I64(_) => Dtype::I64,
        }
    }

    fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// The bytes, little-endian, made when the writer asks for them (one tensor at a time).
    fn data(&self) -> Cow<'_, [u8]> {
        Cow::Owned(match &self.data {
            Data::F32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        })
    }

    fn data_len(&self) -> usize {
        self.len()
            * match self.data {
                Data::F32(_) => 4,
                Data::I64(_) => 8,
            }
    }
}

/// Writes `tensors` and `metadata` to `path` (through a temporary file beside it, so that a
/// failed export leaves no half-written file). The header's keys are then sorted in place, so
/// that the same input gives the same bytes (the crate writes metadata in hash-map order).
pub fn write(
    path: &Path,
    tensors: &[(&str, Tensor)],
    metadata: HashMap<String, String>,
) -> Result<()> {
    for (name, t) in tensors {
        let elements: usize = t.shape.iter().product();
        if elements != t.len() {
            return Err(Error::Internal(format!(
                "tensor {name}: shape {:?} but {} elements",
                t.shape,
                t.len()
            )));
        }
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    safetensors::serialize_to_file(
        tensors.iter().map(|(name, t)| (*name, t)),
        Some(metadata),
        path,
    )
    .map_err(|e| match e {
        safetensors::SafeTensorError::IoError(io) => Error::io(path, io),
        other => Error::Internal(format!("{}: writing safetensors: {other}", path.display())),
    })?;
    sort_header(path)?;
    readable_by_all(path)
}

/// The crate writes through a private (0600) temporary file; an export is a shareable artefact.
#[cfg(unix)]
fn readable_by_all(path: &Path) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o644))
        .map_err(|e| Error::io(path, e))
}

#[cfg(not(unix))]
fn readable_by_all(_path: &Path) -> Result<()> {
    Ok(())
}

/// Rewrites the JSON header with sorted keys, padded with spaces to its old length (the same
/// entries serialise to the same length, whatever their order).
fn sort_header(path: &Path) -> Result<()> {
    use serde_json::value::{to_raw_value, RawValue};
    use std::collections::BTreeMap;
    use std::io::{Read, Seek, SeekFrom, Write};

    let io = |e| Error::io(path, e);
    let bad =
        |what: String| Error::Internal(format!("{}: safetensors header: {what}", path.display()));
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .map_err(io)?;
    let mut len = [0u8; 8];
    file.read_exact(&mut len).map_err(io)?;
    let len = usize::try_from(u64::from_le_bytes(len)).map_err(|e| bad(e.to_string()))?;
    let mut header = vec![0u8; len];
    file.read_exact(&mut header).map_err(io)?;
    let text = std::str::from_utf8(&header).map_err(|e| bad(e.to_string()))?;
    let mut entries: BTreeMap<String, Box<RawValue>> =
        serde_json::from_str(text.trim_end()).map_err(|e| bad(e.to_string()))?;
    if let Some(meta) = entries.get("__metadata__") {
        let sorted: BTreeMap<String, String> =
            serde_json::from_str(meta.get()).map_err(|e| bad(e.to_string()))?;
        let raw = to_raw_value(&sorted).map_err(|e| bad(e.to_string()))?;
        entries.insert("__metadata__".into(), raw);
    }
    let mut sorted = serde_json::to_string(&entries)
        .map_err(|e| bad(e.to_string()))?
        .into_bytes();
    if sorted.len() > len {
        return Err(bad(format!(
            "sorted header is {} bytes, not {len}",
            sorted.len()
        )));
    }
    sorted.resize(len, b' ');
    file.seek(SeekFrom::Start(8)).map_err(io)?;
    file.write_all(&sorted).map_err(io)?;
    file.sync_all().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/t.safetensors");
        let tensors = [
            (
                "a",
                Tensor::f32(vec![2, 2], vec![1.0, -2.5, 3.0, 0.125]).unwrap(),
            ),
            ("b", Tensor::i64(vec![3], vec![0, -1, i64::MAX]).unwrap()),
            ("c", Tensor::i64(vec![0, 3], vec![]).unwrap()),
        ];
        let meta = HashMap::from([("format".to_string(), "x".to_string())]);
        write(&path, &tensors, meta).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        let a = st.tensor("a").unwrap();
        assert_eq!((a.dtype(), a.shape()), (Dtype::F32, &[2usize, 2][..]));
        assert_eq!(&a.data()[4..8], &(-2.5f32).to_le_bytes());
        let b = st.tensor("b").unwrap();
        assert_eq!(&b.data()[16..24], &i64::MAX.to_le_bytes());
        assert_eq!(st.tensor("c").unwrap().shape(), [0, 3]);
        let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
        assert_eq!(header.metadata().as_ref().unwrap()["format"], "x");
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let text = std::str::from_utf8(&bytes[8..8 + n]).unwrap();
        assert!(
            text.starts_with(r#"{"__metadata__":{"format":"x"},"a":"#),
            "{text}"
        );
    }

    #[test]
    fn same_input_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let meta: HashMap<String, String> = (0..20)
            .map(|i| (format!("key{i}"), format!("value {i}")))
            .collect();
        let tensors = [("x", Tensor::f32(vec![1], vec![1.0]).unwrap())];
        let mut files = Vec::new();
        for k in 0..3 {
            // A new map each time: a new hash seed, a new iteration order.
            let path = dir.path().join(format!("{k}"));
            write(&path, &tensors, meta.clone().into_iter().collect()).unwrap();
            files.push(std::fs::read(&path).unwrap());
        }
        assert!(files.windows(2).all(|w| w[0] == w[1]));
    }

    #[test]
    fn shape_mismatch_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        // The fields are public, so a tensor can disagree with its shape; `write` checks.
        let t = [(
            "a",
            Tensor {
                shape: vec![3],
                data: Data::F32(vec![1.0]),
            },
        )];
        assert!(write(&dir.path().join("t"), &t, HashMap::new()).is_err());
    }
}
