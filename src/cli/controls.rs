//! The matching controls and ablations as command-line flags (paper §4.2–4.3).

use crate::database::Database;
use crate::matching::matcher::{Controls, DEFAULT_FREQUENCY_WEIGHT};
use crate::stream::{ControlsRequest, HeightRequest};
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

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TieOrderArg {
    /// A seeded random order, drawn afresh each step (as the authors' unstable sort scatters
    /// ties).
    Random,
    /// The lower code id first (a stable sort).
    LowestId,
}

#[derive(Debug, Clone, clap::Args)]
pub struct ControlArgs {
    /// The seed of every random choice (the first step's code, the order of ties, the mismatched
    /// baseline).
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
    /// Weight of the frequency rank (0.05, as in the authors' code; the paper gives no value).
    #[arg(long, default_value_t = DEFAULT_FREQUENCY_WEIGHT)]
    pub frequency_weight: f32,
    /// Take the k-th best candidate of each modality (0: the best).
    #[arg(long, default_value_t = 0)]
    pub candidate_rank: usize,
    /// The previous code of the first step.
    #[arg(long, value_enum, default_value_t = FirstCodeArg::Random)]
    pub first_code: FirstCodeArg,
    /// How equal audio distances, text distances and rank sums are ordered.
    #[arg(long, value_enum, default_value_t = TieOrderArg::Random)]
    pub tie_order: TieOrderArg,
}

impl ControlArgs {
    pub fn to_controls(&self, db: &Database) -> Result<Controls> {
        let heights = self
            .height
            .iter()
            .map(|h| parse_height(h))
            .collect::<Result<Vec<_>>>()?;
        let request = ControlsRequest {
            allowed: self.allow.clone().unwrap_or_default(),
            forbidden: self.forbid.clone(),
            heights,
            pose_weight: Some(self.pose_weight),
            audio_weight: Some(self.audio_weight),
            text_weight: Some(self.text_weight),
            frequency_weight: Some(self.frequency_weight),
            candidate_rank: u32::try_from(self.candidate_rank)
                .map_err(|_| Error::invalid("--candidate-rank is too large"))?,
            first_code_most_frequent: self.first_code == FirstCodeArg::MostFrequent,
            ties_to_lowest_id: self.tie_order == TieOrderArg::LowestId,
            no_audio: self.no_audio,
            no_text: self.no_text,
            no_phase: self.no_phase,
            audio_cosine: self.audio_metric == AudioMetricArg::Cosine,
            mismatched: self.mismatched,
        };
        if self.allow.as_ref().is_some_and(Vec::is_empty) {
            return Err(Error::invalid("--allow names no code"));
        }
        request.to_controls(self.seed, &db.header().joints)
    }
}

/// `LeftHand>120` or `LeftHand<80.5`; the joint is looked up when the database is known.
pub fn parse_height(text: &str) -> Result<HeightRequest> {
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
    let height: f64 = value.parse().map_err(|_| {
        Error::invalid(format!(
            "height constraint {text:?}: {value:?} is not a number"
        ))
    })?;
    Ok(HeightRequest {
        joint: name.to_string(),
        height,
        above,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::stream::request::height_constraint;

    #[test]
    fn heights_parse_both_ways_and_refuse_nonsense() {
        let joints = vec!["Spine".to_string(), "LeftHand".to_string()];
        let resolve = |text: &str| {
            let h = parse_height(text)?;
            height_constraint(&joints, &h.joint, h.height, h.above)
        };
        let h = resolve("lefthand>1.5").expect("above");
        assert_eq!((h.joint, h.height, h.above), (1, 1.5, true));
        let h = resolve("Spine < -2").expect("below");
        assert_eq!((h.joint, h.height, h.above), (0, -2.0, false));
        assert!(resolve("Nose>1").is_err());
        assert!(resolve("Spine>x").is_err());
        assert!(resolve("Spine>inf").is_err());
        assert!(resolve("Spine=1").is_err());
    }
}
