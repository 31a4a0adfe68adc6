//! The step engine as one object: 16 kHz speech and words in, matched steps and their decoded
//! frames out. Offline generation ([`generate`](super::generate)) and a stream session both drive
//! one, feeding audio and words and taking steps the same way, so for the same audio, words and
//! seed they give the same codes and frames.

use super::frames::FrameDecoder;
use super::generator::{Generator, StepRecord};
use super::plan::{PlanConfig, PlannedStep, StepPlanner};
use super::text::ContextEmbedder;
use crate::audio_features::{AudioFeatureSpec, MelStream};
use crate::matching::matcher::{Controls, MatchData};
use crate::models::{AudioQuantizer, Frame, ModelSet, StreamingQuantizer};
use crate::{Error, Result};
use std::time::Instant;

/// What a [`StepEngine`] is made of, besides the models.
#[derive(Debug, Clone)]
pub struct EngineConfig {
    pub plan: PlanConfig,
    pub controls: Controls,
    /// The continuous audio features' definition, for the cosine audio ablation only.
    pub features: Option<AudioFeatureSpec>,
    /// Decode frames with this look-ahead (see [`FrameDecoder`]); `None`: codes only.
    pub lookahead_codes: Option<usize>,
}

/// Time spent on one step, in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepDurations {
    pub text_us: u64,
    pub match_us: u64,
    pub decode_us: u64,
}

/// One matched step and the frames that became final with it (standardised, none without a
/// decoder).
#[derive(Debug, Clone)]
pub struct EngineStep {
    pub record: StepRecord,
    pub frames: Vec<Frame>,
    pub durations: StepDurations,
}

/// The planner, the audio quantizer (and the log-mel front end in the cosine ablation), the
/// context embedder, the matcher and the frame decoder of one utterance or stream.
#[derive(Debug)]
pub struct StepEngine<'a> {
    audio: AudioQuantizer,
    quantizer: StreamingQuantizer,
    mel: Option<MelStream>,
    planner: StepPlanner,
    embedder: ContextEmbedder,
    generator: Generator<'a>,
    decoder: Option<FrameDecoder>,
    text_on: bool,
}

impl<'a> StepEngine<'a> {
    /// Fails when the controls do not fit the database or the features' front end is invalid.
    pub fn new(data: MatchData<'a>, models: &ModelSet, config: EngineConfig) -> Result<Self> {
        let text_on = config.controls.ablation.text;
        let generator = Generator::new(data, config.controls)?;
        let mut planner = StepPlanner::new(config.plan);
        let mut mel = None;
        if let Some(spec) = config.features {
            mel = Some(MelStream::new(spec.mel())?);
            planner = planner.with_audio_features(spec);
        }
        Ok(StepEngine {
            audio: models.audio.clone(),
            quantizer: models.audio.stream(),
            mel,
            planner,
            embedder: ContextEmbedder::new(models.text.clone()),
            generator,
            decoder: config
                .lookahead_codes
                .map(|k| FrameDecoder::new(models.vqvae_decoder.clone(), k)),
            text_on,
        })
    }

    /// Adds 16 kHz samples: their tokens (folded into the database's symbols) and, in the
    /// cosine ablation, their log-mel frames go to the planner.
    pub fn push_audio(&mut self, samples: &[f32]) -> Result<()> {
        let tokens = self.quantizer.push(samples)?;
        let symbols = tokens
            .iter()
            .map(|t| fold_symbol(&self.audio, t))
            .collect::<Result<Vec<u32>>>()?;
        self.planner.push_symbols(&symbols)?;
        if let Some(mel) = self.mel.as_mut() {
            let mut frames = Vec::new();
            mel.push(samples, &mut frames);
            self.planner.push_feature_frames(&frames)?;
        }
        Ok(())
    }

    /// Which tokens and words the coming steps match: words go in here, ready steps come out.
    pub fn planner(&self) -> &StepPlanner {
        &self.planner
    }

    pub fn planner_mut(&mut self) -> &mut StepPlanner {
        &mut self.planner
    }

    pub fn embedder(&self) -> &ContextEmbedder {
        &self.embedder
    }

    pub fn embedder_mut(&mut self) -> &mut ContextEmbedder {
        &mut self.embedder
    }

    /// Matches `planned` (its context embedded when text is on) and decodes its codes.
    pub fn step(&mut self, planned: PlannedStep) -> Result<EngineStep> {
        let started = Instant::now();
        let text = match (&planned.context, self.text_on) {
            (Some(sentence), true) => Some(self.embedder.embed(sentence)?),
            _ => None,
        };
        let text_us = started.elapsed().as_micros() as u64;
        let started = Instant::now();
        let record = self.generator.step(planned, text.as_deref())?;
        let match_us = started.elapsed().as_micros() as u64;
        let started = Instant::now();
        let frames = match self.decoder.as_mut() {
            Some(d) => d.push(&record.choice.codes)?,
            None => Vec::new(),
        };
        let decode_us = started.elapsed().as_micros() as u64;
        Ok(EngineStep {
            record,
            frames,
            durations: StepDurations {
                text_us,
                match_us,
                decode_us,
            },
        })
    }

    /// The frames the decoder still holds, once every step is matched (none without one).
    pub fn finish_frames(&mut self) -> Result<Vec<Frame>> {
        match self.decoder.as_mut() {
            Some(d) => d.finish(),
            None => Ok(Vec::new()),
        }
    }
}

/// One token folded into the database's symbol alphabet.
pub fn fold_symbol(audio: &AudioQuantizer, token: &[u32]) -> Result<u32> {
    let s = audio.symbol(token)?;
    u32::try_from(s).map_err(|_| Error::mismatch("audio_quantizer", "folded symbols exceed u32"))
}
