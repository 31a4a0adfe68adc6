//! The per-position audio feature vector: one definition for the database build and the engine.

use super::config::MelConfig;
use crate::sampling::offset_time;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// How a database's audio features were made (`Settings::audio_features`): the front end, the
/// averaging span and the corpus statistics the vectors are standardised with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AudioFeatureSettings {
    pub mel: MelConfig,
    /// Frames averaged on each side of the frame nearest a window time (2: 5 frames, 50 ms).
    pub span_frames: usize,
    /// Per band, over every frame of the corpus's audio (originals only: a mirrored copy shares
    /// its original's audio). Filled in by the build; what a build is given is ignored.
    #[serde(default)]
    pub mean: Vec<f32>,
    /// As `mean`, clipped below at [`MIN_STD`].
    #[serde(default)]
    pub std: Vec<f32>,
}

/// The smallest per-band standard deviation the standardisation divides by.
pub const MIN_STD: f32 = 0.01;

impl Default for AudioFeatureSettings {
    fn default() -> Self {
        AudioFeatureSettings {
            mel: MelConfig::default(),
            span_frames: 2,
            mean: Vec::new(),
            std: Vec::new(),
        }
    }
}

/// What the engine needs to turn test audio into the database's feature vectors.
///
/// `vector(frames, centre)`: for each time of the position's audio window (the token window's
/// times, the window's offsets in codes from `centre`), the mean of the log-mel frames within
/// `span_frames` of the frame centred nearest it (indices clamped to the frames there are),
/// standardised per band with the corpus statistics, the window's times one after another
/// (`window × bands` numbers).
///
/// Why standardised: raw log energies share a large common profile (the average spectrum, all
/// negative numbers), so the cosine between any two raw vectors is close to 1. Per band minus
/// the corpus mean, over the corpus std, the vector says how this stretch of speech differs
/// from the corpus's average, each band weighing alike (cepstral mean and variance
/// normalisation), and the cosine compares those patterns.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioFeatureSpec {
    mel: MelConfig,
    span: usize,
    offsets: Vec<f64>,
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl AudioFeatureSpec {
    /// The spec of `features` over an audio window `offsets` codes from a position's centre,
    /// standardised with the statistics in `features` (refused when they do not fit its bands).
    /// A database's: `AudioFeatureSpec::from_settings` (in `database`).
    pub fn standardised(
        features: &AudioFeatureSettings,
        offsets: Vec<f64>,
    ) -> Result<AudioFeatureSpec> {
        let spec = AudioFeatureSpec::unstandardised(features, offsets)?;
        let bands = spec.bands();
        let stats_ok = features.mean.len() == bands
            && features.std.len() == bands
            && features.mean.iter().all(|m| m.is_finite())
            && features.std.iter().all(|s| s.is_finite() && *s > 0.0);
        if !stats_ok {
            return Err(Error::mismatch(
                "database",
                format!(
                    "audio feature statistics of {} means and {} stds, {bands} bands",
                    features.mean.len(),
                    features.std.len()
                ),
            ));
        }
        Ok(AudioFeatureSpec {
            mean: features.mean.clone(),
            std: features.std.clone(),
            ..spec
        })
    }

    /// The spec without statistics, for the build's first pass ([`Self::raw_vector`] only).
    pub(crate) fn unstandardised(
        features: &AudioFeatureSettings,
        offsets: Vec<f64>,
    ) -> Result<AudioFeatureSpec> {
        features.mel.check()?;
        Ok(AudioFeatureSpec {
            mel: features.mel.clone(),
            span: features.span_frames,
            offsets,
            mean: Vec::new(),
            std: Vec::new(),
        })
    }

    /// The front end the frames must come from (for a [`MelStream`](super::MelStream)).
    pub fn mel(&self) -> &MelConfig {
        &self.mel
    }

    pub fn bands(&self) -> usize {
        self.mel.bands
    }

    /// Times per window (the database's `counts.window`).
    pub fn window(&self) -> usize {
        self.offsets.len()
    }

    /// Numbers per vector (the database's `counts.audio_feature_dim`).
    pub fn dim(&self) -> usize {
        self.window() * self.bands()
    }

    /// How many frames must have arrived before the vector at `centre` can be computed: one past
    /// the last frame its latest window time averages. At the end of a stream, fewer will do
    /// (the vector clamps to the last frame, as the build does at a take's end).
    pub fn frames_needed_until(&self, centre: f64) -> usize {
        let last = self.offsets.last().copied().unwrap_or(0.0);
        self.mel.nearest_frame(offset_time(centre, last)) + self.span + 1
    }

    /// The first frame the vector at `centre` reads: a stream whose later centres are all at
    /// least `centre` may drop the frames before it (see [`Self::vector_in`]).
    pub fn first_frame_needed(&self, centre: f64) -> usize {
        let first = self.offsets.first().copied().unwrap_or(0.0);
        self.mel
            .nearest_frame(offset_time(centre, first))
            .saturating_sub(self.span)
    }

    /// The vector at `centre` (seconds from the audio's start) from `frames` (the log-mel
    /// frames from the audio's start, `bands` numbers each) into `out` (`dim` numbers).
    pub fn vector(&self, frames: &[f32], centre: f64, out: &mut [f32]) -> Result<()> {
        self.vector_in(frames, 0, centre, out)
    }

    /// [`Self::vector`] from the frames `first, first + 1, …` only (a stream's recent frames);
    /// refuses when the vector needs a frame before `first`.
    pub fn vector_in(
        &self,
        frames: &[f32],
        first: usize,
        centre: f64,
        out: &mut [f32],
    ) -> Result<()> {
        if self.mean.len() != self.bands() {
            return Err(Error::Internal(
                "audio feature spec without statistics".into(),
            ));
        }
        self.raw_vector(frames, first, centre, out)?;
        self.standardise(out);
        Ok(())
    }

    /// [`Self::vector_in`] before the standardisation.
    pub(crate) fn raw_vector(
        &self,
        frames: &[f32],
        first: usize,
        centre: f64,
        out: &mut [f32],
    ) -> Result<()> {
        let bands = self.bands();
        if frames.is_empty() || !frames.len().is_multiple_of(bands) {
            return Err(Error::invalid(format!(
                "{} numbers are no whole number of {bands}-band log-mel frames (at least one)",
                frames.len()
            )));
        }
        if out.len() != self.dim() {
            return Err(Error::invalid(format!(
                "an audio feature vector has {} numbers, not {}",
                self.dim(),
                out.len()
            )));
        }
        let needed = self.first_frame_needed(centre);
        if needed < first {
            return Err(Error::invalid(format!(
                "the audio features at {centre:.3} s need frame {needed}, the frames given start at {first}"
            )));
        }
        let last = first + frames.len() / bands - 1;
        let count = (2 * self.span + 1) as f64;
        for (&offset, slot) in self.offsets.iter().zip(out.chunks_exact_mut(bands)) {
            let k = self.mel.nearest_frame(offset_time(centre, offset));
            for (b, o) in slot.iter_mut().enumerate() {
                let sum: f64 = (0..=2 * self.span)
                    .map(|i| {
                        let frame = (k + i).saturating_sub(self.span).min(last) - first;
                        f64::from(frames[frame * bands + b])
                    })
                    .sum();
                *o = (sum / count) as f32;
            }
        }
        Ok(())
    }

    /// Per band, `(x − mean) / std`, in place over a whole vector.
    pub(crate) fn standardise(&self, vector: &mut [f32]) {
        for slot in vector.chunks_exact_mut(self.bands()) {
            for ((x, m), s) in slot.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = (*x - m) / s;
            }
        }
    }
}
