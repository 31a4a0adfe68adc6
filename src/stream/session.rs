//! One stream of speech through the step engine, knowing nothing of gRPC or
//! WebSocket: the front ends hand it audio bytes, words and the time, and send on what it gives.
//!
//! Audio is decoded, resampled to 16 kHz and quantized chunk by chunk, each exactly as the batch
//! path does, so the tokens equal `generate`'s for the same audio. A word implies that every
//! word starting before it has arrived (words come in order), which is how the planner learns
//! that a step's context is complete. A step whose audio has arrived waits for its words for at
//! most `word_wait`, measured from when its audio was complete; then it goes ahead with the words
//! it has, and the output says so.

use super::format::format_frames;
use super::limits::{InputLimits, WordBudget};
use super::pcm::{decode, Encoding};
use super::served::ServedDatabase;
use crate::corpus::resample::StreamResampler;
use crate::corpus::{Word, SAMPLE_RATE};
use crate::engine::{frames_for, EngineConfig, StepEngine, StepRecord};
use crate::error::echo;
use crate::matching::matcher::{AudioMetric, Controls};
use crate::retarget::{Retargeter, Rig};
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The highest sample rate a stream may declare.
pub const MAX_SAMPLE_RATE: u32 = 192_000;
/// The most interleaved channels a stream may declare.
pub const MAX_CHANNELS: usize = 32;

/// What frames a step carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrameFormat {
    /// None: codes only (nothing is decoded).
    #[default]
    None,
    /// Per joint of the database skeleton (or of the target rig) its local rotation,
    /// (w, x, y, z).
    Quaternions,
    /// The 135-number motion features (15 joints' 3×3 matrices).
    Matrices,
}

/// A stream's validated configuration.
#[derive(Debug, Clone)]
pub struct StreamSettings {
    pub sample_rate: u32,
    pub encoding: Encoding,
    pub channels: usize,
    pub frames: FrameFormat,
    pub controls: Controls,
    /// How long a step with its audio waits for its words.
    pub word_wait: Duration,
    pub lookahead_codes: usize,
    /// The longest audio chunk, in seconds.
    pub max_chunk_seconds: f64,
    /// The longest stream, in seconds of audio.
    pub max_stream_seconds: f64,
    /// How far past the audio received a word may start, in seconds.
    pub max_word_lead_seconds: f64,
    /// Words will come; `false` (audio only), or text off, and steps never wait for them.
    pub expect_words: bool,
    /// The rig frames are retargeted to; `None` for the database's own skeleton.
    pub target: Option<Arc<Rig>>,
    /// The lowest sample rate, the longest word, the most words in a context.
    pub input: InputLimits,
}

impl StreamSettings {
    /// Refuses settings no stream can run with.
    pub fn check(&self) -> Result<()> {
        self.input
            .check_sample_rate(self.sample_rate, MAX_SAMPLE_RATE)?;
        if self.channels == 0 || self.channels > MAX_CHANNELS {
            return Err(Error::invalid(format!(
                "{} channels: must be 1 to {MAX_CHANNELS}",
                self.channels
            )));
        }
        if self.target.is_some() && self.frames == FrameFormat::Matrices {
            return Err(Error::invalid(
                "a target rig needs quaternion frames (or none): matrices are the database's 135 motion features",
            ));
        }
        if self.lookahead_codes > 64 {
            return Err(Error::invalid(format!(
                "look-ahead of {} codes: at most 64",
                self.lookahead_codes
            )));
        }
        Ok(())
    }
}

/// Time spent on one step, in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepTimings {
    pub match_us: u64,
    pub text_us: u64,
    pub decode_us: u64,
    /// From when the step's audio was complete to when it was ready to send.
    pub latency_us: u64,
}

impl StepTimings {
    pub fn compute_us(&self) -> u64 {
        self.match_us + self.text_us + self.decode_us
    }
}

/// One matched step and the frames that became final with it.
#[derive(Debug, Clone)]
pub struct StepOutput {
    pub record: StepRecord,
    /// The index of the first frame in `frames`.
    pub frames_start: u64,
    /// In the configured format; empty for [`FrameFormat::None`].
    pub frames: Vec<Vec<f32>>,
    pub timings: StepTimings,
    /// The step went ahead before all its words were known.
    pub words_late: bool,
}

