//! The speech-dependent metrics of `qpgesture eval`, on a motion given as its speed curve (the
//! mean speed of the arm joints, cm/s per frame) at a frame rate:
//!
//! - [`onsets`]: audio onsets (librosa's default `onset_detect`, at 16 kHz), and [`backtrack`]:
//!   BEAT's onsets moved back to the preceding RMS minimum;
//! - [`beats`]: kinematic beats (speed minima) and the beat alignment scores of Bailando and
//!   BEAT;
//! - [`rules`]: the synthetic speaker's `NAME.rules.json`;
//! - [`segments`]: what each generated step played (codes JSON and database takes);
//! - [`appropriateness`]: audio and text appropriateness on the synthetic speaker.
//!
//! [`evaluate`] runs every metric whose inputs are given.

pub mod appropriateness;
pub mod backtrack;
pub mod beats;
pub mod onsets;
pub mod pooled;
pub mod rules;
pub mod segments;

use crate::corpus::read_wav;
use crate::database::Database;
use crate::{Error, Result};
use appropriateness::{AudioAppropriateness, AudioParams, TextAppropriateness};
use beats::BeatParams;
use onsets::OnsetParams;
use serde::Serialize;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// What [`evaluate`] measures on.
#[derive(Debug, Clone, Copy)]
pub struct SpeechInputs<'a> {
    /// The generated motion's speed curve: the mean speed of the 8 arm joints, cm/s per frame.
    pub speed: &'a [f64],
    pub fps: f64,
    /// The speech's WAV: beat alignment.
    pub audio: Option<&'a Path>,
    /// The speech's `NAME.rules.json`: audio appropriateness (and text with the three below).
    pub rules: Option<&'a Path>,
    /// The codes JSON of `qpgesture generate --codes` for this motion.
    pub codes: Option<&'a Path>,
    /// The database the motion was generated from.
    pub database: Option<&'a Path>,
    /// The corpus folder of the database's source takes (their `NAME.rules.json`).
    pub corpus: Option<&'a Path>,
}

/// Every parameter of the speech metrics.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SpeechParams {
    pub onsets: OnsetParams,
    pub beats: BeatParams,
    pub audio_appropriateness: AudioParams,
}

/// Beat alignment between the audio's onsets and the motion's beats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeatAlignment {
    pub onsets: usize,
    pub motion_beats: usize,
    /// Bailando's code: over the audio beats, σ = `bailando_sigma_s`.
    pub bailando: f64,
    /// BEAT's code: over the audio beats backtracked to the preceding RMS minimum, σ =
    /// `beat_sigma_s`.
    pub beat: f64,
    /// The same on the raw onsets.
    pub beat_raw_onsets: f64,
    /// Bailando's paper: over the motion beats, σ = `bailando_sigma_s`.
    pub bailando_motion_side: f64,
}

/// Every number of the speech metrics; a part is `None` when its inputs were not given.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeechReport {
    pub frames: usize,
    pub fps: f64,
    /// Motion beats (speed minima) of the curve.
    pub motion_beats: usize,
    pub beat_alignment: Option<BeatAlignment>,
    pub audio_appropriateness: Option<AudioAppropriateness>,
    pub text_appropriateness: Option<TextAppropriateness>,
    pub params: SpeechParams,
}

/// [`evaluate_with`] with [`SpeechParams::default`].
pub fn evaluate(inputs: &SpeechInputs) -> Result<SpeechReport> {
    evaluate_with(inputs, &SpeechParams::default())
}

