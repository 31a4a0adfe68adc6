//! The log-mel front end's parameters, as a database header records them.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The most mel bands a front end may have (a position's vector is `bands × window` numbers).
pub const MAX_BANDS: usize = 32;

/// A log-mel spectrogram: frame `t` is the Hann-windowed power spectrum of samples
/// `[t·hop, t·hop + n_fft)` (no centre padding), summed by `bands` triangular HTK-mel filters
/// between `f_min` and `f_max`, then `ln(max(energy, floor))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MelConfig {
    pub sample_rate: u32,
    /// Samples per frame, and the FFT's length.
    pub n_fft: usize,
    /// Samples between frame starts.
    pub hop: usize,
    pub bands: usize,
    /// Lower edge of the first filter and upper edge of the last, in Hz.
    pub f_min: f64,
    pub f_max: f64,
    /// Band energies below this read as this before the log.
    pub floor: f32,
}

impl Default for MelConfig {
    /// 25 ms frames every 10 ms (100 frames/s, the audio quantizer's token rate) at 16 kHz,
    /// 24 bands up to Nyquist. The floor, 1e-6, is about the energy of 16-bit quantisation noise
    /// in a band, so that digital silence and the noise floor of a recording read alike.
    fn default() -> Self {
        MelConfig {
            sample_rate: crate::corpus::SAMPLE_RATE,
            n_fft: 400,
            hop: 160,
            bands: 24,
            f_min: 0.0,
            f_max: 8000.0,
            floor: 1e-6,
        }
    }
}

/// HTK's mel scale.
pub fn hz_to_mel(hz: f64) -> f64 {
    2595.0 * (1.0 + hz / 700.0).log10()
}

pub fn mel_to_hz(mel: f64) -> f64 {
    700.0 * (10f64.powf(mel / 2595.0) - 1.0)
}

impl MelConfig {
    /// Refuses parameters the front end cannot work with.
    pub fn check(&self) -> Result<()> {
        let nyquist = f64::from(self.sample_rate) / 2.0;
        let problem = if self.sample_rate == 0 {
            Some("a sample rate of 0".to_string())
        } else if self.n_fft < 2 {
            Some(format!("n_fft {} (at least 2)", self.n_fft))
        } else if self.hop == 0 || self.hop > self.n_fft {
            Some(format!("hop {} (1 to n_fft = {})", self.hop, self.n_fft))
        } else if self.bands == 0 || self.bands > MAX_BANDS {
            Some(format!("{} bands (1 to {MAX_BANDS})", self.bands))
        } else if !(0.0 <= self.f_min && self.f_min < self.f_max && self.f_max <= nyquist) {
            Some(format!(
                "filters from {} Hz to {} Hz (0 ≤ f_min < f_max ≤ {nyquist})",
                self.f_min, self.f_max
            ))
        } else if !(self.floor.is_finite() && self.floor > 0.0) {
            Some(format!("floor {} (positive)", self.floor))
        } else {
            None
        };
        match problem {
            Some(p) => Err(Error::invalid(format!("log-mel front end: {p}"))),
            None => Ok(()),
        }
    }

    /// Frames of a signal of `samples` samples: `⌊(samples − n_fft) / hop⌋ + 1`, none below one
    /// frame (the audio quantizer's rule).
    pub fn frame_count(&self, samples: usize) -> usize {
        if samples < self.n_fft || self.hop == 0 {
            0
        } else {
            (samples - self.n_fft) / self.hop + 1
        }
    }

    /// The time (seconds) frame `t` is centred at: `(t·hop + n_fft/2) / sample_rate`.
    pub fn frame_centre(&self, t: usize) -> f64 {
        (t as f64 * self.hop as f64 + self.n_fft as f64 / 2.0) / f64::from(self.sample_rate)
    }

    /// The frame centred nearest `time`, not limited at the end (`sampling::token_at`'s rule
    /// before its clamp); times before the first frame's centre give frame 0.
    pub fn nearest_frame(&self, time: f64) -> usize {
        let rate = f64::from(self.sample_rate);
        let t = (time * rate - self.n_fft as f64 / 2.0) / self.hop as f64;
        if t.is_nan() || t <= 0.0 {
            0
        } else {
            t.round() as usize
        }
    }

    /// The `bands + 2` filter edges in Hz, equally spaced on the mel scale: filter `m` rises from
    /// edge `m` to edge `m + 1` and falls to edge `m + 2`.
    pub fn filter_edges(&self) -> Vec<f64> {
        let (lo, hi) = (hz_to_mel(self.f_min), hz_to_mel(self.f_max));
        let n = self.bands + 1;
        (0..=n)
            .map(|i| mel_to_hz(lo + (hi - lo) * i as f64 / n as f64))
            .collect()
    }

    /// The peak frequency of each band, in Hz.
    pub fn band_centres(&self) -> Vec<f64> {
        self.filter_edges()[1..=self.bands].to_vec()
    }

    /// `ln(floor)`: what a silent band reads.
    pub fn log_floor(&self) -> f32 {
        self.floor.ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_valid_and_runs_at_the_token_rate() {
        let c = MelConfig::default();
        c.check().expect("valid");
        assert_eq!(c.frame_count(16000), 98);
        assert_eq!(c.frame_count(399), 0);
        assert!((c.frame_centre(10) - 0.1125).abs() < 1e-12);
        assert_eq!(c.nearest_frame(0.1125), 10);
        assert_eq!(c.nearest_frame(0.1125 + 0.006), 11);
        assert_eq!(c.nearest_frame(-1.0), 0);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let bad = [
            MelConfig {
                bands: 33,
                ..MelConfig::default()
            },
            MelConfig {
                hop: 401,
                ..MelConfig::default()
            },
            MelConfig {
                f_max: 9000.0,
                ..MelConfig::default()
            },
            MelConfig {
                floor: 0.0,
                ..MelConfig::default()
            },
        ];
        for c in bad {
            assert!(c.check().is_err(), "{c:?}");
        }
    }

    #[test]
    fn the_mel_scale_round_trips() {
        for hz in [0.0, 100.0, 1000.0, 8000.0] {
            assert!((mel_to_hz(hz_to_mel(hz)) - hz).abs() < 1e-9);
        }
        assert!((hz_to_mel(1000.0) - 1000.0).abs() < 0.1);
    }
}
