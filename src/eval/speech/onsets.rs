//! Audio onsets: librosa's default `onset.onset_detect` (spectral flux on a dB mel spectrogram,
//! then `util.peak_pick`), rendered at the project's 16 kHz with the crate's log-mel front end.
//!
//! librosa 0.10, defaults, and where this departs:
//! - `onset_strength`: mel power spectrogram (librosa: `n_fft` 2048, hop 512 at 22.05 kHz,
//!   128 Slaney mels, centred frames; here: [`OnsetParams`] — `n_fft` 512 (32 ms), hop 160
//!   (10 ms) at 16 kHz, 32 HTK mels from 0 to 8 kHz, uncentred frames, the crate's
//!   [`MelConfig`]), `power_to_db` (`10·log10(max(S, 1e-10))`, clipped at `max − 80 dB`),
//!   the positive first difference at lag 1 with a max filter of size 1 (no filter), averaged
//!   over the bands; the first frame's value is 0.
//! - Times: librosa shifts the envelope by `n_fft / (2·hop)` frames so that a value is reported
//!   at the leading edge of the later frame of the difference; here frame `t` (samples
//!   `[t·hop, t·hop + n_fft)`) is reported at that leading edge exactly, `(t·hop + n_fft) / sr`.
//! - `onset_detect`: the envelope normalised to `[0, 1]` (minus its minimum, over its maximum),
//!   then [`peak_pick`] with `pre_max` 0.03 s, `post_max` 0.00 s + 1 frame, `pre_avg` 0.10 s,
//!   `post_avg` 0.10 s + 1 frame, `delta` 0.07, `wait` 0.03 s, each `⌊seconds · sr / hop⌋`
//!   frames as librosa computes them. No backtracking.

use crate::audio_features::{mel_frames, MelConfig};
use crate::corpus::resample::resample;
use crate::corpus::SAMPLE_RATE;
use crate::{Error, Result};
use serde::Serialize;

/// The onset detector's parameters (all stated in the report).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OnsetParams {
    pub sample_rate: u32,
    pub n_fft: usize,
    pub hop: usize,
    pub mel_bands: usize,
    /// `power_to_db`'s `amin` and `top_db`.
    pub amin: f32,
    pub top_db: f32,
    pub pre_max_s: f64,
    pub post_max_s: f64,
    pub pre_avg_s: f64,
    pub post_avg_s: f64,
    pub delta: f64,
    pub wait_s: f64,
}

impl Default for OnsetParams {
    fn default() -> Self {
        OnsetParams {
            sample_rate: SAMPLE_RATE,
            n_fft: 512,
            hop: 160,
            mel_bands: 32,
            amin: 1e-10,
            top_db: 80.0,
            pre_max_s: 0.03,
            post_max_s: 0.0,
            pre_avg_s: 0.10,
            post_avg_s: 0.10,
            delta: 0.07,
            wait_s: 0.03,
        }
    }
}

impl OnsetParams {
    fn mel(&self) -> MelConfig {
        MelConfig {
            sample_rate: self.sample_rate,
            n_fft: self.n_fft,
            hop: self.hop,
            bands: self.mel_bands,
            f_min: 0.0,
            f_max: f64::from(self.sample_rate) / 2.0,
            floor: self.amin,
        }
    }

    /// `⌊seconds · sr / hop⌋`, librosa's conversion of the peak picker's windows.
    fn frames(&self, seconds: f64) -> usize {
        (seconds * f64::from(self.sample_rate) / self.hop as f64).floor() as usize
    }

    /// The seconds that envelope frame `t` is reported at.
    pub fn frame_time(&self, t: usize) -> f64 {
        (t * self.hop + self.n_fft) as f64 / f64::from(self.sample_rate)
    }
}

/// Onset times in seconds of mono `samples` at `sample_rate` (resampled to 16 kHz first), with
/// [`OnsetParams::default`].
pub fn detect(samples: &[f32], sample_rate: u32) -> Result<Vec<f64>> {
    detect_with(samples, sample_rate, &OnsetParams::default())
}

/// [`detect`] with explicit parameters.
pub fn detect_with(samples: &[f32], sample_rate: u32, params: &OnsetParams) -> Result<Vec<f64>> {
    let samples = at_rate(samples, sample_rate, params)?;
    detect_at_rate(&samples, params)
}

