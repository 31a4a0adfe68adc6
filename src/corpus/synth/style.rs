//! The speaker's style: one per corpus seed, drawn once, shared by every take.

use rand::seq::IndexedRandom;
use rand::Rng;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Handedness {
    Right,
    Left,
}

/// Everything about the speaker that a seed decides.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Style {
    pub handedness: Handedness,
    /// Scales every gesture's displacement from its start pose (beats and keyword poses).
    pub amplitude: f64,
    /// Scales every gesture phase duration and speech pause (> 1 is slower).
    pub tempo: f64,
    /// Probability that a stressed syllable that is free for the dominant arm gets a beat.
    pub beat_rate: f64,
    /// espeak-ng voice, e.g. `en-us+m3`.
    pub voice: String,
    /// espeak-ng `-s` (words per minute).
    pub speed: u32,
    /// espeak-ng `-p` (0–99), the sentence's base pitch.
    pub pitch: u32,
    /// Breathing rate in Hz.
    pub breath_hz: f64,
    /// The other arm's share of the dominant arm's beat amplitude when it joins a gesture.
    pub follow: f64,
    /// Scales the amplitudes of the slow drift of arms, torso and head (`idle`).
    pub drift: f64,
}

const VOICES: &[&str] = &[
    "en-us",
    "en-us+m1",
    "en-us+m2",
    "en-us+m3",
    "en-us+m4",
    "en-us+m7",
    "en-us+f1",
    "en-us+f2",
    "en-us+f3",
    "en-us+f4",
    "en-gb-x-rp",
    "en-gb-x-rp+m3",
    "en-gb-x-rp+f2",
];

impl Style {
    pub fn draw<R: Rng>(rng: &mut R) -> Style {
        let handedness = if rng.random_bool(0.75) {
            Handedness::Right
        } else {
            Handedness::Left
        };
        Style {
            handedness,
            amplitude: round3(rng.random_range(0.8..1.15)),
            tempo: round3(rng.random_range(0.85..1.2)),
            beat_rate: round3(rng.random_range(0.85..1.0)),
            voice: VOICES.choose(rng).copied().unwrap_or("en-us").to_string(),
            speed: rng.random_range(155..=190),
            pitch: rng.random_range(35..=65),
            breath_hz: round3(rng.random_range(0.2..0.3)),
            follow: round3(rng.random_range(0.55..0.85)),
            drift: round3(rng.random_range(0.85..1.15)),
        }
    }
}

/// Style numbers are rounded so that `corpus.json` shows what was used, exactly.
fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn seeds_give_different_styles_and_the_same_seed_the_same() {
        let s = |seed| Style::draw(&mut ChaCha8Rng::seed_from_u64(seed));
        assert_eq!(s(5), s(5));
        assert!((1..20).any(|k| s(k) != s(0)));
        assert!((0..40).any(|k| s(k).handedness == Handedness::Left));
        for k in 0..40 {
            let st = s(k);
            assert!((0.8..1.15).contains(&st.amplitude) && (0.85..1.2).contains(&st.tempo));
            assert!((0.55..0.85).contains(&st.follow) && (0.85..1.15).contains(&st.drift));
        }
    }
}
