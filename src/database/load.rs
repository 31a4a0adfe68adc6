//! Opening a database file: memory-mapped, checked once, handing out [`MatchParts`] that borrow
//! the map in place (no copy; a 4-hour database opens in well under a second, the checksum pass
//! and building the matcher's index, about 0.15 s, being the main costs). [`Database::from_bytes`] does the same from bytes in memory (one copy,
//! into aligned words), for a database embedded in the binary.

use super::format::{cast, parse, Plain, SectionEntry};
use super::header::{Header, FORMAT_NAME};
use crate::matching::matcher::{MatchData, MatchIndex, MatchParts};
use crate::models::{ModelSet, Role};
use crate::motion::{bvh, Motion, Pose, Skeleton};
use crate::{Error, Result};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A section's byte range in the map.
#[derive(Debug, Clone)]
struct Span(Range<usize>);

#[derive(Debug)]
struct Spans {
    codes: Span,
    clips: Span,
    has_step: Span,
    audio_windows: Span,
    audio_features: Option<Span>,
    sentences: Span,
    sentence_embeddings: Span,
    first_frames: Span,
    phase: Span,
    velocity_first: Option<Span>,
    velocity_last: Option<Span>,
    signatures: Span,
    pose_order: Span,
    frequency: Span,
    joint_heights: Span,
}

/// The bytes of an open database: a read-only memory map, or an aligned copy in memory (for a
/// database that comes as bytes, such as one embedded in the binary).
#[derive(Debug)]
enum Storage {
    Map(memmap2::Mmap),
    /// The file's bytes in u32 words (so 4-byte aligned), `len` bytes of them used.
    Owned {
        words: Vec<u32>,
        len: usize,
    },
}

impl Storage {
    fn bytes(&self) -> &[u8] {
        match self {
            Storage::Map(m) => m,
            Storage::Owned { words, len } => {
                let all: &[u8] = bytemuck::cast_slice(words);
                &all[..(*len).min(all.len())]
            }
        }
    }
}

/// An open database.
#[derive(Debug)]
pub struct Database {
    path: PathBuf,
    map: Storage,
    header: Header,
    spans: Spans,
    /// The matcher's precomputed index (sliding audio, compact text), built from the map at
    /// open; `None` only while opening.
    index: Option<MatchIndex>,
}

