//! Where a code position samples audio tokens, words and phase windows: one definition for the
//! database build (every position of the corpus) and the engine (every step of test speech).
//!
//! A position's code covers frames `[f, f + 8)` of its take; its centre is at `(f + 4) / 60` s.
//! Times are in seconds from the take's start.

use crate::corpus::Word;
use crate::models::{AudioParams, PHASE_WINDOW};

/// Seconds per code (8 frames at 60 fps).
pub const CODE_SECONDS: f64 = 8.0 / 60.0;

/// The centre time of the code whose first frame is `frame` (take-relative).
pub fn code_centre(frame: usize) -> f64 {
    (frame as f64 + 4.0) / 60.0
}

/// The token index whose window is centred nearest `time`: token `t` covers samples
/// `[t·hop, t·hop + receptive_field)`, centred at `(t·hop + receptive_field/2) / rate`.
/// Times before the first or after the last token (near the take's edges, where a window
/// reaches beyond the audio) clamp to the first or last token.
pub fn token_at(time: f64, params: &AudioParams, tokens: usize) -> usize {
    let rate = f64::from(params.sample_rate);
    let t = (time * rate - params.receptive_field as f64 / 2.0) / params.hop as f64;
    let last = tokens.saturating_sub(1);
    if t.is_nan() || t <= 0.0 {
        0
    } else {
        (t.round() as usize).min(last)
    }
}

/// The audio window's sample times around `centre`, `offsets` codes from it (a database's
/// [`Settings::audio_window_offsets`](crate::database::Settings::audio_window_offsets)).
pub fn window_times(centre: f64, offsets: impl IntoIterator<Item = f64>) -> Vec<f64> {
    offsets
        .into_iter()
        .map(|offset| offset_time(centre, offset))
        .collect()
}

/// The time `offset` codes from `centre`.
pub fn offset_time(centre: f64, offset: f64) -> f64 {
    centre + offset * CODE_SECONDS
}

/// The words whose centre lies within `radius` seconds of `centre`, joined by spaces; `None`
/// when there are none.
pub fn context(words: &[Word], centre: f64, radius: f64) -> Option<String> {
    let picked: Vec<&str> = words
        .iter()
        .filter(|w| (0.5 * (w.start + w.end) - centre).abs() <= radius)
        .map(|w| w.text.trim())
        .filter(|t| !t.is_empty())
        .collect();
    (!picked.is_empty()).then(|| picked.join(" "))
}

/// The take frame indices of the 240-frame phase window centred on `frame` (frame 120 of the
/// window is `frame`), replicating the first and last frame where the window reaches past the
/// take's edges. Windows cross clip boundaries: the motion is continuous within a take.
pub fn phase_window(frame: usize, frames: usize) -> impl Iterator<Item = usize> {
    let half = PHASE_WINDOW / 2;
    let last = frames.saturating_sub(1);
    (0..PHASE_WINDOW).map(move |i| (frame + i).saturating_sub(half).min(last))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> AudioParams {
        serde_json::from_value(serde_json::json!({
            "kind": "mel-pq", "sample_rate": 16000, "groups": [320, 320], "hop": 160,
            "receptive_field": 400, "token_rate": 100
        }))
        .expect("params")
    }

    #[test]
    fn tokens_are_sampled_at_the_nearest_centre_and_clamped_at_the_edges() {
        let p = params();
        // Token 10 is centred at (1600 + 200) / 16000 = 0.1125 s.
        assert_eq!(token_at(0.1125, &p, 100), 10);
        assert_eq!(token_at(0.1125 + 0.004, &p, 100), 10);
        assert_eq!(token_at(0.1125 + 0.006, &p, 100), 11);
        assert_eq!(token_at(-0.5, &p, 100), 0);
        assert_eq!(token_at(50.0, &p, 100), 99);
    }

    #[test]
    fn context_takes_words_centred_within_the_radius() {
        let w = |text: &str, start: f64, end: f64| Word {
            text: text.into(),
            start,
            end,
        };
        let words = [w("a", 0.0, 0.2), w("b", 0.5, 0.7), w("c", 2.0, 2.2)];
        assert_eq!(context(&words, 0.5, 0.4).as_deref(), Some("a b"));
        assert_eq!(context(&words, 1.3, 0.4), None);
    }

    #[test]
    fn phase_windows_replicate_the_take_edges() {
        let w: Vec<usize> = phase_window(0, 1000).collect();
        assert_eq!(w.len(), 240);
        assert_eq!(w[120], 0);
        assert!(w[..120].iter().all(|&i| i == 0));
        assert_eq!(w[239], 119);
        let w: Vec<usize> = phase_window(999, 1000).collect();
        assert_eq!(w[120], 999);
        assert_eq!(w[0], 879);
        assert!(w[120..].iter().all(|&i| i == 999));
    }
}
