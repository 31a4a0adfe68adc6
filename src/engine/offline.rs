//! Offline generation: a whole utterance through the same [`StepEngine`] a stream drives.

use super::generator::StepRecord;
use super::plan::{frames_for, PlanConfig};
use super::step_engine::{EngineConfig, StepEngine};
use crate::audio_features::AudioFeatureSpec;
use crate::corpus::Word;
use crate::database::Database;
use crate::matching::matcher::{AudioMetric, Controls};
use crate::models::{Frame, ModelSet};
use crate::{Error, Result};

/// The speech to gesture for: 16 kHz mono samples and the words, times in seconds from its start.
#[derive(Debug, Clone)]
pub struct Speech {
    pub samples: Vec<f32>,
    /// The length of the original recording (before resampling), which sets the frame count.
    pub seconds: f64,
    pub words: Vec<Word>,
}

#[derive(Debug, Clone)]
pub struct OfflineConfig {
    pub controls: Controls,
    /// See [`FrameDecoder`].
    pub lookahead_codes: usize,
    /// Feed the audio in chunks of this many samples (`None`: all at once). The result does not
    /// depend on it; tests use it to show that.
    pub chunk_samples: Option<usize>,
}

impl Default for OfflineConfig {
    fn default() -> Self {
        OfflineConfig {
            controls: Controls::default(),
            lookahead_codes: super::frames::DEFAULT_LOOKAHEAD_CODES,
            chunk_samples: None,
        }
    }
}

/// What `generate` made.
#[derive(Debug, Clone)]
pub struct Generation {
    pub steps: Vec<StepRecord>,
    /// Standardised frames, exactly as many as the speech lasts at 60 fps.
    pub frames: Vec<Frame>,
}

/// Generates gestures for `speech` over `db`, whose models `models` must be: the whole utterance
/// through a [`StepEngine`], the words first, the audio in `chunk_samples` pieces, as a stream
/// feeds one.
pub fn generate(
    db: &Database,
    models: &ModelSet,
    speech: &Speech,
    config: &OfflineConfig,
) -> Result<Generation> {
    db.check_models(models)?;
    let data = db.match_data()?;
    let settings = &db.header().settings;
    let ablation = config.controls.ablation;
    let features = if ablation.audio && ablation.audio_metric == AudioMetric::Cosine {
        Some(AudioFeatureSpec::from_settings(settings)?)
    } else {
        None
    };
    let engine_config = EngineConfig {
        plan: PlanConfig {
            settings: settings.clone(),
            audio: models.audio.params().clone(),
        },
        controls: config.controls.clone(),
        features,
        lookahead_codes: Some(config.lookahead_codes),
    };
    let mut engine = StepEngine::new(data, models, engine_config)?;
    let total_frames = frames_for(speech.seconds);
    if total_frames == 0 {
        return Err(Error::invalid("the speech is empty: no frame to generate"));
    }

    for w in &speech.words {
        engine.planner_mut().push_word(w.clone())?;
    }
    engine.planner_mut().words_complete_until(f64::INFINITY);
    let chunk = config.chunk_samples.unwrap_or(speech.samples.len()).max(1);
    let mut steps = Vec::new();
    let mut frames = Vec::with_capacity(total_frames as usize + 32);
    let mut run_ready = |engine: &mut StepEngine, frames: &mut Vec<Frame>| -> Result<()> {
        while let Some(planned) = engine.planner_mut().next_ready()? {
            let step = engine.step(planned)?;
            frames.extend(step.frames);
            steps.push(step.record);
        }
        Ok(())
    };
    for piece in speech.samples.chunks(chunk) {
        engine.push_audio(piece)?;
        run_ready(&mut engine, &mut frames)?;
    }
    engine.planner_mut().finish(total_frames)?;
    run_ready(&mut engine, &mut frames)?;
    frames.extend(engine.finish_frames()?);
    frames.truncate(total_frames as usize);
    Ok(Generation { steps, frames })
}