impl Database {
    /// Maps `path`, verifies magic, version and checksum, and checks every section against the
    /// header's counts and the matcher's rules ([`MatchData::new`]). Errors, never panics, on a
    /// damaged, truncated or foreign file.
    pub fn open(path: impl AsRef<Path>) -> Result<Database> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => {
                Error::NotFound(format!("{}: no such database", path.display()))
            }
            _ => Error::io(path, e),
        })?;
        // SAFETY: the map is read-only and private to this process. Memory-mapping is unsafe
        // because another process could change the file underneath; a database is written once
        // (through a temporary file renamed into place), never modified in place, which is
        // what this relies on.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
        Database::from_storage(path, Storage::Map(map))
    }

    /// A database from its bytes (copied once into aligned memory); `name` stands for the path
    /// in messages. The same checks as [`open`](Self::open).
    pub fn from_bytes(name: impl AsRef<Path>, bytes: &[u8]) -> Result<Database> {
        let mut words = vec![0u32; bytes.len().div_ceil(4)];
        for (w, chunk) in words.iter_mut().zip(bytes.chunks(4)) {
            let mut b = [0u8; 4];
            b[..chunk.len()].copy_from_slice(chunk);
            *w = u32::from_ne_bytes(b);
        }
        let storage = Storage::Owned {
            words,
            len: bytes.len(),
        };
        Database::from_storage(name.as_ref(), storage)
    }

    fn from_storage(path: &Path, map: Storage) -> Result<Database> {
        let what = path.display().to_string();
        let header = parse(&what, map.bytes())?;
        if header.format != FORMAT_NAME {
            return Err(Error::mismatch(
                &what,
                format!("format {:?}, expected {FORMAT_NAME:?}", header.format),
            ));
        }
        header
            .settings
            .check()
            .map_err(|e| Error::mismatch(&what, e.to_string()))?;
        if header.settings.window() != header.counts.window {
            return Err(Error::mismatch(
                &what,
                format!(
                    "its settings give audio windows of {} samples, its counts {}",
                    header.settings.window(),
                    header.counts.window
                ),
            ));
        }
        let spans = spans(&what, &header)?;
        let mut db = Database {
            path: path.to_path_buf(),
            map,
            header,
            spans,
            index: None,
        };
        // Every slice is cast once here, so `parts` cannot fail later.
        db.try_parts()?;
        let data = db
            .match_data()
            .map_err(|e| Error::mismatch(&what, e.to_string()))?;
        let c = &db.header.counts;
        let said = (c.positions, c.frames, c.sentences);
        let found = (data.positions(), data.frame_count(), data.sentence_count());
        if said != found {
            return Err(Error::mismatch(
                &what,
                format!("the header counts (positions, frames, sentences) {said:?}, the sections hold {found:?}"),
            ));
        }
        let index = MatchIndex::build(&data).map_err(|e| Error::mismatch(&what, e.to_string()))?;
        db.index = Some(index);
        Ok(db)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The size of the file in bytes.
    pub fn file_size(&self) -> usize {
        self.map.bytes().len()
    }

    /// The matcher's view, borrowed from the map.
    pub fn parts(&self) -> MatchParts<'_> {
        // Checked by `open`; `unwrap_or_else` keeps this panic-free regardless.
        self.try_parts().unwrap_or_else(|_| self.empty_parts())
    }

    /// The checked matcher view ([`MatchData::new`], O(positions + codes²)) with the index built
    /// at open, which makes a step several times faster without changing its choice.
    pub fn match_data(&self) -> Result<MatchData<'_>> {
        let data = MatchData::new(self.try_parts()?)?;
        Ok(match &self.index {
            // Built from these very sections at open, and the map is read-only.
            Some(index) => data.with_own_index(index),
            None => data,
        })
    }

    /// The skeleton and the corpus mean pose (the header's one-frame BVH).
    pub fn skeleton(&self) -> Result<(Skeleton, Pose)> {
        let (motion, _) = bvh::parse(&self.header.skeleton_bvh, &self.path)?;
        let Motion {
            skeleton, frames, ..
        } = motion;
        let pose = frames.into_iter().next().ok_or_else(|| {
            Error::mismatch(
                self.path.display().to_string(),
                "skeleton BVH without a frame",
            )
        })?;
        Ok((skeleton, pose))
    }

    /// Refuses a model set other than the one the database was built with, naming the first
    /// model whose card's sha256 differs.
    pub fn check_models(&self, models: &ModelSet) -> Result<()> {
        let cards = [
            (Role::AudioQuantizer, models.audio.model().card()),
            (Role::TextEncoder, models.text.model().card()),
            (Role::VqvaeEncoder, models.vqvae_encoder.model().card()),
            (Role::VqvaeDecoder, models.vqvae_decoder.model().card()),
            (Role::PhaseEncoder, models.phase.model().card()),
        ];
        for (role, card) in cards {
            let built = self.header.models.iter().find(|m| m.role == role.as_str());
            match built {
                Some(m) if m.sha256.eq_ignore_ascii_case(&card.card.sha256) => {}
                Some(m) => {
                    return Err(Error::mismatch(
                        role.as_str(),
                        format!(
                            "the database {} was built with {} {} (sha256 {}), these models have {} {} (sha256 {})",
                            self.path.display(),
                            m.name,
                            m.version,
                            m.sha256,
                            card.card.name,
                            card.card.version,
                            card.card.sha256
                        ),
                    ))
                }
                None => {
                    return Err(Error::mismatch(
                        role.as_str(),
                        format!("the database {} names no such model", self.path.display()),
                    ))
                }
            }
        }
        Ok(())
    }

    fn slice<T: Plain>(&self, span: &Span) -> Result<&[T]> {
        let bytes = self
            .map
            .bytes()
            .get(span.0.clone())
            .ok_or_else(|| Error::Internal("section outside the map".into()))?;
        cast(bytes)
    }

    fn opt<T: Plain>(&self, span: &Option<Span>) -> Result<Option<&[T]>> {
        span.as_ref().map(|s| self.slice(s)).transpose()
    }

    fn try_parts(&self) -> Result<MatchParts<'_>> {
        let c = &self.header.counts;
        let s = &self.spans;
        Ok(MatchParts {
            codebook_size: c.codebook_size,
            window: c.window,
            codes: self.slice(&s.codes)?,
            clips: self.slice(&s.clips)?,
            has_step: self.slice(&s.has_step)?,
            audio_windows: self.slice(&s.audio_windows)?,
            audio_features: self.opt(&s.audio_features)?,
            audio_feature_dim: c.audio_feature_dim,
            sentences: self.slice(&s.sentences)?,
            sentence_embeddings: self.slice(&s.sentence_embeddings)?,
            text_dim: c.text_dim,
            first_frames: self.slice(&s.first_frames)?,
            phase: self.slice(&s.phase)?,
            velocity_first: self.opt(&s.velocity_first)?,
            velocity_last: self.opt(&s.velocity_last)?,
            velocity_dim: c.velocity_dim,
            signatures: self.slice(&s.signatures)?,
            signature_dim: c.signature_dim,
            pose_order: self.slice(&s.pose_order)?,
            frequency: self.slice(&s.frequency)?,
            joint_heights: self.slice(&s.joint_heights)?,
            joints: c.joints,
        })
    }

    fn empty_parts(&self) -> MatchParts<'_> {
        MatchParts {
            codebook_size: 0,
            window: 0,
            codes: &[],
            clips: &[],
            has_step: &[],
            audio_windows: &[],
            audio_features: None,
            audio_feature_dim: 0,
            sentences: &[],
            sentence_embeddings: &[],
            text_dim: 0,
            first_frames: &[],
            phase: &[],
            velocity_first: None,
            velocity_last: None,
            velocity_dim: 0,
            signatures: &[],
            signature_dim: 0,
            pose_order: &[],
            frequency: &[],
            joint_heights: &[],
            joints: 0,
        }
    }
}

