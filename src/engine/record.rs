//! The codes JSON of `generate`: per step the codes, the modality that won, and the ranks and
//! distances behind the choice.

use super::generator::StepRecord;
use crate::matching::matcher::{Candidate, RankDistance};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct RankDistanceJson {
    pub rank: u32,
    pub distance: f32,
}

impl From<RankDistance> for RankDistanceJson {
    fn from(r: RankDistance) -> Self {
        RankDistanceJson {
            rank: r.rank,
            distance: r.distance,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct CandidateJson {
    pub modality: &'static str,
    pub code: u32,
    pub position: u32,
    /// Place in its modality's rank-sum order (0 = best).
    pub order: u32,
    pub pose_rank: u32,
    pub frequency_rank: u32,
    pub frequency_term: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub audio: Option<RankDistanceJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text: Option<RankDistanceJson>,
    pub score: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_distance: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_distance: Option<f32>,
}

impl From<&Candidate> for CandidateJson {
    fn from(c: &Candidate) -> Self {
        CandidateJson {
            modality: c.modality.as_str(),
            code: c.code,
            position: c.position,
            order: c.order,
            pose_rank: c.pose_rank,
            frequency_rank: c.frequency_rank,
            frequency_term: c.frequency_term,
            audio: c.audio.map(Into::into),
            text: c.text.map(Into::into),
            score: c.score,
            phase_distance: c.phase_distance,
            velocity_distance: c.velocity_distance,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct StepJson {
    pub index: u64,
    pub first_frame: u64,
    /// Seconds from the start to the centre of the step's first code.
    pub time: f64,
    pub codes: Vec<u32>,
    /// The database position the played segment starts at.
    pub position: u32,
    pub winner: &'static str,
    /// The words the step matched, when any fell in its window.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub context: Option<String>,
    pub audio_window: Vec<u32>,
    /// The candidates compared: the first, and the one it was compared with.
    pub candidates: Vec<CandidateJson>,
}

impl From<&StepRecord> for StepJson {
    fn from(r: &StepRecord) -> Self {
        let c = &r.choice;
        let mut candidates = vec![CandidateJson::from(&c.first)];
        if let Some(second) = &c.second {
            candidates.push(second.into());
        }
        StepJson {
            index: r.planned.index,
            first_frame: r.planned.first_frame,
            time: r.planned.centre,
            codes: c.codes.to_vec(),
            position: c.position,
            winner: c.winner.as_str(),
            context: r.planned.context.clone(),
            audio_window: r.planned.audio_window.clone(),
            candidates,
        }
    }
}
