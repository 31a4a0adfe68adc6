//! A stream's configuration as a client states it, before it is checked against the server's
//! limits and the chosen database. Each front end fills it from its own wire format.

use super::limits::InputLimits;
use super::pcm::Encoding;
use super::session::{FrameFormat, StreamSettings};
use crate::error::echo;
use crate::matching::matcher::{
    Ablation, AudioMetric, Controls, FirstCode, HeightConstraint, ModalityWeights, TieOrder,
    DEFAULT_FREQUENCY_WEIGHT,
};
use crate::retarget::Rigs;
use crate::{Error, Result};
use std::time::Duration;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeightRequest {
    /// A canonical joint name, such as `LeftHand` (case-insensitive).
    pub joint: String,
    pub height: f64,
    pub above: bool,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct ControlsRequest {
    pub allowed: Vec<u32>,
    pub forbidden: Vec<u32>,
    pub heights: Vec<HeightRequest>,
    pub pose_weight: Option<f32>,
    pub audio_weight: Option<f32>,
    pub text_weight: Option<f32>,
    pub frequency_weight: Option<f32>,
    pub candidate_rank: u32,
    pub first_code_most_frequent: bool,
    /// Ties by code id instead of the seeded random order.
    pub ties_to_lowest_id: bool,
    pub no_audio: bool,
    pub no_text: bool,
    pub no_phase: bool,
    pub audio_cosine: bool,
    pub mismatched: bool,
}

impl ControlsRequest {
    /// The matcher's controls, joint names resolved against `joints` (the database's).
    pub fn to_controls(&self, seed: u64, joints: &[String]) -> Result<Controls> {
        let heights = self
            .heights
            .iter()
            .map(|h| height_constraint(joints, &h.joint, h.height, h.above))
            .collect::<Result<Vec<_>>>()?;
        Ok(Controls {
            allowed: (!self.allowed.is_empty()).then(|| self.allowed.clone()),
            forbidden: self.forbidden.clone(),
            heights,
            weights: ModalityWeights {
                pose: self.pose_weight.unwrap_or(1.0),
                audio: self.audio_weight.unwrap_or(1.0),
                text: self.text_weight.unwrap_or(1.0),
            },
            frequency_weight: self.frequency_weight.unwrap_or(DEFAULT_FREQUENCY_WEIGHT),
            candidate_rank: self.candidate_rank as usize,
            seed,
            first_code: if self.first_code_most_frequent {
                FirstCode::MostFrequent
            } else {
                FirstCode::Random
            },
            tie_order: if self.ties_to_lowest_id {
                TieOrder::LowestId
            } else {
                TieOrder::Random
            },
            ablation: Ablation {
                audio: !self.no_audio,
                text: !self.no_text,
                phase: !self.no_phase,
                audio_metric: if self.audio_cosine {
                    AudioMetric::Cosine
                } else {
                    AudioMetric::Levenshtein
                },
                mismatched: self.mismatched,
            },
        })
    }
}

/// "Joint `name` above (or below) `height`", the joint looked up in `joints` (case-insensitive).
pub fn height_constraint(
    joints: &[String],
    name: &str,
    height: f64,
    above: bool,
) -> Result<HeightConstraint> {
    let joint = joints
        .iter()
        .position(|j| j.eq_ignore_ascii_case(name.trim()))
        .ok_or_else(|| {
            Error::invalid(format!(
                "height constraint on joint {}, which the database does not have (it has {})",
                echo(name),
                joints.join(", ")
            ))
        })?;
    if !height.is_finite() {
        return Err(Error::invalid(format!(
            "height constraint on {name}: {height} is not a finite number"
        )));
    }
    Ok(HeightConstraint {
        joint,
        height: height as f32,
        above,
    })
}

/// What a client asks for when it opens a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamRequest {
    /// A database name; empty for the server's default.
    pub database: String,
    pub sample_rate: u32,
    /// `None`: the client named no encoding (refused).
    pub encoding: Option<Encoding>,
    /// 0 means 1.
    pub channels: u32,
    pub frames: FrameFormat,
    pub seed: u64,
    pub controls: ControlsRequest,
    pub word_wait_ms: Option<u32>,
    pub lookahead_codes: Option<u32>,
    /// The client sends no words: steps do not wait for them.
    pub without_words: bool,
    /// The target rig by name; empty (or `database`) for the database's own skeleton.
    pub target: String,
}

/// The server-side bounds a request is checked against.
#[derive(Debug, Clone, PartialEq)]
pub struct RequestBounds {
    pub default_word_wait: Duration,
    pub max_word_wait: Duration,
    pub max_chunk_seconds: f64,
    pub max_stream_seconds: f64,
    pub max_word_lead_seconds: f64,
    pub input: InputLimits,
}

impl StreamRequest {
    /// The session settings, with `joints` the chosen database's canonical joint names and
    /// the target looked up in `rigs` (an unknown one is not found).
    pub fn settings(
        &self,
        bounds: &RequestBounds,
        joints: &[String],
        rigs: &Rigs,
    ) -> Result<StreamSettings> {
        let encoding = self
            .encoding
            .ok_or_else(|| Error::invalid("no audio encoding: PCM_S16LE or PCM_F32LE"))?;
        let word_wait = match self.word_wait_ms {
            None => bounds.default_word_wait,
            Some(ms) => Duration::from_millis(u64::from(ms)),
        };
        if word_wait > bounds.max_word_wait {
            return Err(Error::invalid(format!(
                "a word wait of {} ms: at most {} ms",
                word_wait.as_millis(),
                bounds.max_word_wait.as_millis()
            )));
        }
        let settings = StreamSettings {
            sample_rate: self.sample_rate,
            encoding,
            channels: self.channels.max(1) as usize,
            frames: self.frames,
            controls: self.controls.to_controls(self.seed, joints)?,
            word_wait,
            lookahead_codes: self
                .lookahead_codes
                .map_or(crate::engine::DEFAULT_LOOKAHEAD_CODES, |c| c as usize),
            max_chunk_seconds: bounds.max_chunk_seconds,
            max_stream_seconds: bounds.max_stream_seconds,
            max_word_lead_seconds: bounds.max_word_lead_seconds,
            expect_words: !self.without_words,
            target: rigs.get(&self.target)?,
            input: bounds.input,
        };
        settings.check()?;
        Ok(settings)
    }
}
