//! The matching controls and ablations as command-line flags (paper §4.2–4.3).

use crate::database::Database;
use crate::matching::matcher::{
    Ablation, AudioMetric, Controls, FirstCode, HeightConstraint, ModalityWeights,
    DEFAULT_FREQUENCY_WEIGHT,
};
use crate::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AudioMetricArg {
    /// Levenshtein distance between token windows (the method).
    Levenshtein,
    /// Cosine distance between continuous features (needs a database built with them).
    Cosine,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FirstCodeArg {
    /// A code drawn with the seed.
    Random,
    /// The most frequent code (the mean pose).
    MostFrequent,
}

#[derive(Debug, Clone, clap::Args)]
pub struct ControlArgs {
    /// The seed of every random choice (the first step's code, the mismatched baseline).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Ablation: ignore the audio.
    #[arg(long)]
    pub no_audio: bool,
    /// Ablation: ignore the words.
    #[arg(long)]
    pub no_text: bool,
    /// Ablation: no phase guidance (the candidate whose velocity continues best wins).
    #[arg(long)]
    pub no_phase: bool,
    /// How audio windows are compared.
    #[arg(long, value_enum, default_value_t = AudioMetricArg::Levenshtein)]
    pub audio_metric: AudioMetricArg,
    /// The mismatched baseline: every step plays a random database segment.
    #[arg(long)]
    pub mismatched: bool,
    /// Only these codes (comma-separated ids).
    #[arg(long, value_delimiter = ',')]
    pub allow: Option<Vec<u32>>,
    /// Never these codes (comma-separated ids).
    #[arg(long, value_delimiter = ',')]
    pub forbid: Vec<u32>,
    /// A joint-height constraint on the codes' signature poses, `JOINT>H` or `JOINT<H` (a
    /// canonical joint name such as LeftHand, height in the skeleton's units); repeatable.
    #[arg(long)]
    pub height: Vec<String>,
    #[arg(long, default_value_t = 1.0)]
    pub pose_weight: f32,
    #[arg(long, default_value_t = 1.0)]
    pub audio_weight: f32,
    #[arg(long, default_value_t = 1.0)]
    pub text_weight: f32,
    /// Weight of the frequency rank (the paper's 0.05).
    #[arg(long, default_value_t = DEFAULT_FREQUENCY_WEIGHT)]
    pub frequency_weight: f32,
    /// Take the k-th best candidate of each modality (0: the best).
    #[arg(long, default_value_t = 0)]
    pub candidate_rank: usize,
    /// The previous code of the first step.
    #[arg(long, value_enum, default_value_t = FirstCodeArg::Random)]
    pub first_code: FirstCodeArg,
}

impl ControlArgs {
    pub fn to_controls(&self, db: &Database) -> Result<Controls> {
        let heights = self
            .height
            .iter()
            .map(|h| parse_height(h, &db.header().joints))
            .collect::<Result<Vec<_>>>()?;
        Ok(Controls {
            allowed: self.allow.clone(),
            forbidden: self.forbid.clone(),
            heights,
            weights: ModalityWeights {
                pose: self.pose_weight,
                audio: self.audio_weight,
                text: self.text_weight,
            },
            frequency_weight: self.frequency_weight,
            candidate_rank: self.candidate_rank,
            seed: self.seed,
            first_code: match self.first_code {
                FirstCodeArg::Random => FirstCode::Random,
                FirstCodeArg::MostFrequent => FirstCode::MostFrequent,
            },
            ablation: Ablation {
                audio: !self.no_audio,
                text: !self.no_text,
                phase: !self.no_phase,
                audio_metric: match self.audio_metric {
                    AudioMetricArg::Levenshtein => AudioMetric::Levenshtein,
                    AudioMetricArg::Cosine => AudioMetric::Cosine,
                },
                mismatched: self.mismatched,
            },
        })
    }
}

/// `LeftHand>120` or `LeftHand<80.5` against the database's joint names (case-insensitive).
pub fn parse_height(text: &str, joints: &[String]) -> Result<HeightConstraint> {
    let (at, above) = match (text.find('>'), text.find('<')) {
        (Some(i), None) => (i, true),
        (None, Some(i)) => (i, false),
        _ => {
            return Err(Error::invalid(format!(
                "height constraint {text:?}: expected JOINT>HEIGHT or JOINT<HEIGHT"
            )))
        }
    };
    let (name, value) = (text[..at].trim(), text[at + 1..].trim());
    let joint = joints
        .iter()
        .position(|j| j.eq_ignore_ascii_case(name))
        .ok_or_else(|| {
            Error::invalid(format!(
                "height constraint {text:?}: no joint {name:?} (the database has {})",
                joints.join(", ")
            ))
        })?;
    let height: f32 = value
        .parse()
        .ok()
        .filter(|h: &f32| h.is_finite())
        .ok_or_else(|| {
            Error::invalid(format!(
                "height constraint {text:?}: {value:?} is not a finite number"
            ))
        })?;
    Ok(HeightConstraint {
        joint,
        height,
        above,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_parse_both_ways_and_refuse_nonsense() {
        let joints = vec!["Spine".to_string(), "LeftHand".to_string()];
        let h = parse_height("lefthand>1.5", &joints).expect("above");
        assert_eq!((h.joint, h.height, h.above), (1, 1.5, true));
        let h = parse_height("Spine < -2", &joints).expect("below");
        assert_eq!((h.joint, h.height, h.above), (0, -2.0, false));
        assert!(parse_height("Nose>1", &joints).is_err());
        assert!(parse_height("Spine>x", &joints).is_err());
        assert!(parse_height("Spine>inf", &joints).is_err());
        assert!(parse_height("Spine=1", &joints).is_err());
    }
}