/// `samples` at `params.sample_rate` (resampled when `sample_rate` differs).
pub fn at_rate(samples: &[f32], sample_rate: u32, params: &OnsetParams) -> Result<Vec<f32>> {
    if sample_rate == 0 {
        return Err(Error::invalid("onsets: a sample rate of 0"));
    }
    if sample_rate == params.sample_rate {
        Ok(samples.to_vec())
    } else {
        resample(samples, sample_rate, params.sample_rate)
    }
}

/// [`detect_with`] on samples already at `params.sample_rate`.
pub fn detect_at_rate(samples: &[f32], params: &OnsetParams) -> Result<Vec<f64>> {
    let envelope = onset_strength(samples, params)?;
    let normalised = normalise(&envelope);
    let peaks = peak_pick(
        &normalised,
        &PeakPick {
            pre_max: params.frames(params.pre_max_s),
            post_max: params.frames(params.post_max_s) + 1,
            pre_avg: params.frames(params.pre_avg_s),
            post_avg: params.frames(params.post_avg_s) + 1,
            delta: params.delta,
            wait: params.frames(params.wait_s),
        },
    );
    Ok(peaks.into_iter().map(|t| params.frame_time(t)).collect())
}

/// The onset strength envelope, one value per mel frame: the mean over bands of
/// `max(0, dB[t] − dB[t − 1])` (0 for the first frame), dB clipped at `max − top_db`.
pub fn onset_strength(samples: &[f32], params: &OnsetParams) -> Result<Vec<f64>> {
    let mel = params.mel();
    let bands = mel.bands;
    let frames = mel_frames(&mel, samples)?;
    // ln → dB: 10·log10(e) per natural-log unit.
    let to_db = 10.0 / std::f64::consts::LN_10;
    let db: Vec<f64> = frames.iter().map(|&v| f64::from(v) * to_db).collect();
    let top = db.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lowest = top - f64::from(params.top_db);
    let db: Vec<f64> = db.iter().map(|&v| v.max(lowest)).collect();
    let n = db.len() / bands;
    let mut envelope = vec![0.0; n];
    for t in 1..n {
        let (prev, cur) = (
            &db[(t - 1) * bands..t * bands],
            &db[t * bands..(t + 1) * bands],
        );
        let flux: f64 = cur.iter().zip(prev).map(|(c, p)| (c - p).max(0.0)).sum();
        envelope[t] = flux / bands as f64;
    }
    Ok(envelope)
}

/// `(x − min) / (max − min)`; all zeros when `x` is constant.
fn normalise(x: &[f64]) -> Vec<f64> {
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = hi - lo;
    x.iter()
        .map(|&v| if span > 0.0 { (v - lo) / span } else { 0.0 })
        .collect()
}

/// librosa `util.peak_pick`'s windows, in frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakPick {
    pub pre_max: usize,
    pub post_max: usize,
    pub pre_avg: usize,
    pub post_avg: usize,
    pub delta: f64,
    pub wait: usize,
}

