//! Where a code position samples audio tokens, words and phase windows.
//!
//! A position's code covers frames `[f, f + 8)` of its take; its centre is at `(f + 4) / 60` s.
//! Times are in seconds from the take's start.

use crate::corpus::Word;
use crate::database::Settings;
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

/// The audio window's sample times around `centre` ([`Settings::audio_window_offsets`]).
pub fn window_times(centre: f64, settings: &Settings) -> Vec<f64> {
    settings
        .audio_window_offsets()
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

    fn settings(samples: usize, per_code: usize) -> Settings {
        Settings {
            audio_window_samples: samples,
            audio_samples_per_code: per_code,
            ..Settings::default()
        }
    }

    #[test]
    fn nine_samples_a_code_apart_are_the_code_centres_four_each_side() {
        let t = window_times(1.0, &settings(9, 1));
        assert_eq!(t.len(), 9);
        assert!((t[0] - (1.0 - 4.0 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[4] - 1.0).abs() < 1e-12);
        assert!((t[8] - (1.0 + 4.0 * CODE_SECONDS)).abs() < 1e-12);
    }

    #[test]
    fn the_default_window_is_sixteen_half_codes_centred_on_the_code() {
        let s = Settings::default();
        let t = window_times(1.0, &s);
        assert_eq!((t.len(), s.window()), (16, 16));
        assert!((t[0] - (1.0 - 3.75 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[1] - (1.0 - 3.25 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[7] - (1.0 - 0.25 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[15] - (1.0 + 3.75 * CODE_SECONDS)).abs() < 1e-12);
        let t = window_times(1.0, &settings(17, 2));
        assert!((t[8] - 1.0).abs() < 1e-12 && (t[16] - (1.0 + 4.0 * CODE_SECONDS)).abs() < 1e-12);
    }

    #[test]
    fn the_authors_window_is_eleven_code_starts_from_five_before_to_five_after() {
        // Code from frame 60: first frame at 1.0 s, centre at 64 / 60 s.
        let s = Settings {
            audio_window_anchor: crate::database::WindowAnchor::FirstFrame,
            ..settings(11, 1)
        };
        let t = window_times(code_centre(60), &s);
        assert_eq!(t.len(), 11);
        for (j, t) in t.iter().enumerate() {
            let start = 1.0 + (j as f64 - 5.0) * CODE_SECONDS;
            assert!((t - start).abs() < 1e-12, "{j}: {t} against {start}");
        }
    }

    #[test]
    fn a_header_without_the_setting_samples_the_code_centres() {
        let mut v = serde_json::to_value(Settings::default()).expect("settings");
        let o = v.as_object_mut().expect("object");
        o.remove("audio_samples_per_code");
        o.remove("audio_window_samples");
        for (k, n) in [
            ("audio_codes_before", 4),
            ("audio_codes_after", 4),
            ("audio_stride_codes", 1),
        ] {
            o.insert(k.into(), n.into());
        }
        let s: Settings = serde_json::from_value(v).expect("old settings");
        let t = window_times(1.0, &s);
        assert_eq!(t, window_times(1.0, &settings(9, 1)));
    }

    #[test]
    fn an_old_whole_text_radius_reads_as_it_was_meant_and_the_default_is_half_a_second() {
        let mut v = serde_json::to_value(Settings::default()).expect("settings");
        let o = v.as_object_mut().expect("object");
        assert!(
            !o.contains_key("audio_window_anchor"),
            "the default is left out"
        );
        o.insert("text_radius_codes".into(), 3.into());
        let s: Settings = serde_json::from_value(v).expect("old settings");
        assert_eq!(s.text_radius_codes, 3.0);
        assert_eq!(s.text_radius_seconds(), 3.0 * CODE_SECONDS);
        assert_eq!(
            s.audio_window_anchor,
            crate::database::WindowAnchor::CodeCentre
        );
        assert!((Settings::default().text_radius_seconds() - 0.5).abs() < 1e-12);
        assert_eq!(Settings::text_radius_codes_of(0.5), 3.75);
        let bad = Settings {
            text_radius_codes: -1.0,
            ..Settings::default()
        };
        assert!(bad.check().is_err());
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