/// Runs every speech metric whose inputs are given. Text appropriateness needs `rules`, `codes`,
/// `database` and `corpus` together; giving some of them only is refused.
pub fn evaluate_with(inputs: &SpeechInputs, params: &SpeechParams) -> Result<SpeechReport> {
    if !(inputs.fps.is_finite() && inputs.fps > 0.0) || inputs.speed.is_empty() {
        return Err(Error::invalid(format!(
            "speech metrics: a speed curve of {} frames at {} fps",
            inputs.speed.len(),
            inputs.fps
        )));
    }
    let motion = beats::motion_beats_with(inputs.speed, inputs.fps, &params.beats);
    let beat_alignment = match inputs.audio {
        Some(path) => {
            let (samples, _) = read_wav(path)?;
            let samples = onsets::at_rate(&samples, crate::corpus::SAMPLE_RATE, &params.onsets)?;
            let audio = onsets::detect_at_rate(&samples, &params.onsets)?;
            let backtracked = backtrack::backtrack_rms(&samples, &audio, &params.onsets);
            let b = &params.beats;
            Some(BeatAlignment {
                onsets: audio.len(),
                motion_beats: motion.len(),
                bailando: beats::beat_alignment(&audio, &motion, b.bailando_sigma_s),
                beat: beats::beat_alignment(&backtracked, &motion, b.beat_sigma_s),
                beat_raw_onsets: beats::beat_alignment(&audio, &motion, b.beat_sigma_s),
                bailando_motion_side: beats::motion_beat_alignment(
                    &audio,
                    &motion,
                    b.bailando_sigma_s,
                ),
            })
        }
        None => None,
    };
    let rules = inputs.rules.map(rules::read).transpose()?;
    let audio_appropriateness = match &rules {
        Some(r) => Some(appropriateness::audio(
            &r.beat_times(),
            inputs.speed,
            inputs.fps,
            &params.audio_appropriateness,
        )?),
        None => None,
    };
    let text_appropriateness = text_inputs(inputs)?
        .map(|(codes, database, corpus)| {
            let speech = rules.as_ref().ok_or_else(|| {
                Error::invalid("text appropriateness needs the speech's rules file")
            })?;
            text(speech, codes, database, corpus)
        })
        .transpose()?;
    Ok(SpeechReport {
        frames: inputs.speed.len(),
        fps: inputs.fps,
        motion_beats: motion.len(),
        beat_alignment,
        audio_appropriateness,
        text_appropriateness,
        params: params.clone(),
    })
}

/// The codes, database and corpus paths when text appropriateness is asked for (any of them, or
/// none, given).
fn text_inputs<'a>(inputs: &SpeechInputs<'a>) -> Result<Option<(&'a Path, &'a Path, &'a Path)>> {
    match (inputs.codes, inputs.database, inputs.corpus) {
        (None, None, None) => Ok(None),
        (Some(c), Some(d), Some(k)) if inputs.rules.is_some() => Ok(Some((c, d, k))),
        (c, d, k) => {
            let missing: Vec<&str> = [
                ("the speech's rules", inputs.rules.is_none()),
                ("the codes JSON", c.is_none()),
                ("the database", d.is_none()),
                ("the source corpus folder", k.is_none()),
            ]
            .iter()
            .filter(|(_, m)| *m)
            .map(|(n, _)| *n)
            .collect();
            Err(Error::invalid(format!(
                "text appropriateness needs the speech's rules, the codes JSON, the database and \
                 the source corpus together; missing: {}",
                missing.join(", ")
            )))
        }
    }
}

fn text(
    speech: &rules::Rules,
    codes: &Path,
    database: &Path,
    corpus: &Path,
) -> Result<TextAppropriateness> {
    let codes = segments::read_codes(codes)?;
    if !database.exists() {
        return Err(Error::NotFound(format!(
            "{}: no such database",
            database.display()
        )));
    }
    let db = Database::open(database)?;
    let header = db.header();
    let mut sources = HashMap::new();
    for take in &header.takes {
        if sources.contains_key(&take.name) {
            continue;
        }
        let path = corpus.join(format!("{}.rules.json", take.name));
        if !path.exists() {
            return Err(Error::NotFound(format!(
                "{}: no rules file for the database's take {} (text appropriateness needs the \
                 synthetic speaker's corpus the database was built from)",
                path.display(),
                take.name
            )));
        }
        sources.insert(take.name.clone(), rules::read(&path)?);
    }
    let keywords: Vec<_> = speech.keywords().collect();
    appropriateness::text(&keywords, &codes, &header.takes, header.fps, &sources)
}

