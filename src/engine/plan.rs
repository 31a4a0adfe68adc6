//! Which test audio and words each step matches against, and when a step is ready.
//!
//! Step `k` emits codes `4k..4k+4`, frames `32k..32k+32` from the start of the speech. It is
//! matched at its first code, exactly as a database position is sampled
//! ([`sampling`]): the audio window is the tokens nearest the window times
//! ([`Settings::audio_window_offsets`](crate::database::Settings::audio_window_offsets)) around
//! the code centre `(32k + 4) / 60` s, and the text context is the words whose centre lies within
//! `text_radius_codes` codes of it (the paper's 0.5 s in a new database).
//!
//! The planner is fed tokens (already folded into symbols) and words in pieces of any size. A
//! step is ready once the last token of its window has arrived and words are known up to the end
//! of its context; at the end of the speech the remaining steps are ready with the window
//! clamped to the last token, as the database clamps at a take's end. Which tokens and words a
//! step sees therefore does not depend on how the input was cut: pieces give the steps the whole
//! gives.

use crate::audio_features::AudioFeatureSpec;
use crate::corpus::Word;
use crate::database::Settings;
use crate::matching::matcher::STEP_FRAMES;
use crate::models::AudioParams;
use crate::sampling::{self, CODE_SECONDS};
use crate::{Error, Result};

/// How steps sample the speech: the database's settings and the audio quantizer's timing.
#[derive(Debug, Clone)]
pub struct PlanConfig {
    pub settings: Settings,
    pub audio: AudioParams,
}

impl PlanConfig {
    /// Seconds from the stream's start to the centre of step `k`'s first code.
    pub fn step_centre(k: u64) -> f64 {
        sampling::code_centre(STEP_FRAMES * k as usize)
    }

    /// The window's token indices for a step centred at `centre`, before end-of-speech clamping.
    fn window_tokens(&self, centre: f64) -> impl Iterator<Item = usize> + '_ {
        sampling::window_times(centre, self.settings.audio_window_offsets())
            .into_iter()
            .map(|t| sampling::token_at(t, &self.audio, usize::MAX))
    }

    /// Seconds around a code centre whose words make its context.
    pub fn text_radius(&self) -> f64 {
        self.settings.text_radius_seconds()
    }

    /// How far past its centre a step's window reaches: the algorithmic look-ahead of matching,
    /// in seconds (the last window time plus the rest of its token's receptive field).
    pub fn lookahead_seconds(&self) -> f64 {
        let after = self.settings.audio_window_offsets().last().unwrap_or(0.0) * CODE_SECONDS;
        after + self.audio.receptive_field as f64 / 2.0 / f64::from(self.audio.sample_rate)
    }
}

/// One step's speech, ready to match.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedStep {
    pub index: u64,
    /// The first frame of the step (60 fps, from the stream's start).
    pub first_frame: u64,
    /// Seconds from the stream's start to the centre of the step's first code.
    pub centre: f64,
    /// The folded token symbols of the window.
    pub audio_window: Vec<u32>,
    /// The words around the centre joined by spaces; `None` when none fall there.
    pub context: Option<String>,
    /// The window's continuous audio features, when the planner tracks them (the cosine
    /// ablation).
    pub audio_features: Option<Vec<f32>>,
}

/// Log-mel frames for the cosine ablation, from frame `first` on.
#[derive(Debug, Clone)]
struct FeatureTrack {
    spec: AudioFeatureSpec,
    frames: Vec<f32>,
    first: usize,
}

impl FeatureTrack {
    fn count(&self) -> usize {
        self.first + self.frames.len() / self.spec.bands().max(1)
    }
}

/// Turns arriving tokens and words into [`PlannedStep`]s (see the module documentation).
#[derive(Debug, Clone)]
pub struct StepPlanner {
    config: PlanConfig,
    /// Tokens from index `token_offset` on (earlier ones are no longer needed).
    symbols: Vec<u32>,
    token_offset: usize,
    /// Words not yet behind every future step's context, in order of start.
    words: Vec<Word>,
    /// Words with a start before this are all known.
    words_until: f64,
    /// Frames of the whole speech, once it has ended.
    total_frames: Option<u64>,
    next: u64,
    features: Option<FeatureTrack>,
}

