//! One matching step of QPGesture (paper §3.2–3.3, §4.3) as a pure core: no I/O,
//! no allocation per step.
//!
//! [`MatchData`] is a borrowed, structure-of-arrays view of a motion database (a memory-mapped
//! file can hand out its slices directly). [`Matcher`] owns the scratch of a step and turns a
//! [`StepInput`] (the test audio window, the optional text context and the [`State`] left by the
//! previous step) into a [`StepChoice`]: the 4 codes to emit, which modality chose them and the
//! ranks and distances behind the choice. The caller moves on with [`State::advance`].
//!
//! Ranks are ordinal, among the codes the [`Controls`] allow. Equal audio distances, text
//! distances and rank sums are ordered by [`Controls::tie_order`]: by default a seeded random
//! order drawn afresh each step (from the seed and the step's index, so a stream and `generate`
//! choose alike), or the lower code id first (what a stable argsort gives). Pose and frequency
//! ranks keep ties by id (real distances, and one fixed order per database), and between two
//! equally good guided candidates the first wins (the audio candidate, or the better-ranked of
//! two of one modality).

mod audio;
mod audio_index;
mod candidates;
mod controls;
mod cpu;
mod data;
mod dot_i8;
mod index;
mod phase;
mod pose;
mod rank;
mod sliding;
mod state;
mod step;
mod text;
mod text_index;
mod text_store;

pub use audio_index::{AudioIndex, MAX_SLIDING_WINDOW};
pub use controls::{
    Ablation, AudioMetric, Controls, FirstCode, HeightConstraint, ModalityWeights, TieOrder,
};
pub use data::{MatchData, MatchParts, NO_SENTENCE};
pub use index::MatchIndex;
pub use phase::{phase_distance, velocity_distance};
pub use pose::pose_order_table;
pub use state::State;
pub use step::Matcher;
pub use text_index::TextIndex;
pub use text_store::{CompactText, CompactTextParts, MAX_COMPACT_DIM};

/// Codes emitted per step (paper: 4 codes, 32 frames, 0.533 s at 60 fps).
pub const STEP_CODES: usize = 4;
/// Frames per pose code (the VQ-VAE's down-sampling rate d).
pub const CODE_FRAMES: usize = 8;
/// Frames per step.
pub const STEP_FRAMES: usize = STEP_CODES * CODE_FRAMES;
/// Numbers in one frame of the phase manifold (2 × 8 channels).
pub const PHASE_DIM: usize = 16;
/// Frames compared by phase guidance, and the length of the phase tail a [`State`] keeps.
pub const N_PHASE: usize = 8;
/// Frames the two phase windows are offset by at the join (see [`phase_distance`]).
pub const N_STRIDE: usize = 3;
/// The frequency weight of the authors' code (the paper names the score but gives no weight).
pub const DEFAULT_FREQUENCY_WEIGHT: f32 = 0.05;
/// The longest per-position velocity [`MatchData`] may carry (one motion frame).
pub const MAX_VELOCITY_DIM: usize = crate::motion::FRAME_DIM;

/// Where a step's codes came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Modality {
    /// The audio candidate C_a (best audio rank sum, or the k-th).
    Audio,
    /// The runner-up audio candidate, when text is off or has no context (paper's "w/o text").
    AudioSecond,
    /// The text candidate C_t.
    Text,
    /// The runner-up text candidate, when audio is off (paper's "w/o audio").
    TextSecond,
    /// Pose and frequency ranks only: both speech modalities off or without input.
    Pose,
    /// The runner-up of [`Modality::Pose`].
    PoseSecond,
    /// The mismatched baseline: a random database segment.
    Random,
}

impl Modality {
    /// A stable lower-case name, for logs and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Modality::Audio => "audio",
            Modality::AudioSecond => "audio_second",
            Modality::Text => "text",
            Modality::TextSecond => "text_second",
            Modality::Pose => "pose",
            Modality::PoseSecond => "pose_second",
            Modality::Random => "random",
        }
    }
}

/// What one step matches against.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// The test audio window: as many folded token symbols as the database's window width.
    pub audio_window: &'a [u32],
    /// Continuous audio features of the test window, for [`AudioMetric::Cosine`] only.
    pub audio_features: Option<&'a [f32]>,
    /// The text context embedding (the database's text width, 384); `None` when no words fall in
    /// the window.
    pub text: Option<&'a [f32]>,
    pub state: &'a State,
}

/// A rank among the allowed codes and the distance it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RankDistance {
    pub rank: u32,
    pub distance: f32,
}

/// One candidate of a step and everything behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub modality: Modality,
    /// The matched code: the first of the 4 emitted.
    pub code: u32,
    /// The database position the segment starts at.
    pub position: u32,
    /// The place of this candidate in its modality's rank-sum order (0 = best).
    pub order: u32,
    pub pose_rank: u32,
    pub frequency_rank: u32,
    /// `frequency_rank × frequency weight`.
    pub frequency_term: f64,
    /// The code's audio rank and its smallest audio distance, when audio was matched.
    pub audio: Option<RankDistance>,
    /// The code's text rank and its smallest text distance, when text was matched.
    pub text: Option<RankDistance>,
    /// The weighted rank sum this candidate was ordered by (0 for the mismatched baseline).
    pub score: f64,
    /// Phase guidance: the cosine distance at the join (smaller wins).
    pub phase_distance: Option<f32>,
    /// Without phase: the distance between velocities at the join (smaller wins).
    pub velocity_distance: Option<f32>,
}

/// The outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepChoice {
    pub codes: [u32; STEP_CODES],
    /// The database position of `codes[0]`; `codes` are the codes at positions `position..+4`.
    pub position: u32,
    pub winner: Modality,
    /// The first candidate (audio, or the better of one modality's two).
    pub first: Candidate,
    /// The candidate it was compared with, if there was one.
    pub second: Option<Candidate>,
}

impl StepChoice {
    /// The candidate that won.
    pub fn winning(&self) -> &Candidate {
        match &self.second {
            Some(second) if second.modality == self.winner => second,
            _ => &self.first,
        }
    }
}

#[cfg(test)]
mod fast_path_tests;
#[cfg(test)]
mod tests;
