//! The matcher's read-only view of a motion database.
//!
//! Everything is a borrowed slice in structure-of-arrays layout, so that a memory-mapped file can
//! hand its sections over without copying. [`MatchData::new`] checks every size and index once,
//! so a step indexes without further checks failing.
//!
//! Velocity for the "no phase" ablation is kept per code position, not per frame: the rotational
//! velocity of the position's first frame and of its last frame, `V` numbers each. That is all
//! the join rule needs (the last emitted frame against a candidate's first frame). For a 4-hour
//! database (about 108,000 positions, 864,000 frames) and the full 135-number velocity this is
//! 2 × 108,000 × 135 × 4 B ≈ 117 MB, against ≈ 467 MB per frame; a builder may store fewer
//! numbers (any `V` up to 135, for example a projection), and leaves both out (`None`) when it
//! does not support the ablation. Only the pages of the two compared candidates are read per step.

use super::audio_index::AudioIndex;
use super::index::MatchIndex;
use super::text_index::TextIndex;
use super::text_store::{self, CompactTextParts};
use super::{CODE_FRAMES, MAX_VELOCITY_DIM, PHASE_DIM, STEP_CODES, STEP_FRAMES};
use crate::{Error, Result};

/// `sentence` value of a position without words around it.
pub const NO_SENTENCE: u32 = u32::MAX;

/// The parts of a [`MatchData`], as the database loader has them. P positions, F frames,
/// C codes, S sentences.
#[derive(Debug, Clone, Copy)]
pub struct MatchParts<'a> {
    /// C: codes are `0..codebook_size` (at most 65,536).
    pub codebook_size: usize,
    /// W: audio symbols per window.
    pub window: usize,
    /// Per position: its code id (P).
    pub codes: &'a [u32],
    /// Per position: its clip (P). Positions of one clip are consecutive.
    pub clips: &'a [u32],
    /// Per position: 1 when positions `p..p+4` lie in p's clip (a full step starts at p), else 0.
    pub has_step: &'a [u8],
    /// Per position: its audio window (P × W).
    pub audio_windows: &'a [u32],
    /// Per position: its continuous audio features (P × `audio_feature_dim`), for the cosine
    /// ablation only.
    pub audio_features: Option<&'a [f32]>,
    pub audio_feature_dim: usize,
    /// Per position: its sentence, or [`NO_SENTENCE`] (P).
    pub sentences: &'a [u32],
    /// Deduplicated sentence embeddings, L2-normalised (S × `text_dim`).
    pub sentence_embeddings: &'a [f32],
    pub text_dim: usize,
    /// Per position: the index of its first frame (P).
    pub first_frames: &'a [u32],
    /// Per frame: the phase manifold (F × 16).
    pub phase: &'a [f32],
    /// Per position: rotational velocity of its first and of its last frame (P × `velocity_dim`
    /// each), for the "no phase" ablation; both or neither.
    pub velocity_first: Option<&'a [f32]>,
    pub velocity_last: Option<&'a [f32]>,
    pub velocity_dim: usize,
    /// Per code: its signature, the mean pose of its decoded motion (C × `signature_dim`).
    pub signatures: &'a [f32],
    pub signature_dim: usize,
    /// Per code c₋₁: every code ordered by signature distance to c₋₁, ties by code id, c₋₁
    /// itself last (C × C; see [`pose_order_table`](super::pose_order_table)). An order rather
    /// than ranks, so that ranks among a restricted set of codes come out in one pass.
    pub pose_order: &'a [u16],
    /// Per code: how often it occurs, as a share of positions (C).
    pub frequency: &'a [f32],
    /// Per code: the height of each joint in its signature pose (C × `joints`), for height
    /// constraints.
    pub joint_heights: &'a [f32],
    pub joints: usize,
}

/// A checked [`MatchParts`]; see there for the fields.
#[derive(Debug, Clone, Copy)]
pub struct MatchData<'a> {
    p: MatchParts<'a>,
    sentence_count: usize,
    frame_count: usize,
    compact_text: Option<CompactTextParts<'a>>,
    audio_index: Option<&'a AudioIndex>,
    text_index: Option<&'a TextIndex>,
}

fn check_len(what: &str, got: usize, rows: usize, width: usize) -> Result<()> {
    match rows.checked_mul(width) {
        Some(want) if want == got => Ok(()),
        _ => Err(Error::mismatch(
            "match data",
            format!("{what}: {got} numbers, expected {rows} × {width}"),
        )),
    }
}