/// The byte ranges of the sections, by name, with their element types checked.
fn spans(what: &str, header: &Header) -> Result<Spans> {
    let find = |name: &str| header.sections.iter().find(|s| s.name == name);
    fn span<T: Plain>(what: &str, name: &str, s: Option<&SectionEntry>) -> Result<Option<Span>> {
        let Some(s) = s else { return Ok(None) };
        if s.dtype != T::DTYPE {
            return Err(Error::mismatch(
                what,
                format!("section {name} is {:?}, expected {:?}", s.dtype, T::DTYPE),
            ));
        }
        // `parse` checked that offset + bytes lies inside the file.
        let start = s.offset as usize;
        Ok(Some(Span(start..start + s.bytes() as usize)))
    }
    let need = |s: Option<Span>, name: &str| {
        s.ok_or_else(|| Error::mismatch(what, format!("no section {name}")))
    };
    macro_rules! required {
        ($t:ty, $name:literal) => {
            need(span::<$t>(what, $name, find($name))?, $name)?
        };
    }
    macro_rules! optional {
        ($t:ty, $name:literal) => {
            span::<$t>(what, $name, find($name))?
        };
    }
    Ok(Spans {
        codes: required!(u32, "codes"),
        clips: required!(u32, "clips"),
        has_step: required!(u8, "has_step"),
        audio_windows: required!(u32, "audio_windows"),
        audio_features: optional!(f32, "audio_features"),
        sentences: required!(u32, "sentences"),
        sentence_embeddings: required!(f32, "sentence_embeddings"),
        first_frames: required!(u32, "first_frames"),
        phase: required!(f32, "phase"),
        velocity_first: optional!(f32, "velocity_first"),
        velocity_last: optional!(f32, "velocity_last"),
        signatures: required!(f32, "signatures"),
        pose_order: required!(u16, "pose_order"),
        frequency: required!(f32, "frequency"),
        joint_heights: required!(f32, "joint_heights"),
    })
}
