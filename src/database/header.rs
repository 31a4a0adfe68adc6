//! The JSON header of a database file: what the sections mean and where they lie.

use super::format::SectionEntry;
use crate::audio_features::{AudioFeatureSettings, AudioFeatureSpec};
use crate::matching::levenshtein::MAX_QUERY_LEN;
use crate::sampling::CODE_SECONDS;
use serde::{Deserialize, Serialize};

/// The `format` value of every header.
pub const FORMAT_NAME: &str = "qpgesture-db";

/// How the per-position features were sampled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Audio window: `audio_window_samples` tokens, `1 / audio_samples_per_code` codes apart,
    /// centred on the position's code centre or its first frame (`audio_window_anchor`; see
    /// [`Self::audio_window_offsets`]). Databases written before these settings existed sampled
    /// the 9 code centres from 4 codes before to 4 after (their headers said so with fields now
    /// ignored).
    #[serde(default = "nine")]
    pub audio_window_samples: usize,
    #[serde(default = "one")]
    pub audio_samples_per_code: usize,
    /// What the audio window is centred on; databases written before the setting existed (and
    /// headers that leave it out) centre it on the code centre.
    #[serde(default, skip_serializing_if = "WindowAnchor::is_code_centre")]
    pub audio_window_anchor: WindowAnchor,
    /// Text context: the words whose centre lies within this many codes of the code centre
    /// ([`DEFAULT_TEXT_RADIUS_CODES`]: the paper's 0.5 s). Databases written before it could be
    /// fractional hold a whole number (3), read as it was meant.
    pub text_radius_codes: f64,
    /// Copies of a code decoded for its signature.
    pub signature_run: usize,
    /// Word gaps longer than this (seconds) split clips.
    pub clip_gap: f64,
    /// Mirrored copies of the takes were added.
    pub mirror: bool,
    /// Per-position continuous audio features (`build-db --audio-features`), for the cosine
    /// audio ablation: how they were made. `None`: the database has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audio_features: Option<AudioFeatureSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            audio_window_samples: DEFAULT_WINDOW_SAMPLES,
            audio_samples_per_code: DEFAULT_SAMPLES_PER_CODE,
            audio_window_anchor: WindowAnchor::CodeCentre,
            text_radius_codes: DEFAULT_TEXT_RADIUS_CODES,
            signature_run: 30,
            clip_gap: crate::corpus::export::CLIP_GAP,
            mirror: false,
            audio_features: None,
        }
    }
}

impl Settings {
    /// Refuses an audio window the matcher cannot compare (empty, or longer than the
    /// Levenshtein fast path's query) or with no samples a code.
    pub fn check(&self) -> crate::Result<()> {
        let r = self.text_radius_codes;
        if !(r.is_finite() && (0.0..=MAX_TEXT_RADIUS_CODES).contains(&r)) {
            return Err(crate::Error::invalid(format!(
                "a text context radius must be 0 to {MAX_TEXT_RADIUS_CODES} codes (got {r})"
            )));
        }
        let n = self.audio_window_samples;
        if n == 0 || n > MAX_QUERY_LEN || self.audio_samples_per_code == 0 {
            return Err(crate::Error::invalid(format!(
                "an audio window must have 1 to {MAX_QUERY_LEN} samples (got {n}) and at least 1 a code (got {})",
                self.audio_samples_per_code
            )));
        }
        Ok(())
    }

    /// Audio symbols per window.
    pub fn window(&self) -> usize {
        self.audio_window_samples
    }

    /// The audio window's sample offsets from the code centre, in codes, ascending:
    /// `(j − (n − 1) / 2) / s + a` for `j` in `0..n` (n samples, s a code; a = 0 centred on the
    /// code centre, −½ on its first frame). 9 and 1: the code centres from −4 to +4; 16 and 2:
    /// −3.75 to +3.75 in half codes; 11 and 1 on the first frame (the authors' code): the code
    /// starts from −5 to +5, −5.5 to +4.5 from the centre.
    pub fn audio_window_offsets(&self) -> impl Iterator<Item = f64> {
        let n = self.audio_window_samples;
        let per_code = self.audio_samples_per_code.max(1) as f64;
        let middle = (n as f64 - 1.0) / 2.0;
        let anchor = self.audio_window_anchor.offset_codes();
        (0..n).map(move |j| (j as f64 - middle) / per_code + anchor)
    }

    /// Seconds around a code centre whose words make its text context.
    pub fn text_radius_seconds(&self) -> f64 {
        self.text_radius_codes * CODE_SECONDS
    }
}

impl AudioFeatureSpec {
    /// The spec of a database's settings; refuses a database built without audio features.
    /// (Here rather than in `audio_features`, which knows nothing of databases.)
    pub fn from_settings(settings: &Settings) -> crate::Result<AudioFeatureSpec> {
        let features = settings.audio_features.as_ref().ok_or_else(|| {
            crate::Error::mismatch(
                "database",
                "it has no audio features (build it with `build-db --audio-features`)",
            )
        })?;
        AudioFeatureSpec::standardised(features, settings.audio_window_offsets().collect())
    }
}

/// What a position's audio window is centred on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowAnchor {
    /// The code centre, `(f + 4) / 60` s for a code from frame f (this project's layouts).
    #[default]
    CodeCentre,
    /// The code's first frame, `f / 60` s (the authors' code centres its window there).
    FirstFrame,
}

impl WindowAnchor {
    /// Codes from the code centre to the anchor.
    pub fn offset_codes(self) -> f64 {
        match self {
            WindowAnchor::CodeCentre => 0.0,
            WindowAnchor::FirstFrame => -0.5,
        }
    }