impl StepPlanner {
    pub fn new(config: PlanConfig) -> StepPlanner {
        StepPlanner {
            config,
            symbols: Vec::new(),
            token_offset: 0,
            words: Vec::new(),
            words_until: f64::NEG_INFINITY,
            total_frames: None,
            next: 0,
            features: None,
        }
    }

    /// Also tracks continuous audio features (fed by [`StepPlanner::push_feature_frames`]): a
    /// step then also waits for the frames of its feature window.
    pub fn with_audio_features(mut self, spec: AudioFeatureSpec) -> StepPlanner {
        self.features = Some(FeatureTrack {
            spec,
            frames: Vec::new(),
            first: 0,
        });
        self
    }

    /// Adds log-mel frames (`bands` numbers each) in order.
    pub fn push_feature_frames(&mut self, frames: &[f32]) -> Result<()> {
        let track = self.features.as_mut().ok_or_else(|| {
            Error::Internal("audio feature frames for a planner without features".into())
        })?;
        if !frames.len().is_multiple_of(track.spec.bands().max(1)) {
            return Err(Error::Internal("a partial log-mel frame".into()));
        }
        track.frames.extend_from_slice(frames);
        Ok(())
    }

    pub fn config(&self) -> &PlanConfig {
        &self.config
    }

    /// Tokens received so far.
    pub fn tokens(&self) -> usize {
        self.token_offset + self.symbols.len()
    }

    /// The index of the next step [`StepPlanner::next_ready`] will give.
    pub fn next_index(&self) -> u64 {
        self.next
    }

    pub fn push_symbols(&mut self, symbols: &[u32]) -> Result<()> {
        if self.total_frames.is_some() {
            return Err(Error::invalid("audio after the end of the speech"));
        }
        self.symbols.extend_from_slice(symbols);
        Ok(())
    }

    /// Adds a word. Words must come in order of start time and must not start before the time
    /// already declared complete by [`StepPlanner::words_complete_until`].
    pub fn push_word(&mut self, word: Word) -> Result<()> {
        if !(word.start.is_finite() && word.end.is_finite()) || word.start < 0.0 {
            return Err(Error::invalid(format!(
                "word {:?}: start and end must be finite seconds ≥ 0",
                word.text
            )));
        }
        if word.end < word.start {
            return Err(Error::invalid(format!(
                "word {:?} ends at {} s, before it starts at {} s",
                word.text, word.end, word.start
            )));
        }
        if let Some(last) = self.words.last() {
            if word.start < last.start {
                return Err(Error::invalid(format!(
                    "word {:?} at {} s comes after {:?} at {} s: words must be in order",
                    word.text, word.start, last.text, last.start
                )));
            }
        }
        if word.start < self.words_until {
            return Err(Error::invalid(format!(
                "word {:?} at {} s arrived after words up to {} s were declared complete",
                word.text, word.start, self.words_until
            )));
        }
        self.words.push(word);
        Ok(())
    }

    /// Every word starting before this time has been given.
    pub fn words_known_until(&self) -> f64 {
        self.words_until
    }

    /// Declares that every word starting before `time` has been given.
    pub fn words_complete_until(&mut self, time: f64) {
        if time > self.words_until {
            self.words_until = time;
        }
    }

    /// Ends the speech: it lasts `total_frames` frames at 60 fps. Every word is then known.
    pub fn finish(&mut self, total_frames: u64) -> Result<()> {
        if self.tokens() == 0 {
            return Err(Error::invalid(format!(
                "the audio is shorter than one token window ({} samples at {} Hz)",
                self.config.audio.receptive_field, self.config.audio.sample_rate
            )));
        }
        self.total_frames = Some(total_frames);
        self.words_until = f64::INFINITY;
        Ok(())
    }

    pub fn is_finished(&self) -> bool {
        self.total_frames.is_some()
    }

    /// Steps the speech needs in all, once it has ended: enough to cover every frame.
    pub fn total_steps(&self) -> Option<u64> {
        self.total_frames
            .map(|f| f.div_ceil(STEP_FRAMES as u64).max(1))
    }

    /// Whether every step has been given.
    pub fn is_done(&self) -> bool {
        self.total_steps().is_some_and(|n| self.next >= n)
    }

    /// The time words must be complete to for the next step: its context's far edge. `None`
    /// when the next step does not wait for words.
    pub fn words_needed_until(&self) -> Option<f64> {
        let need = PlanConfig::step_centre(self.next) + self.config.text_radius();
        (self.words_until <= need).then_some(need)
    }