/// What a session gives back.
#[derive(Debug, Clone)]
pub enum Output {
    Step(Box<StepOutput>),
    Warning { code: &'static str, message: String },
}

/// The session's statistics, for the stream's end.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SessionStats {
    pub steps: u64,
    pub frames: u64,
    pub audio_seconds: f64,
    pub words: u64,
    pub late_steps: u64,
    pub dropped_words: u64,
    pub compute_p50_us: u64,
    pub compute_p99_us: u64,
    pub winners: BTreeMap<String, u64>,
}

/// What ending a stream gives.
#[derive(Debug, Clone)]
pub struct SessionEnd {
    /// The steps the end made ready.
    pub outputs: Vec<Output>,
    /// Frames that became final only at the end (their steps were sent already or just now),
    /// from frame `frames_start`, in the configured format; cut at the end of the audio.
    pub frames_start: u64,
    pub frames: Vec<Vec<f32>>,
    pub stats: SessionStats,
}

/// How many coming steps [`Session::contexts_to_embed`] looks at.
const CONTEXTS_AHEAD: usize = 8;

pub struct Session {
    served: Arc<ServedDatabase>,
    settings: StreamSettings,
    resampler: StreamResampler,
    /// The planner, quantizer, embedder, matcher and decoder, as offline generation drives them.
    engine: StepEngine<'static>,
    /// Retargets quaternion frames to the stream's target rig.
    retarget: Option<Retargeter>,
    /// Refuses words too long or too dense for a context.
    words: WordBudget,
    /// Steps before this one had their settled contexts handed out by `contexts_to_embed`.
    contexts_handed_until: u64,
    /// Source-rate samples received.
    samples_in: u64,
    last_word_start: f64,
    /// When the next step's audio was complete, while it waits for words.
    ready_since: Option<Instant>,
    /// When the last audio arrived: the start of a step's latency.
    last_audio_at: Option<Instant>,
    frames_out: u64,
    total_frames: Option<u64>,
    compute_us: Vec<u64>,
    stats: SessionStats,
    scratch: Vec<f32>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("database", &self.served.name)
            .field("samples_in", &self.samples_in)
            .field("steps", &self.stats.steps)
            .finish()
    }
}

impl Session {
    pub fn new(served: Arc<ServedDatabase>, settings: StreamSettings) -> Result<Session> {
        settings.check()?;
        let ablation = settings.controls.ablation;
        let cosine = ablation.audio && ablation.audio_metric == AudioMetric::Cosine;
        let features = if cosine {
            Some(served.features.clone().ok_or_else(|| {
                Error::mismatch(
                    format!("database {}", served.name),
                    "the cosine audio ablation needs audio features, which it was built without",
                )
            })?)
        } else {
            None
        };
        let config = EngineConfig {
            plan: served.plan.clone(),
            controls: settings.controls.clone(),
            features,
            lookahead_codes: (settings.frames != FrameFormat::None)
                .then_some(settings.lookahead_codes),
        };
        let mut engine = StepEngine::new(served.data(), &served.models, config)?;
        if !settings.expect_words || !ablation.text {
            engine.planner_mut().words_complete_until(f64::INFINITY);
        }
        let retarget = match &settings.target {
            Some(rig) => Some(Retargeter::new(&served.skeleton, &served.map, rig.clone())?),
            None => None,
        };
        Ok(Session {
            retarget,
            resampler: StreamResampler::new(settings.sample_rate, SAMPLE_RATE)?,
            engine,
            words: WordBudget::new(settings.input, served.plan.text_radius()),
            contexts_handed_until: 0,
            samples_in: 0,
            last_word_start: f64::NEG_INFINITY,
            ready_since: None,
            last_audio_at: None,
            frames_out: 0,
            total_frames: None,
            compute_us: Vec::new(),
            stats: SessionStats::default(),
            scratch: Vec::new(),
            served,
            settings,
        })
    }

    /// Sentences of the coming steps whose contexts are settled and not yet embedded, each
    /// handed out once, so that a caller can embed them ahead of time, batched with other
    /// streams' (then [`Session::add_embeddings`]). A step whose sentence was not handed back
    /// embeds it itself, with the same result when the encoder is batch-invariant.
    pub fn contexts_to_embed(&mut self) -> Vec<String> {
        if !self.settings.controls.ablation.text {
            return Vec::new();
        }
        let mut out: Vec<String> = Vec::new();
        for (k, sentence) in self.engine.planner().settled_contexts(CONTEXTS_AHEAD) {
            if k < self.contexts_handed_until {
                continue;
            }
            self.contexts_handed_until = k + 1;
            if !self.engine.embedder().contains(&sentence) && !out.contains(&sentence) {
                out.push(sentence);
            }
        }
        out
    }