/// librosa's `util.peak_pick`: frame `n` is a peak when `x[n] > 0`,
/// `x[n] = max(x[n − pre_max .. n + post_max))`,
/// `x[n] ≥ mean(x[n − pre_avg .. n + post_avg)) + delta` (both windows cut at the signal's
/// ends, as librosa's edge corrections do), and more than `wait` frames after the previous peak.
pub fn peak_pick(x: &[f64], p: &PeakPick) -> Vec<usize> {
    let n = x.len();
    let window = |i: usize, before: usize, after: usize| {
        let a = i.saturating_sub(before);
        let b = (i + after).min(n);
        &x[a..b.max(a)]
    };
    let mut peaks = Vec::new();
    let mut last: Option<usize> = None;
    for (i, &v) in x.iter().enumerate() {
        if v <= 0.0 {
            continue;
        }
        let maxed = window(i, p.pre_max, p.post_max).iter().all(|&w| w <= v);
        let avg = window(i, p.pre_avg, p.post_avg);
        let mean = avg.iter().sum::<f64>() / avg.len().max(1) as f64;
        let far = last.is_none_or(|l| i > l + p.wait);
        if maxed && v >= mean + p.delta && far {
            peaks.push(i);
            last = Some(i);
        }
    }
    peaks
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: PeakPick = PeakPick {
        pre_max: 1,
        post_max: 1,
        pre_avg: 2,
        post_avg: 2,
        delta: 0.1,
        wait: 1,
    };

    #[test]
    fn peak_pick_by_hand() {
        // x:      0    1    0.2  0.9  0    0.5  0.6  0
        // n = 1: max over [0, 2) = {0, 1} is 1 = x; mean over [0, 3) = 0.4, 1 ≥ 0.5 → peak.
        // n = 3: max over [2, 4) = 0.9 = x; mean over [1, 5) = 2.1 / 4 = 0.525, 0.9 ≥ 0.625,
        //        and 3 > 1 + wait → peak.
        // n = 5: max over [4, 6) = 0.5; mean over [3, 7) = 2.0 / 4 = 0.5, 0.5 < 0.6 → no.
        // n = 6: max over [5, 7) = 0.6 = x; mean over [4, 8) = 1.1 / 4 = 0.275, 0.6 ≥ 0.375,
        //        6 > 3 + 1 → peak. (post_max = 1 looks only backwards and at n itself.)
        let x = [0.0, 1.0, 0.2, 0.9, 0.0, 0.5, 0.6, 0.0];
        assert_eq!(peak_pick(&x, &P), vec![1, 3, 6]);
    }

    #[test]
    fn peak_pick_wait_drops_a_close_second_peak() {
        // Peaks candidates at 1 and 2 (x[2] = max of [1, 3) = {1, 1}); 2 is not > 1 + wait.
        let x = [0.0, 1.0, 1.0, 0.0, 0.0];
        assert_eq!(peak_pick(&x, &P), vec![1]);
    }

    #[test]
    fn default_windows_are_librosas_at_100_frames_per_second() {
        let p = OnsetParams::default();
        // 0.03 · 16000 / 160 = 3 (librosa floors: 0.03·100 = 3.0000000000000004 → 3).
        assert_eq!(p.frames(p.pre_max_s), 3);
        assert_eq!(p.frames(p.pre_avg_s), 10);
        assert_eq!(p.frames(p.post_max_s), 0);
        // Frame 0's leading edge: 512 samples = 32 ms.
        assert!((p.frame_time(0) - 0.032).abs() < 1e-12);
    }

    /// Silence (a noise floor near −90 dBFS) with 40 ms tone bursts at known times: each burst's start
    /// is found within one hop (10 ms), and nothing else.
    #[test]
    fn tone_bursts_are_found_within_one_hop() {
        let sr = 16_000u32;
        let starts = [0.5, 1.23, 1.9, 2.61];
        let mut x = vec![0.0f32; (3.2 * sr as f64) as usize];
        let mut state = 12345u32;
        for v in x.iter_mut() {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            *v = ((state >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * 6e-5;
        }
        for (k, &s) in starts.iter().enumerate() {
            let f = 440.0 * (k + 1) as f64;
            let a = (s * sr as f64) as usize;
            // A sharp start; a 10 ms raised-cosine fade at the end, so the end is no onset.
            let (len, fade) = (640, 160);
            for i in 0..len {
                let tail = (len - i).min(fade) as f64 / fade as f64;
                let gain = 0.5 - 0.5 * (std::f64::consts::PI * tail).cos();
                let tone = (std::f64::consts::TAU * f * i as f64 / sr as f64).sin();
                x[a + i] += (0.5 * gain * tone) as f32;
            }
        }
        let onsets = detect(&x, sr).unwrap();
        assert_eq!(onsets.len(), starts.len(), "{onsets:?}");
        for (o, s) in onsets.iter().zip(starts) {
            assert!((o - s).abs() <= 0.01, "onset {o} for a burst at {s}");
        }
    }

    #[test]
    fn clicks_at_another_rate_are_resampled_first() {
        // Single-sample clicks at 22.05 kHz; librosa's convention reports a click at the
        // leading edge of the first frame that holds it, so within one hop of it.
        let sr = 22_050u32;
        let clicks = [0.4, 0.95, 1.6];
        let mut x = vec![0.0f32; (2.0 * sr as f64) as usize];
        for &c in &clicks {
            let i = (c * sr as f64) as usize;
            x[i] = 0.9;
            x[i + 1] = -0.6;
        }
        let onsets = detect(&x, sr).unwrap();
        assert_eq!(onsets.len(), clicks.len(), "{onsets:?}");
        for (o, c) in onsets.iter().zip(clicks) {
            assert!((o - c).abs() <= 0.01, "onset {o} for a click at {c}");
        }
    }

    #[test]
    fn silence_has_no_onsets() {
        assert!(detect(&vec![0.0; 16_000], 16_000).unwrap().is_empty());
        assert!(detect(&[], 16_000).unwrap().is_empty());
        assert!(detect(&[0.0; 10], 0).is_err());
    }
}
