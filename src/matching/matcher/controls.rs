//! What a caller may steer (paper §4.3) and the paper's ablations (§4.2).

use super::data::MatchData;
use super::DEFAULT_FREQUENCY_WEIGHT;
use crate::{Error, Result};

/// "Joint `joint` above (or below) `height`" in a code's signature pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightConstraint {
    /// A column of [`MatchParts::joint_heights`](super::MatchParts::joint_heights).
    pub joint: usize,
    pub height: f32,
    /// `true`: strictly above `height`; `false`: strictly below.
    pub above: bool,
}

impl HeightConstraint {
    pub fn holds(&self, data: &MatchData, code: usize) -> bool {
        let h = data.joint_height(code, self.joint);
        if self.above {
            h > self.height
        } else {
            h < self.height
        }
    }
}

/// Scales on the rank terms of the rank sums (1 each: the paper's plain sum).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalityWeights {
    pub pose: f32,
    pub audio: f32,
    pub text: f32,
}

impl Default for ModalityWeights {
    fn default() -> Self {
        ModalityWeights {
            pose: 1.0,
            audio: 1.0,
            text: 1.0,
        }
    }
}

/// How the audio windows are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AudioMetric {
    /// Levenshtein distance between token windows (the method).
    #[default]
    Levenshtein,
    /// Cosine distance between continuous features (the paper's "w/o wavvq + WavLM" ablation);
    /// needs per-position features in the database and in the input.
    Cosine,
}

/// The paper's ablations; the default is the full method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ablation {
    pub audio: bool,
    pub text: bool,
    /// Phase guidance; off: the velocity rule.
    pub phase: bool,
    pub audio_metric: AudioMetric,
    /// The mismatched baseline: every step plays a random database segment.
    pub mismatched: bool,
}

impl Default for Ablation {
    fn default() -> Self {
        Ablation {
            audio: true,
            text: true,
            phase: true,
            audio_metric: AudioMetric::Levenshtein,
            mismatched: false,
        }
    }
}

/// The previous code of the first step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FirstCode {
    /// A code drawn (with the seed) from those the database holds.
    #[default]
    Random,
    /// The most frequent code (the mean pose); ties to the lower id.
    MostFrequent,
}

/// How a step orders codes whose distances (or rank sums) are equal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TieOrder {
    /// A seeded random order, drawn afresh each step from the seed and the step's index (the
    /// authors' unstable numpy sort scatters ties; this does so reproducibly).
    #[default]
    Random,
    /// The lower code id first (a stable sort): favours low ids at every tie.
    LowestId,
}

/// Everything a caller steers. Code sets and height constraints restrict the codes a step may
/// emit: all 4 codes of a segment must pass, and ranks are taken among the codes that pass.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    /// Only these codes, when given.
    pub allowed: Option<Vec<u32>>,
    /// Never these codes.
    pub forbidden: Vec<u32>,
    /// All must hold for a code.
    pub heights: Vec<HeightConstraint>,
    pub weights: ModalityWeights,
    /// Scales the frequency rank (the authors' code: 0.05; the paper gives no value).
    pub frequency_weight: f32,
    /// Take the k-th best candidate of each modality (0 = best).
    pub candidate_rank: usize,
    pub seed: u64,
    pub first_code: FirstCode,
    /// The order of equal audio distances, text distances and rank sums.
    pub tie_order: TieOrder,
    pub ablation: Ablation,
}

impl Default for Controls {
    fn default() -> Self {
        Controls {
            allowed: None,
            forbidden: Vec::new(),
            heights: Vec::new(),
            weights: ModalityWeights::default(),
            frequency_weight: DEFAULT_FREQUENCY_WEIGHT,
            candidate_rank: 0,
            seed: 0,
            first_code: FirstCode::default(),
            tie_order: TieOrder::default(),
            ablation: Ablation::default(),
        }
    }
}

impl Controls {
    /// Fills `mask` (one flag per code) with the codes these controls allow; returns whether any
    /// code is excluded. Fails on code ids or joints outside the database, or weights that are
    /// not finite and non-negative.
    pub(crate) fn fill_mask(&self, data: &MatchData, mask: &mut [bool]) -> Result<bool> {
        let c = data.codebook_size();
        let w = self.weights;
        for (name, x) in [
            ("pose weight", w.pose),
            ("audio weight", w.audio),
            ("text weight", w.text),
            ("frequency weight", self.frequency_weight),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(Error::invalid(format!(
                    "{name} {x}: must be finite and ≥ 0"
                )));
            }
        }
        let check = |code: u32| -> Result<usize> {
            let code = code as usize;
            if code < c {
                Ok(code)
            } else {
                Err(Error::invalid(format!(
                    "control names code {code} of a codebook of {c}"
                )))
            }
        };
        for h in &self.heights {
            if h.joint >= data.parts().joints {
                return Err(Error::invalid(format!(
                    "height constraint on joint {} of {}",
                    h.joint,
                    data.parts().joints
                )));
            }
        }
        match &self.allowed {
            Some(allowed) => {
                mask.fill(false);
                for &code in allowed {
                    mask[check(code)?] = true;
                }
            }
            None => mask.fill(true),
        }
        for &code in &self.forbidden {
            mask[check(code)?] = false;
        }
        if !self.heights.is_empty() {
            for (code, ok) in mask.iter_mut().enumerate() {
                *ok = *ok && self.heights.iter().all(|h| h.holds(data, code));
            }
        }
        Ok(mask.iter().any(|&ok| !ok))
    }
}