/// Per position: its code, sentence and frames in range, and a full step only inside one clip.
fn check_positions(p: &MatchParts, sentence_count: usize, frame_count: usize) -> Result<()> {
    let (c, n) = (p.codebook_size, p.codes.len());
    for pos in 0..n {
        if p.codes[pos] as usize >= c {
            return Err(bad(format!("position {pos}: code {} of {c}", p.codes[pos])));
        }
        let s = p.sentences[pos];
        if s != NO_SENTENCE && s as usize >= sentence_count {
            return Err(bad(format!(
                "position {pos}: sentence {s} of {sentence_count}"
            )));
        }
        let first = p.first_frames[pos] as usize;
        let frames = if p.has_step[pos] != 0 {
            STEP_FRAMES
        } else {
            CODE_FRAMES
        };
        if first + frames > frame_count {
            return Err(bad(format!(
                "position {pos}: frames {first}..{} of {frame_count}",
                first + frames
            )));
        }
        if p.has_step[pos] != 0 {
            let same_clip = pos + STEP_CODES <= n
                && p.clips[pos..pos + STEP_CODES]
                    .iter()
                    .all(|&k| k == p.clips[pos]);
            if !same_clip {
                return Err(bad(format!(
                    "position {pos} is marked with a full step but its clip ends before"
                )));
            }
        }
    }
    Ok(())
}

fn bad(message: String) -> Error {
    Error::mismatch("match data", message)
}

impl<'a> MatchData<'a> {
    /// Checks sizes, code, clip, sentence and frame indices, and the pose order.
    pub fn new(p: MatchParts<'a>) -> Result<Self> {
        let c = p.codebook_size;
        if c == 0 || c > usize::from(u16::MAX) + 1 {
            return Err(bad(format!("codebook of {c} codes (1 to 65,536)")));
        }
        if p.window == 0 {
            return Err(bad("audio window of width 0".into()));
        }
        let n = p.codes.len();
        if u32::try_from(n).is_err() {
            return Err(bad(format!("{n} positions (at most u32::MAX)")));
        }
        check_len("clips", p.clips.len(), n, 1)?;
        check_len("has_step", p.has_step.len(), n, 1)?;
        check_len("sentences", p.sentences.len(), n, 1)?;
        check_len("first_frames", p.first_frames.len(), n, 1)?;
        check_len("audio_windows", p.audio_windows.len(), n, p.window)?;
        if let Some(features) = p.audio_features {
            if p.audio_feature_dim == 0 {
                return Err(bad("audio features of width 0".into()));
            }
            check_len("audio_features", features.len(), n, p.audio_feature_dim)?;
        }
        if p.text_dim == 0 || !p.sentence_embeddings.len().is_multiple_of(p.text_dim) {
            return Err(bad(format!(
                "{} sentence numbers in rows of {}",
                p.sentence_embeddings.len(),
                p.text_dim
            )));
        }
        let sentence_count = p.sentence_embeddings.len() / p.text_dim;
        if !p.phase.len().is_multiple_of(PHASE_DIM) {
            return Err(bad(format!(
                "{} phase numbers in rows of 16",
                p.phase.len()
            )));
        }
        let frame_count = p.phase.len() / PHASE_DIM;
        match (p.velocity_first, p.velocity_last) {
            (None, None) => {}
            (Some(first), Some(last)) => {
                if p.velocity_dim == 0 || p.velocity_dim > MAX_VELOCITY_DIM {
                    return Err(bad(format!("velocity of {} numbers", p.velocity_dim)));
                }
                check_len("velocity_first", first.len(), n, p.velocity_dim)?;
                check_len("velocity_last", last.len(), n, p.velocity_dim)?;
            }
            _ => {
                return Err(bad(
                    "velocity of first frames and of last frames: both or neither".into(),
                ))
            }
        }
        if p.signature_dim == 0 {
            return Err(bad("signatures of width 0".into()));
        }
        check_len("signatures", p.signatures.len(), c, p.signature_dim)?;
        check_len("pose_order", p.pose_order.len(), c, c)?;
        check_len("frequency", p.frequency.len(), c, 1)?;
        check_len("joint_heights", p.joint_heights.len(), c, p.joints)?;

        check_positions(&p, sentence_count, frame_count)?;
        check_pose_order(p.pose_order, c)?;
        Ok(MatchData {
            p,
            sentence_count,
            frame_count,
            compact_text: None,
            audio_index: None,
            text_index: None,
        })
    }