    /// Hands in the text encoder's raw outputs for sentences from [`Session::contexts_to_embed`].
    pub fn add_embeddings(&mut self, sentences: Vec<String>, raw: &[Vec<f32>]) -> Result<()> {
        if sentences.len() != raw.len() {
            return Err(Error::Internal(format!(
                "{} embeddings for {} sentences",
                raw.len(),
                sentences.len()
            )));
        }
        for (sentence, e) in sentences.into_iter().zip(raw) {
            self.engine.embedder_mut().insert(sentence, e);
        }
        Ok(())
    }

    pub fn settings(&self) -> &StreamSettings {
        &self.settings
    }

    pub fn served(&self) -> &Arc<ServedDatabase> {
        &self.served
    }

    /// Seconds of audio received.
    pub fn audio_seconds(&self) -> f64 {
        self.samples_in as f64 / f64::from(self.settings.sample_rate)
    }

    pub fn is_ended(&self) -> bool {
        self.total_frames.is_some()
    }

    /// Adds a chunk of audio bytes in the configured encoding.
    pub fn push_audio(&mut self, bytes: &[u8], now: Instant) -> Result<Vec<Output>> {
        self.check_open()?;
        let mut samples = std::mem::take(&mut self.scratch);
        samples.clear();
        let decoded = decode(
            bytes,
            self.settings.encoding,
            self.settings.channels,
            &mut samples,
        );
        let result = decoded.and_then(|()| self.take_samples(&samples, now));
        self.scratch = samples;
        result
    }

    fn take_samples(&mut self, samples: &[f32], now: Instant) -> Result<Vec<Output>> {
        let rate = f64::from(self.settings.sample_rate);
        let seconds = samples.len() as f64 / rate;
        if seconds > self.settings.max_chunk_seconds {
            return Err(Error::invalid(format!(
                "an audio chunk of {seconds:.2} s: at most {} s per chunk",
                self.settings.max_chunk_seconds
            )));
        }
        let total = (self.samples_in + samples.len() as u64) as f64 / rate;
        if total > self.settings.max_stream_seconds {
            return Err(Error::invalid(format!(
                "the stream passed {} s of audio, the longest allowed",
                self.settings.max_stream_seconds
            )));
        }
        self.samples_in += samples.len() as u64;
        self.last_audio_at = Some(now);
        let at16 = self.resampler.push(samples)?;
        self.engine.push_audio(&at16)?;
        self.run(now)
    }

    /// Adds a word (seconds from the stream's start). Words out of order, or starting far past
    /// the audio received, are refused; a word whose steps were already matched is dropped with
    /// a warning.
    pub fn push_word(&mut self, word: Word, now: Instant) -> Result<Vec<Output>> {
        self.check_open()?;
        if !(word.start.is_finite() && word.end.is_finite()) || word.start < 0.0 {
            return Err(Error::invalid(format!(
                "word {}: start and end must be finite seconds ≥ 0",
                echo(&word.text)
            )));
        }
        if word.start < self.last_word_start {
            return Err(Error::invalid(format!(
                "word {} starts at {} s, before the previous word ({} s): words must come in order of start",
                echo(&word.text), word.start, self.last_word_start
            )));
        }
        let lead = word.end - self.audio_seconds();
        if lead > self.settings.max_word_lead_seconds {
            return Err(Error::invalid(format!(
                "word {} ends at {} s, {lead:.1} s past the audio received (at most {} s ahead)",
                echo(&word.text),
                word.end,
                self.settings.max_word_lead_seconds
            )));
        }
        if word.end < word.start {
            return Err(Error::invalid(format!(
                "word {} ends at {} s, before it starts at {} s",
                echo(&word.text),
                word.end,
                word.start
            )));
        }
        self.words.admit(&word)?;
        self.last_word_start = word.start;
        self.stats.words += 1;
        let mut out = Vec::new();
        let start = word.start;
        if start < self.engine.planner().words_known_until() {
            self.stats.dropped_words += 1;
            out.push(Output::Warning {
                code: "word_dropped",
                message: format!(
                    "word {} at {start} s arrived after the steps it belongs to were matched",
                    echo(&word.text)
                ),
            });
        } else {
            self.engine.planner_mut().push_word(word)?;
            self.engine.planner_mut().words_complete_until(start);
        }
        out.extend(self.run(now)?);
        Ok(out)
    }

    /// When a step waiting for words will go ahead without them, if one is waiting.
    pub fn deadline(&self) -> Option<Instant> {
        self.ready_since.map(|t| t + self.settings.word_wait)
    }

