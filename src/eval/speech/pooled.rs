//! The speech metrics of a set of files: each file's report and the set's pooled figures
//! (counts summed before dividing, so long takes weigh by their beats and keywords).

use super::{SpeechReport, TextAppropriateness};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct SpeechSet {
    pub files: Vec<SpeechReport>,
    pub pooled: Pooled,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct Pooled {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beat_alignment: Option<PooledBeats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub audio_appropriateness: Option<PooledAudio>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text_appropriateness: Option<PooledText>,
}

/// The mean of each beat alignment score over the files.
#[derive(Debug, Clone, Serialize)]
pub struct PooledBeats {
    pub files: usize,
    pub bailando: f64,
    pub beat: f64,
    pub beat_raw_onsets: f64,
    pub bailando_motion_side: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct PooledAudio {
    pub beats: usize,
    pub hits: usize,
    /// hits / beats.
    pub share: f64,
    /// The shuffled control's mean hits over all beats.
    pub control_share: f64,
    /// share − control_share: how far the motion's peaks follow the beats beyond chance.
    pub above_control: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct PooledText {
    pub keywords: usize,
    pub gesture_hits: usize,
    pub word_hits: usize,
    pub gesture_share: f64,
    pub word_share: f64,
    /// The events' chance shares, weighted by each file's keyword count.
    pub chance_share: f64,
}

pub fn pool(files: Vec<SpeechReport>) -> SpeechSet {
    let beats: Vec<_> = files
        .iter()
        .filter_map(|f| f.beat_alignment.as_ref())
        .collect();
    let beat_alignment = (!beats.is_empty()).then(|| {
        let mean = |f: &dyn Fn(&super::BeatAlignment) -> f64| {
            beats.iter().map(|b| f(b)).sum::<f64>() / beats.len() as f64
        };
        PooledBeats {
            files: beats.len(),
            bailando: mean(&|b| b.bailando),
            beat: mean(&|b| b.beat),
            beat_raw_onsets: mean(&|b| b.beat_raw_onsets),
            bailando_motion_side: mean(&|b| b.bailando_motion_side),
        }
    });
    let audio: Vec<_> = files
        .iter()
        .filter_map(|f| f.audio_appropriateness.as_ref())
        .collect();
    let audio_appropriateness = (!audio.is_empty()).then(|| {
        let beats: usize = audio.iter().map(|a| a.beats).sum();
        let hits: usize = audio.iter().map(|a| a.hits).sum();
        let control: f64 = audio.iter().map(|a| a.control_hits).sum();
        let share = ratio(hits as f64, beats);
        let control_share = ratio(control, beats);
        PooledAudio {
            beats,
            hits,
            share,
            control_share,
            above_control: share - control_share,
        }
    });
    let text: Vec<&TextAppropriateness> = files
        .iter()
        .filter_map(|f| f.text_appropriateness.as_ref())
        .collect();
    let text_appropriateness = (!text.is_empty()).then(|| {
        let keywords: usize = text.iter().map(|t| t.keywords).sum();
        let gesture_hits: usize = text.iter().map(|t| t.gesture_hits).sum();
        let word_hits: usize = text.iter().map(|t| t.word_hits).sum();
        let chance: f64 = text
            .iter()
            .map(|t| t.chance_share * t.keywords as f64)
            .sum();
        PooledText {
            keywords,
            gesture_hits,
            word_hits,
            gesture_share: ratio(gesture_hits as f64, keywords),
            word_share: ratio(word_hits as f64, keywords),
            chance_share: ratio(chance, keywords),
        }
    });
    SpeechSet {
        files,
        pooled: Pooled {
            beat_alignment,
            audio_appropriateness,
            text_appropriateness,
        },
    }
}

fn ratio(x: f64, n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        x / n as f64
    }
}

impl SpeechSet {
    /// The pooled figures as text lines, each with what it counts.
    pub fn describe_pooled(&self, side: &str) -> String {
        let mut s = String::new();
        let p = &self.pooled;
        if let Some(b) = &p.beat_alignment {
            s += &format!(
                "  {side}: beat alignment over {} files: Bailando {:.4}, BEAT {:.4} (raw onsets {:.4}), Bailando paper form {:.4}\n",
                b.files, b.bailando, b.beat, b.beat_raw_onsets, b.bailando_motion_side
            );
        }
        if let Some(a) = &p.audio_appropriateness {
            s += &format!(
                "  {side}: audio appropriateness {} of {} rule beats with a speed peak within the window = {:.3}; shuffled control {:.3}; above control {:+.3}\n",
                a.hits, a.beats, a.share, a.control_share, a.above_control
            );
        }
        if let Some(t) = &p.text_appropriateness {
            s += &format!(
                "  {side}: text appropriateness {} of {} keyword events played the same gesture = {:.3} (same word {:.3}; chance {:.3})\n",
                t.gesture_hits, t.keywords, t.gesture_share, t.word_share, t.chance_share
            );
        }
        s
    }
}
