//! Writing a database file from its owned [`Contents`] (layout in [`super::format`]).

use super::format::{align_up, prefix, DType, SectionEntry, ALIGN, PREFIX};
use super::header::Header;
use crate::matching::matcher::{MatchData, MatchParts};
use crate::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Everything a database holds, owned. `header.counts` must describe the arrays;
/// `header.sections` is filled in by [`write`].
#[derive(Debug, Clone)]
pub struct Contents {
    pub header: Header,
    pub codes: Vec<u32>,
    pub clips: Vec<u32>,
    pub has_step: Vec<u8>,
    pub audio_windows: Vec<u32>,
    pub audio_features: Option<Vec<f32>>,
    pub sentences: Vec<u32>,
    pub sentence_embeddings: Vec<f32>,
    pub first_frames: Vec<u32>,
    pub phase: Vec<f32>,
    pub velocity_first: Option<Vec<f32>>,
    pub velocity_last: Option<Vec<f32>>,
    pub signatures: Vec<f32>,
    pub pose_order: Vec<u16>,
    pub frequency: Vec<f32>,
    pub joint_heights: Vec<f32>,
}

impl Contents {
    /// The matcher's view of these arrays.
    pub fn parts(&self) -> MatchParts<'_> {
        let c = &self.header.counts;
        MatchParts {
            codebook_size: c.codebook_size,
            window: c.window,
            codes: &self.codes,
            clips: &self.clips,
            has_step: &self.has_step,
            audio_windows: &self.audio_windows,
            audio_features: self.audio_features.as_deref(),
            audio_feature_dim: c.audio_feature_dim,
            sentences: &self.sentences,
            sentence_embeddings: &self.sentence_embeddings,
            text_dim: c.text_dim,
            first_frames: &self.first_frames,
            phase: &self.phase,
            velocity_first: self.velocity_first.as_deref(),
            velocity_last: self.velocity_last.as_deref(),
            velocity_dim: c.velocity_dim,
            signatures: &self.signatures,
            signature_dim: c.signature_dim,
            pose_order: &self.pose_order,
            frequency: &self.frequency,
            joint_heights: &self.joint_heights,
            joints: c.joints,
        }
    }
}

/// A section's bytes, little-endian.
enum Data<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
    U32(&'a [u32]),
    F32(&'a [f32]),
}

impl Data<'_> {
    fn dtype(&self) -> DType {
        match self {
            Data::U8(_) => DType::U8,
            Data::U16(_) => DType::U16,
            Data::U32(_) => DType::U32,
            Data::F32(_) => DType::F32,
        }
    }
    fn len(&self) -> usize {
        match self {
            Data::U8(v) => v.len(),
            Data::U16(v) => v.len(),
            Data::U32(v) => v.len(),
            Data::F32(v) => v.len(),
        }
    }
    fn write_to(&self, out: &mut impl Write) -> std::io::Result<()> {
        const CHUNK: usize = 4096;
        let mut buf = Vec::with_capacity(CHUNK * 4);
        macro_rules! put {
            ($v:expr) => {
                for chunk in $v.chunks(CHUNK) {
                    buf.clear();
                    for x in chunk {
                        buf.extend_from_slice(&x.to_le_bytes());
                    }
                    out.write_all(&buf)?;
                }
            };
        }
        match self {
            Data::U8(v) => out.write_all(v)?,
            Data::U16(v) => put!(v),
            Data::U32(v) => put!(v),
            Data::F32(v) => put!(v),
        }
        Ok(())
    }
}

/// The sections in file order. Optional ones are left out when absent.
fn sections(c: &Contents) -> Vec<(&'static str, Data<'_>)> {
    let mut s = vec![
        ("codes", Data::U32(&c.codes)),
        ("clips", Data::U32(&c.clips)),
        ("has_step", Data::U8(&c.has_step)),
        ("audio_windows", Data::U32(&c.audio_windows)),
        ("sentences", Data::U32(&c.sentences)),
        ("sentence_embeddings", Data::F32(&c.sentence_embeddings)),
        ("first_frames", Data::U32(&c.first_frames)),
        ("phase", Data::F32(&c.phase)),
        ("signatures", Data::F32(&c.signatures)),
        ("pose_order", Data::U16(&c.pose_order)),
        ("frequency", Data::F32(&c.frequency)),
        ("joint_heights", Data::F32(&c.joint_heights)),
    ];
    if let Some(v) = &c.audio_features {
        s.push(("audio_features", Data::F32(v)));
    }
    if let (Some(first), Some(last)) = (&c.velocity_first, &c.velocity_last) {
        s.push(("velocity_first", Data::F32(first)));
        s.push(("velocity_last", Data::F32(last)));
    }
    s
}

/// A writer that keeps the CRC-32 of everything written through it.
struct Crc<W: Write> {
    inner: W,
    hasher: crc32fast::Hasher,
}

impl<W: Write> Write for Crc<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// The header JSON (padded with spaces) and the section table, with the data starting at a
/// multiple of [`ALIGN`] right after the header. Offsets depend on the header's length and the
/// header holds the offsets, so this iterates until the two agree (two rounds in practice).
fn layout(header: &Header, data: &[(&'static str, Data<'_>)]) -> Result<(Vec<u8>, Header)> {
    let mut header = header.clone();
    let mut start = align_up(PREFIX + 1024);
    loop {
        let mut offset = start;
        header.sections = data
            .iter()
            .map(|(name, d)| {
                let entry = SectionEntry {
                    name: (*name).to_string(),
                    dtype: d.dtype(),
                    offset: offset as u64,
                    len: d.len() as u64,
                };
                offset = align_up(offset + entry.bytes() as usize);
                entry
            })
            .collect();
        let mut json = serde_json::to_vec(&header)
            .map_err(|e| Error::Internal(format!("database header to JSON: {e}")))?;
        let needed = align_up(PREFIX + json.len());
        if needed <= start {
            json.resize(start - PREFIX, b' ');
            return Ok((json, header));
        }
        start = needed;
    }
}

/// Writes `contents` to `path` (through a temporary file beside it, renamed at the end, so a
/// failed write leaves no half file). The arrays are checked with [`MatchData::new`] first.
pub fn write(contents: &Contents, path: &Path) -> Result<()> {
    let data = MatchData::new(contents.parts())?;
    let c = &contents.header.counts;
    let said = (c.positions, c.frames, c.sentences);
    let found = (data.positions(), data.frame_count(), data.sentence_count());
    if said != found {
        return Err(Error::Internal(format!(
            "database header counts (positions, frames, sentences) {said:?}, the arrays hold {found:?}"
        )));
    }
    let data = sections(contents);
    let (json, _) = layout(&contents.header, &data)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let io = |e| Error::io(path, e);
    let tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    let mut out = Crc {
        inner: std::io::BufWriter::with_capacity(1 << 20, tmp.as_file()),
        hasher: crc32fast::Hasher::new(),
    };
    out.write_all(&prefix(json.len())).map_err(io)?;
    out.write_all(&json).map_err(io)?;
    let mut at = PREFIX + json.len();
    for (_, d) in &data {
        d.write_to(&mut out).map_err(io)?;
        at += d.len() * d.dtype().size();
        let pad = align_up(at) - at;
        out.write_all(&[0u8; ALIGN][..pad]).map_err(io)?;
        at += pad;
    }
    let crc = out.hasher.clone().finalize();
    out.inner.write_all(&crc.to_le_bytes()).map_err(io)?;
    out.inner.flush().map_err(io)?;
    drop(out);
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}
