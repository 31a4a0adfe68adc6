//! Offline generation: a whole utterance through the same planner, matcher and frame decoder a
//! stream uses.

use super::frames::FrameDecoder;
use super::generator::{Generator, StepRecord};
use super::plan::{frames_for, PlanConfig, StepPlanner};
use super::text::ContextEmbedder;
use crate::audio_features::{AudioFeatureSpec, MelStream};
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

/// Generates gestures for `speech` over `db`, whose models `models` must be.
pub fn generate(
    db: &Database,
    models: &ModelSet,
    speech: &Speech,
    config: &OfflineConfig,
) -> Result<Generation> {
    db.check_models(models)?;
    let data = db.match_data()?;
    let mut generator = Generator::new(data, config.controls.clone())?;
    let mut planner = StepPlanner::new(PlanConfig {
        settings: db.header().settings.clone(),
        audio: models.audio.params().clone(),
    });
    let cosine = config.controls.ablation.audio
        && config.controls.ablation.audio_metric == AudioMetric::Cosine;
    let mut mel = None;
    if cosine {
        let spec = AudioFeatureSpec::from_settings(&db.header().settings)?;
        mel = Some(MelStream::new(spec.mel())?);
        planner = planner.with_audio_features(spec);
    }
    let mut embedder = ContextEmbedder::new(models.text.clone());
    let mut decoder = FrameDecoder::new(models.vqvae_decoder.clone(), config.lookahead_codes);
    let mut quantizer = models.audio.stream();
    let total_frames = frames_for(speech.seconds);
    if total_frames == 0 {
        return Err(Error::invalid("the speech is empty: no frame to generate"));
    }

    for w in &speech.words {
        planner.push_word(w.clone())?;
    }
    planner.words_complete_until(f64::INFINITY);
    let chunk = config.chunk_samples.unwrap_or(speech.samples.len()).max(1);
    let mut steps = Vec::new();
    let mut frames = Vec::with_capacity(total_frames as usize + 32);
    let text_on = config.controls.ablation.text;
    let mut run_ready = |planner: &mut StepPlanner, frames: &mut Vec<Frame>| -> Result<()> {
        while let Some(planned) = planner.next_ready()? {
            let text = match (&planned.context, text_on) {
                (Some(sentence), true) => Some(embedder.embed(sentence)?),
                _ => None,
            };
            let record = generator.step(planned, text.as_deref())?;
            frames.extend(decoder.push(&record.choice.codes)?);
            steps.push(record);
        }
        Ok(())
    };
    for piece in speech.samples.chunks(chunk) {
        let tokens = quantizer.push(piece)?;
        let symbols = tokens
            .iter()
            .map(|t| fold(models, t))
            .collect::<Result<Vec<u32>>>()?;
        planner.push_symbols(&symbols)?;
        if let Some(mel) = mel.as_mut() {
            let mut frames = Vec::new();
            mel.push(piece, &mut frames);
            planner.push_feature_frames(&frames)?;
        }
        run_ready(&mut planner, &mut frames)?;
    }
    planner.finish(total_frames)?;
    run_ready(&mut planner, &mut frames)?;
    frames.extend(decoder.finish()?);
    frames.truncate(total_frames as usize);
    Ok(Generation { steps, frames })
}

/// One token folded into the database's symbol alphabet.
pub fn fold(models: &ModelSet, token: &[u32]) -> Result<u32> {
    let s = models.audio.symbol(token)?;
    u32::try_from(s).map_err(|_| Error::mismatch("audio_quantizer", "folded symbols exceed u32"))
}