    /// The contexts of the next steps (at most `limit`, from the next one on) whose words are
    /// all known, so that they will not change: what can be embedded before the steps are due.
    pub fn settled_contexts(&self, limit: usize) -> Vec<(u64, String)> {
        let radius = self.config.text_radius();
        let end = self.total_steps().unwrap_or(u64::MAX);
        (self.next..end)
            .take(limit)
            .take_while(|&k| self.words_until > PlanConfig::step_centre(k) + radius)
            .filter_map(|k| {
                sampling::context(&self.words, PlanConfig::step_centre(k), radius).map(|c| (k, c))
            })
            .collect()
    }

    /// Whether the next step's audio has all arrived (or the speech has ended).
    pub fn audio_ready(&self) -> bool {
        if self.is_done() {
            return false;
        }
        if self.total_frames.is_some() {
            return true;
        }
        let centre = PlanConfig::step_centre(self.next);
        let tokens = self.tokens();
        let features_ready = self
            .features
            .as_ref()
            .is_none_or(|f| f.count() >= f.spec.frames_needed_until(centre));
        features_ready && self.config.window_tokens(centre).all(|t| t < tokens)
    }

    /// The next step, when its audio and words are complete.
    pub fn next_ready(&mut self) -> Result<Option<PlannedStep>> {
        if !self.audio_ready() || self.words_needed_until().is_some() {
            return Ok(None);
        }
        self.take_next().map(Some)
    }

    /// The next step if its audio is complete, going ahead without waiting for words: the
    /// context is made of the words known now. For a stream whose words are late.
    pub fn next_without_waiting(&mut self) -> Result<Option<PlannedStep>> {
        if !self.audio_ready() {
            return Ok(None);
        }
        self.take_next().map(Some)
    }

    fn take_next(&mut self) -> Result<PlannedStep> {
        let k = self.next;
        let centre = PlanConfig::step_centre(k);
        let last = self.tokens().saturating_sub(1);
        let offset = self.token_offset;
        let audio_window = self
            .config
            .window_tokens(centre)
            .map(|t| self.symbols[t.min(last).saturating_sub(offset)])
            .collect();
        let context = sampling::context(&self.words, centre, self.config.text_radius());
        let audio_features = match &self.features {
            None => None,
            Some(f) => {
                let mut v = vec![0f32; f.spec.dim()];
                f.spec.vector_in(&f.frames, f.first, centre, &mut v)?;
                Some(v)
            }
        };
        self.next += 1;
        self.forget_before(PlanConfig::step_centre(self.next));
        Ok(PlannedStep {
            index: k,
            first_frame: k * STEP_FRAMES as u64,
            centre,
            audio_window,
            context,
            audio_features,
        })
    }

    /// Drops tokens and words no step from `centre` on can use.
    fn forget_before(&mut self, centre: f64) {
        let first_needed = self.config.window_tokens(centre).min().unwrap_or(0);
        // Always keep the newest token: the end-of-speech clamp may need it.
        let keep_from = first_needed.min(self.tokens().saturating_sub(1));
        if keep_from > self.token_offset {
            self.symbols.drain(..keep_from - self.token_offset);
            self.token_offset = keep_from;
        }
        let radius = self.config.text_radius();
        let gone = self
            .words
            .iter()
            .take_while(|w| 0.5 * (w.start + w.end) < centre - radius)
            .count();
        if let Some(f) = self.features.as_mut() {
            let bands = f.spec.bands().max(1);
            // Keep the newest frame for the end-of-speech clamp, as with tokens.
            let keep = f
                .spec
                .first_frame_needed(centre)
                .min(f.count().saturating_sub(1));
            if keep > f.first {
                f.frames.drain(..(keep - f.first) * bands);
                f.first = keep;
            }
        }
        // A long word may still be in use while a later one is gone; only a prefix is dropped,
        // which keeps the rest in start order.
        self.words.drain(..gone);
    }
}

/// Frames of speech lasting `seconds`, at 60 fps: the BVH covers the audio to within a frame.
pub fn frames_for(seconds: f64) -> u64 {
    (seconds * 60.0).round().max(0.0) as u64
}

#[cfg(test)]
mod tests;