    /// Lets a step whose word wait has run out go ahead; call at [`Session::deadline`].
    pub fn on_deadline(&mut self, now: Instant) -> Result<Vec<Output>> {
        let mut out = Vec::new();
        while self.deadline().is_some_and(|d| d <= now) {
            let Some(planned) = self.engine.planner_mut().next_without_waiting()? else {
                self.ready_since = None;
                break;
            };
            let index = planned.index;
            // Words for this step's context that come later are dropped.
            let until = planned.centre + self.served.plan.text_radius();
            self.engine.planner_mut().words_complete_until(until);
            self.stats.late_steps += 1;
            out.push(Output::Warning {
                code: "words_late",
                message: format!(
                    "step {index} went ahead after waiting {} ms for its words",
                    self.settings.word_wait.as_millis()
                ),
            });
            let since = self.ready_since.unwrap_or(now);
            out.push(self.match_step(planned, since, now, true)?);
            self.ready_since = None;
            out.extend(self.run(now)?);
        }
        Ok(out)
    }

    /// Ends the stream: the remaining steps, the frames the end made final, and the statistics.
    pub fn end(&mut self, now: Instant) -> Result<SessionEnd> {
        self.check_open()?;
        if self.samples_in == 0 {
            return Err(Error::invalid("the stream ended without audio"));
        }
        let rest = self.resampler.finish()?;
        self.engine.push_audio(&rest)?;
        let total = frames_for(self.audio_seconds());
        self.engine.planner_mut().finish(total)?;
        self.total_frames = Some(total);
        self.ready_since = None;
        let outputs = self.run(now)?;
        let frames_start = self.frames_out;
        let last = self.engine.finish_frames()?;
        let mut frames = format_frames(
            &self.served,
            self.settings.frames,
            self.retarget.as_mut(),
            &last,
        )?;
        // The last step runs past the end of the audio; its frames there are cut.
        frames.truncate(total.saturating_sub(frames_start) as usize);
        self.frames_out += frames.len() as u64;
        let mut stats = self.stats.clone();
        stats.audio_seconds = self.audio_seconds();
        stats.frames = total;
        let mut sorted = self.compute_us.clone();
        sorted.sort_unstable();
        stats.compute_p50_us = percentile(&sorted, 0.50);
        stats.compute_p99_us = percentile(&sorted, 0.99);
        Ok(SessionEnd {
            outputs,
            frames_start,
            frames,
            stats,
        })
    }

    fn check_open(&self) -> Result<()> {
        if self.is_ended() {
            Err(Error::invalid("the stream has already ended"))
        } else {
            Ok(())
        }
    }

    /// Matches every step that is ready; notes when the next one starts waiting for words.
    fn run(&mut self, now: Instant) -> Result<Vec<Output>> {
        let mut out = Vec::new();
        loop {
            if let Some(planned) = self.engine.planner_mut().next_ready()? {
                let since = self
                    .ready_since
                    .take()
                    .or(self.last_audio_at)
                    .unwrap_or(now);
                out.push(self.match_step(planned, since, now, false)?);
                continue;
            }
            if self.engine.planner().audio_ready() && self.ready_since.is_none() {
                self.ready_since = Some(now);
            }
            break;
        }
        Ok(out)
    }

    fn match_step(
        &mut self,
        planned: crate::engine::PlannedStep,
        since: Instant,
        now: Instant,
        words_late: bool,
    ) -> Result<Output> {
        let step = self.engine.step(planned)?;
        let record = step.record;
        let started = Instant::now();
        let frames_start = self.frames_out;
        let frames = format_frames(
            &self.served,
            self.settings.frames,
            self.retarget.as_mut(),
            &step.frames,
        )?;
        self.frames_out += frames.len() as u64;
        let (text_us, match_us) = (step.durations.text_us, step.durations.match_us);
        let decode_us = step.durations.decode_us + started.elapsed().as_micros() as u64;
        let timings = StepTimings {
            match_us,
            text_us,
            decode_us,
            latency_us: now.saturating_duration_since(since).as_micros() as u64
                + match_us
                + text_us
                + decode_us,
        };
        self.compute_us.push(timings.compute_us());
        self.stats.steps += 1;
        *self
            .stats
            .winners
            .entry(record.choice.winner.as_str().to_string())
            .or_default() += 1;
        Ok(Output::Step(Box::new(StepOutput {
            record,
            frames_start,
            frames,
            timings,
            words_late,
        })))
    }
}

/// The `q`-quantile of sorted values (nearest rank); 0 for none.
pub fn percentile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}