    fn is_code_centre(&self) -> bool {
        *self == WindowAnchor::CodeCentre
    }
}

/// A new database's text context: the words whose centre lies within 3.75 codes (0.5 s, the
/// paper's "the text before and after 0.5 seconds") of the code centre. The authors' code takes
/// the words whose centre falls in the 3 codes either side of the code and the code itself (up
/// to 3.5 codes, 0.47 s, from its centre); this project's first databases took 3 (0.40 s).
pub const DEFAULT_TEXT_RADIUS_CODES: f64 = 3.75;
/// The widest text context a database may ask for (about 4.3 s either side).
pub const MAX_TEXT_RADIUS_CODES: f64 = 32.0;

impl Settings {
    /// The text radius in codes for `seconds` either side of the code centre.
    pub fn text_radius_codes_of(seconds: f64) -> f64 {
        // 60 / 8 codes a second, multiplied in that order so that 0.5 s is exactly 3.75.
        seconds * 60.0 / 8.0
    }
}

/// A new database's audio window (the paper gives the window's width, not how it is sampled, so
/// that is a setting): 16 tokens half a code apart, ±3.75 codes around the code centre. Twice the
/// tokens of the 9 code centres give the Levenshtein distance more to rank windows by; with the
/// 16 × 16 quantizer they made the matched segments follow the speech's beats more often
/// (README, "Where this departs from the paper"). 16 is the widest window the sliding pass takes
/// (u16 lanes); wider windows are matched window by window, several times slower.
pub const DEFAULT_WINDOW_SAMPLES: usize = 16;
pub const DEFAULT_SAMPLES_PER_CODE: usize = 2;

fn nine() -> usize {
    9
}

fn one() -> usize {
    1
}

/// One model the database was built with: its role and the sha256 its card gives.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelHash {
    pub role: String,
    pub name: String,
    pub version: String,
    pub sha256: String,
}

/// One clip: frames `[first_frame, end_frame)` of its take (cut to whole codes) and its
/// positions `[first_position, first_position + positions)`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClipEntry {
    pub first_frame: usize,
    pub end_frame: usize,
    pub first_position: usize,
    pub positions: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TakeEntry {
    pub name: String,
    pub mirrored: bool,
    /// Frames at 60 fps, and seconds.
    pub frames: usize,
    pub duration: f64,
    pub clips: Vec<ClipEntry>,
}

/// Sizes of the sections, as the matcher's view names them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    pub positions: usize,
    pub frames: usize,
    pub clips: usize,
    pub codebook_size: usize,
    pub sentences: usize,
    pub window: usize,
    pub text_dim: usize,
    pub velocity_dim: usize,
    pub signature_dim: usize,
    pub audio_feature_dim: usize,
    pub joints: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub format: String,
    pub fps: f64,
    /// The skeleton as a BVH file of one frame at `fps`: the corpus mean pose, the base that
    /// generated frames are written over (joints outside the 15 keep its rotations).
    pub skeleton_bvh: String,
    /// The standardisation the frames and signatures are in (the VQ-VAE's).
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    pub settings: Settings,
    pub models: Vec<ModelHash>,
    pub takes: Vec<TakeEntry>,
    pub counts: Counts,
    /// Names of the 15 canonical joints, in `joint_heights` order.
    pub joints: Vec<String>,
    pub sections: Vec<SectionEntry>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{code_centre, window_times};

    fn settings(samples: usize, per_code: usize) -> Settings {
        Settings {
            audio_window_samples: samples,
            audio_samples_per_code: per_code,
            ..Settings::default()
        }
    }

    #[test]
    fn nine_samples_a_code_apart_are_the_code_centres_four_each_side() {
        let t = window_times(1.0, settings(9, 1).audio_window_offsets());
        assert_eq!(t.len(), 9);
        assert!((t[0] - (1.0 - 4.0 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[4] - 1.0).abs() < 1e-12);
        assert!((t[8] - (1.0 + 4.0 * CODE_SECONDS)).abs() < 1e-12);
    }

    #[test]
    fn the_default_window_is_sixteen_half_codes_centred_on_the_code() {
        let s = Settings::default();
        let t = window_times(1.0, s.audio_window_offsets());
        assert_eq!((t.len(), s.window()), (16, 16));
        assert!((t[0] - (1.0 - 3.75 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[1] - (1.0 - 3.25 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[7] - (1.0 - 0.25 * CODE_SECONDS)).abs() < 1e-12);
        assert!((t[15] - (1.0 + 3.75 * CODE_SECONDS)).abs() < 1e-12);
        let t = window_times(1.0, settings(17, 2).audio_window_offsets());
        assert!((t[8] - 1.0).abs() < 1e-12 && (t[16] - (1.0 + 4.0 * CODE_SECONDS)).abs() < 1e-12);
    }

    #[test]
    fn the_authors_window_is_eleven_code_starts_from_five_before_to_five_after() {
        // Code from frame 60: first frame at 1.0 s, centre at 64 / 60 s.
        let s = Settings {
            audio_window_anchor: WindowAnchor::FirstFrame,
            ..settings(11, 1)
        };
        let t = window_times(code_centre(60), s.audio_window_offsets());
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
        let t = window_times(1.0, s.audio_window_offsets());
        assert_eq!(t, window_times(1.0, settings(9, 1).audio_window_offsets()));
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
        assert_eq!(s.audio_window_anchor, WindowAnchor::CodeCentre);
        assert!((Settings::default().text_radius_seconds() - 0.5).abs() < 1e-12);
        assert_eq!(Settings::text_radius_codes_of(0.5), 3.75);
        let bad = Settings {
            text_radius_codes: -1.0,
            ..Settings::default()
        };
        assert!(bad.check().is_err());
    }
}
