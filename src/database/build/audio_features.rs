//! The `audio_features` section: per position the continuous audio feature vector
//! ([`AudioFeatureSpec`]), standardised with statistics over the corpus's audio.
//!
//! The statistics are known only after the last take, so the rows are first kept
//! unstandardised and standardised in place at the end, with the same
//! [`AudioFeatureSpec::standardise`] that [`AudioFeatureSpec::vector`] applies.

use crate::audio_features::{AudioFeatureSettings, AudioFeatureSpec, MIN_STD};
use crate::database::Settings;
use crate::{Error, Result};

/// The rows being filled, and the per-band sums for the statistics.
pub struct FeatureRows {
    features: AudioFeatureSettings,
    spec: AudioFeatureSpec,
    rows: Vec<f32>,
    frames: f64,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
}

impl FeatureRows {
    /// `None` when the settings ask for no audio features.
    pub fn new(settings: &Settings) -> Result<Option<FeatureRows>> {
        let Some(features) = &settings.audio_features else {
            return Ok(None);
        };
        let spec =
            AudioFeatureSpec::unstandardised(features, settings.audio_window_offsets().collect())?;
        let bands = spec.bands();
        Ok(Some(FeatureRows {
            features: features.clone(),
            spec,
            rows: Vec::new(),
            frames: 0.0,
            sum: vec![0.0; bands],
            sum_sq: vec![0.0; bands],
        }))
    }

    pub fn spec(&self) -> &AudioFeatureSpec {
        &self.spec
    }

    /// Adds one original take's log-mel frames to the statistics.
    pub fn add_take(&mut self, mel: &[f32]) {
        for frame in mel.chunks_exact(self.spec.bands()) {
            self.frames += 1.0;
            for ((s, q), &x) in self.sum.iter_mut().zip(&mut self.sum_sq).zip(frame) {
                *s += f64::from(x);
                *q += f64::from(x) * f64::from(x);
            }
        }
    }

    /// Adds the (unstandardised) row of the position centred at `centre` of a take with log-mel
    /// frames `mel`.
    pub fn add_position(&mut self, mel: &[f32], centre: f64) -> Result<()> {
        let start = self.rows.len();
        self.rows.resize(start + self.spec.dim(), 0.0);
        self.spec
            .raw_vector(mel, 0, centre, &mut self.rows[start..])
    }

    /// The settings with their statistics, and the standardised rows. The statistics go through
    /// the header's JSON before use, so the rows are standardised with exactly the numbers a
    /// loaded database's spec will read.
    pub fn finish(self, settings: &Settings) -> Result<(AudioFeatureSettings, Vec<f32>)> {
        if self.frames == 0.0 {
            return Err(Error::invalid("no audio frames for the audio features"));
        }
        let n = self.frames;
        let mean: Vec<f64> = self.sum.iter().map(|s| s / n).collect();
        let std = self
            .sum_sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| ((q / n - m * m).max(0.0).sqrt() as f32).max(MIN_STD))
            .collect();
        let features = AudioFeatureSettings {
            mean: mean.iter().map(|&m| m as f32).collect(),
            std,
            ..self.features
        };
        let json = serde_json::to_string(&features)
            .map_err(|e| Error::Internal(format!("audio feature settings to JSON: {e}")))?;
        let features: AudioFeatureSettings = serde_json::from_str(&json)
            .map_err(|e| Error::Internal(format!("audio feature settings from JSON: {e}")))?;
        let with_stats = Settings {
            audio_features: Some(features.clone()),
            ..settings.clone()
        };
        let spec = AudioFeatureSpec::from_settings(&with_stats)?;
        let mut rows = self.rows;
        for row in rows.chunks_exact_mut(spec.dim()) {
            spec.standardise(row);
        }
        Ok((features, rows))
    }
}