    /// The same data with the compact (i8) sentences, which the text step then uses for a first
    /// pass; its distances and positions stay exactly those of f32 (see `text.rs`). Checks the
    /// parts against the f32 embeddings once (one pass over them).
    pub fn with_compact_text(self, compact: CompactTextParts<'a>) -> Result<Self> {
        text_store::check(&compact, self.p.sentence_embeddings, self.p.text_dim)?;
        Ok(MatchData {
            compact_text: Some(compact),
            ..self
        })
    }

    pub fn compact_text(&self) -> Option<&CompactTextParts<'a>> {
        self.compact_text.as_ref()
    }

    /// The same data with the sliding audio index, which the audio step then uses (the same
    /// distances and positions, see `sliding.rs`). Checks the index against the windows once.
    pub fn with_audio_index(self, index: &'a AudioIndex) -> Result<Self> {
        index.check(&self)?;
        Ok(MatchData {
            audio_index: Some(index),
            ..self
        })
    }

    pub fn audio_index(&self) -> Option<&'a AudioIndex> {
        self.audio_index
    }

    /// The same data with its positions with words listed by code, which the compact text pass
    /// then uses (the same distances and positions, see `text_index.rs`). Checks it once.
    pub fn with_text_index(self, index: &'a TextIndex) -> Result<Self> {
        index.check(&self)?;
        Ok(MatchData {
            text_index: Some(index),
            ..self
        })
    }

    pub fn text_index(&self) -> Option<&'a TextIndex> {
        self.text_index
    }

    /// All of `index`, unchecked (see `MatchData::with_own_index`).
    pub(super) fn attach(self, index: &'a MatchIndex) -> Self {
        MatchData {
            compact_text: Some(index.text.parts()),
            audio_index: index.audio.as_ref(),
            text_index: Some(&index.text_positions),
            ..self
        }
    }

    pub fn parts(&self) -> &MatchParts<'a> {
        &self.p
    }
    pub fn codebook_size(&self) -> usize {
        self.p.codebook_size
    }
    pub fn positions(&self) -> usize {
        self.p.codes.len()
    }
    pub fn window(&self) -> usize {
        self.p.window
    }
    pub fn sentence_count(&self) -> usize {
        self.sentence_count
    }
    pub fn frame_count(&self) -> usize {
        self.frame_count
    }
    pub fn code(&self, position: usize) -> u32 {
        self.p.codes[position]
    }
    pub fn has_step(&self, position: usize) -> bool {
        self.p.has_step[position] != 0
    }
    /// The 4 codes of the segment starting at `position` (which must have a full step).
    pub fn segment(&self, position: usize) -> [u32; STEP_CODES] {
        std::array::from_fn(|i| self.p.codes[position + i])
    }
    pub fn signature(&self, code: usize) -> &'a [f32] {
        let d = self.p.signature_dim;
        &self.p.signatures[code * d..(code + 1) * d]
    }
    /// The codes ordered by distance to `prev` (`prev` last).
    pub fn pose_order(&self, prev: usize) -> &'a [u16] {
        let c = self.p.codebook_size;
        &self.p.pose_order[prev * c..(prev + 1) * c]
    }
    pub fn phase_frame(&self, frame: usize) -> &'a [f32] {
        &self.p.phase[frame * PHASE_DIM..(frame + 1) * PHASE_DIM]
    }
    pub fn first_frame(&self, position: usize) -> usize {
        self.p.first_frames[position] as usize
    }
    pub fn has_velocity(&self) -> bool {
        self.p.velocity_first.is_some()
    }
    pub fn velocity_first(&self, position: usize) -> Option<&'a [f32]> {
        let d = self.p.velocity_dim;
        self.p
            .velocity_first
            .map(|v| &v[position * d..(position + 1) * d])
    }
    pub fn velocity_last(&self, position: usize) -> Option<&'a [f32]> {
        let d = self.p.velocity_dim;
        self.p
            .velocity_last
            .map(|v| &v[position * d..(position + 1) * d])
    }
    pub fn joint_height(&self, code: usize, joint: usize) -> f32 {
        self.p.joint_heights[code * self.p.joints + joint]
    }
}

/// Each row must be a permutation of the codes ending with its own code.
fn check_pose_order(order: &[u16], c: usize) -> Result<()> {
    let mut seen = vec![usize::MAX; c];
    for (prev, row) in order.chunks_exact(c).enumerate() {
        for &code in row {
            let code = usize::from(code);
            if code >= c || seen[code] == prev {
                return Err(bad(format!(
                    "pose order of code {prev} is not a permutation of the codebook"
                )));
            }
            seen[code] = prev;
        }
        if row.last().map(|&x| usize::from(x)) != Some(prev) {
            return Err(bad(format!(
                "pose order of code {prev} does not end with {prev}"
            )));
        }
    }
    Ok(())
}
