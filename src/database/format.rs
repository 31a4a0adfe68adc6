//! The database file layout (little-endian throughout):
//!
//! ```text
//! 0   8 bytes  magic "QPGDB\0\r\n"
//! 8   u32      format version (FORMAT_VERSION)
//! 12  u32      0 (reserved)
//! 16  u64      header length H (bytes of UTF-8 JSON, a `Header`)
//! 24  8 bytes  0 (reserved)
//! 32  H bytes  the header JSON
//!     …        sections, each starting at a multiple of ALIGN (zero padding between)
//! end−4 u32    CRC-32 (IEEE) of every byte before it
//! ```
//!
//! Sections are 64-byte aligned so that the f32/u32/u16 arrays can be borrowed in place from a
//! memory map (whose base is page-aligned). The checksum is CRC-32 rather than SHA-256 because it
//! is verified at every load: at several GB/s a 4-hour database (a few hundred MB) still loads in
//! well under a second. It guards against corruption, not tampering.

use super::header::Header;
use crate::{Error, Result};

pub const MAGIC: [u8; 8] = *b"QPGDB\0\r\n";
pub const FORMAT_VERSION: u32 = 1;
/// Bytes before the header JSON.
pub const PREFIX: usize = 32;
/// Bytes of the trailing checksum.
pub const TRAILER: usize = 4;
/// Alignment of every section.
pub const ALIGN: usize = 64;

/// The element type of a section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DType {
    U8,
    U16,
    U32,
    F32,
}

impl DType {
    pub fn name(self) -> &'static str {
        match self {
            DType::U8 => "u8",
            DType::U16 => "u16",
            DType::U32 => "u32",
            DType::F32 => "f32",
        }
    }

    pub fn size(self) -> usize {
        match self {
            DType::U8 => 1,
            DType::U16 => 2,
            DType::U32 | DType::F32 => 4,
        }
    }
}

/// Where one section lies: `len` elements of `dtype` from byte `offset`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SectionEntry {
    pub name: String,
    pub dtype: DType,
    pub offset: u64,
    pub len: u64,
}

impl SectionEntry {
    pub fn bytes(&self) -> u64 {
        self.len * self.dtype.size() as u64
    }
}

/// Rounds `n` up to a multiple of [`ALIGN`].
pub fn align_up(n: usize) -> usize {
    n.div_ceil(ALIGN) * ALIGN
}

pub fn checksum(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(bytes);
    h.finalize()
}

/// The fixed prefix for a header of `header_len` bytes.
pub fn prefix(header_len: usize) -> [u8; PREFIX] {
    let mut p = [0u8; PREFIX];
    p[..8].copy_from_slice(&MAGIC);
    p[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    p[16..24].copy_from_slice(&(header_len as u64).to_le_bytes());
    p
}

fn corrupt(what: &str, message: impl Into<String>) -> Error {
    Error::mismatch(what, message)
}

/// Checks magic, version, length and checksum of a whole file's bytes and parses its header.
/// `what` names the file in errors. Never panics on malformed input.
pub fn parse(what: &str, bytes: &[u8]) -> Result<Header> {
    if bytes.len() < PREFIX + TRAILER || bytes[..8] != MAGIC {
        return Err(corrupt(
            what,
            "not a qpgesture database (bad magic or too short)",
        ));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != FORMAT_VERSION {
        return Err(corrupt(
            what,
            format!("database format version {version}, this build reads {FORMAT_VERSION} (rebuild it with `qpgesture build-db`)"),
        ));
    }
    let body = bytes.len() - TRAILER;
    let mut stored = [0u8; 4];
    stored.copy_from_slice(&bytes[body..]);
    let stored = u32::from_le_bytes(stored);
    let actual = checksum(&bytes[..body]);
    if stored != actual {
        return Err(corrupt(
            what,
            format!("checksum mismatch (stored {stored:08x}, computed {actual:08x}): the file is damaged or truncated"),
        ));
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[16..24]);
    let header_len = usize::try_from(u64::from_le_bytes(len))
        .ok()
        .filter(|&h| h <= body - PREFIX)
        .ok_or_else(|| corrupt(what, "header length beyond the end of the file"))?;
    let header: Header = serde_json::from_slice(&bytes[PREFIX..PREFIX + header_len])
        .map_err(|e| corrupt(what, format!("header is not valid JSON: {e}")))?;
    let data_start = PREFIX + header_len;
    for s in &header.sections {
        let end = s.offset.checked_add(s.bytes());
        let ok = usize::try_from(s.offset).is_ok_and(|o| o >= data_start && o % ALIGN == 0)
            && end.is_some_and(|e| e <= body as u64);
        if !ok {
            return Err(corrupt(
                what,
                format!("section {} lies outside the file or is misaligned", s.name),
            ));
        }
    }
    Ok(header)
}

/// The element types of a section: plain old data (`bytemuck::Pod`: no padding, and every bit
/// pattern a valid value, which the unsafe `Pod` impls promise), tagged with their [`DType`].
/// Implemented for u8, u16, u32 and f32.
pub trait Plain: bytemuck::Pod {
    const DTYPE: DType;
}
impl Plain for u8 {
    const DTYPE: DType = DType::U8;
}
impl Plain for u16 {
    const DTYPE: DType = DType::U16;
}
impl Plain for u32 {
    const DTYPE: DType = DType::U32;
}
impl Plain for f32 {
    const DTYPE: DType = DType::F32;
}

/// Borrows `bytes` as a slice of `T` in place (`bytemuck` checks length and alignment).
///
/// Fails (never panics) when the length is not a multiple of `T`'s size or the start is not
/// aligned for `T`. The file is little-endian; on a big-endian machine this refuses.
pub fn cast<T: Plain>(bytes: &[u8]) -> Result<&[T]> {
    if cfg!(target_endian = "big") {
        return Err(Error::Unavailable(
            "databases are little-endian; this machine is big-endian".into(),
        ));
    }
    bytemuck::try_cast_slice(bytes).map_err(|e| {
        Error::Internal(format!(
            "section of {} bytes at a misaligned address for {}-byte elements ({e})",
            bytes.len(),
            std::mem::size_of::<T>()
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[repr(align(64))]
    struct Aligned([u8; 16]);

    #[test]
    fn cast_checks_length_and_alignment() {
        let mut buf = Aligned([0; 16]);
        for (i, w) in [1u32, 2, 3, 4].iter().enumerate() {
            buf.0[4 * i..4 * i + 4].copy_from_slice(&w.to_le_bytes());
        }
        let bytes = &buf.0[..];
        assert_eq!(cast::<u32>(bytes).ok(), Some(&[1u32, 2, 3, 4][..]));
        assert!(cast::<u32>(&bytes[1..5]).is_err());
        assert!(cast::<u32>(&bytes[..6]).is_err());
        assert_eq!(cast::<u16>(&bytes[..4]).ok(), Some(&[1u16, 0][..]));
    }

    #[test]
    fn align_up_rounds_to_64() {
        assert_eq!(align_up(0), 0);
        assert_eq!(align_up(1), 64);
        assert_eq!(align_up(64), 64);
        assert_eq!(align_up(65), 128);
    }
}