impl SpeechReport {
    /// The report as text, one line per number with its definition.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let p = &self.params;
        let _ = writeln!(
            s,
            "motion beats: {} (strict local minima of the arm speed smoothed by a Gaussian of σ = {:.3} s, order {})",
            self.motion_beats, p.beats.smooth_sigma_s, p.beats.order
        );
        if let Some(b) = &self.beat_alignment {
            let _ = writeln!(
                s,
                "audio onsets: {} (librosa's default onset_detect: dB mel spectral flux, peak picking; {} ms hop at 16 kHz)",
                b.onsets,
                p.onsets.hop as f64 * 1000.0 / f64::from(p.onsets.sample_rate)
            );
            let _ = writeln!(
                s,
                "beat alignment (Bailando): {:.4} (mean over audio onsets of exp(−d²/2σ²) to the nearest motion beat, σ = {:.3} s)",
                b.bailando, p.beats.bailando_sigma_s
            );
            let _ = writeln!(
                s,
                "beat alignment (BEAT): {:.4} (the same on onsets backtracked to the preceding RMS minimum, σ = {:.3} s; {:.4} on the raw onsets)",
                b.beat, p.beats.beat_sigma_s, b.beat_raw_onsets
            );
            let _ = writeln!(
                s,
                "beat alignment (Bailando paper, motion side): {:.4} (mean over motion beats of exp(−d²/2σ²) to the nearest onset, σ = {:.3} s)",
                b.bailando_motion_side, p.beats.bailando_sigma_s
            );
        }
        if let Some(a) = &self.audio_appropriateness {
            let _ = writeln!(
                s,
                "audio appropriateness: {:.3} ({} of {} rule beats with a speed peak within ±{:.0} ms; {} peaks, σ = {:.3} s, prominence ≥ {} cm/s)",
                a.share, a.hits, a.beats, a.params.window_s * 1000.0, a.peaks,
                a.params.peak_sigma_s, a.params.min_prominence
            );
            let _ = writeln!(
                s,
                "audio appropriateness, shuffled control: {:.3} (the same share for uniformly random times, mean of {} draws, seed {})",
                a.control_share, a.params.shuffles, a.params.seed
            );
        }
        if let Some(t) = &self.text_appropriateness {
            let _ = writeln!(
                s,
                "text appropriateness: {:.3} ({} of {} keyword events whose step played a segment overlapping the same gesture in its source; {} past the motion)",
                t.gesture_share, t.gesture_hits, t.keywords, t.uncovered
            );
            let _ = writeln!(
                s,
                "text appropriateness, same word: {:.3} ({} of {}: the same gesture on the same keyword)",
                t.word_share, t.word_hits, t.keywords
            );
            let _ = writeln!(
                s,
                "text appropriateness, chance: {:.3} (share of database step segments overlapping the event's gesture, averaged over the events)",
                t.chance_share
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_text_inputs_are_refused_by_name() {
        let speed = [1.0, 2.0, 1.0];
        let inputs = SpeechInputs {
            speed: &speed,
            fps: 60.0,
            audio: None,
            rules: None,
            codes: Some(Path::new("codes.json")),
            database: None,
            corpus: None,
        };
        let e = evaluate(&inputs).unwrap_err().to_string();
        assert!(
            e.contains("missing: the speech's rules, the database, the source corpus folder"),
            "{e}"
        );
        let e = evaluate(&SpeechInputs { fps: 0.0, ..inputs }).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::InvalidInput);
    }

    #[test]
    fn no_inputs_give_motion_beats_only() {
        // 10 + 10 cos(2πt) at 30 fps for 2 s: minima at 0.5 and 1.5 s.
        let speed: Vec<f64> = (0..60)
            .map(|i| 10.0 + 10.0 * (std::f64::consts::TAU * i as f64 / 30.0).cos())
            .collect();
        let r = evaluate(&SpeechInputs {
            speed: &speed,
            fps: 30.0,
            audio: None,
            rules: None,
            codes: None,
            database: None,
            corpus: None,
        })
        .unwrap();
        assert_eq!(r.motion_beats, 2);
        assert!(r.beat_alignment.is_none() && r.audio_appropriateness.is_none());
        assert!(r.describe().starts_with("motion beats: 2 "));
        assert!(serde_json::to_string(&r)
            .unwrap()
            .contains("\"bailando_sigma_s\""));
    }
}
