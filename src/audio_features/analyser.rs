//! One log-mel frame from `n_fft` samples, and the batch spectrogram of a whole signal.

use super::config::MelConfig;
use super::filterbank::Filterbank;
use crate::Result;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlannerScalar};
use std::sync::Arc;

/// The reusable state of the frame computation: window, filters, FFT plan and buffers.
///
/// The FFT is planned with RustFFT's scalar planner: its SIMD planners pick an algorithm by the
/// CPU's features, and a database built on one machine must give the same bits as the server's
/// test-side features on another.
pub struct MelAnalyser {
    config: MelConfig,
    window: Vec<f32>,
    filterbank: Filterbank,
    fft: Arc<dyn Fft<f32>>,
    buffer: Vec<Complex<f32>>,
    scratch: Vec<Complex<f32>>,
    power: Vec<f32>,
}

impl std::fmt::Debug for MelAnalyser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MelAnalyser")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl MelAnalyser {
    pub fn new(config: &MelConfig) -> Result<MelAnalyser> {
        config.check()?;
        let n = config.n_fft;
        let fft = FftPlannerScalar::new().plan_fft_forward(n);
        // The periodic Hann window (as torch.hann_window and librosa use).
        let window = (0..n)
            .map(|i| (0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos()) as f32)
            .collect();
        Ok(MelAnalyser {
            filterbank: Filterbank::new(config)?,
            window,
            buffer: vec![Complex::default(); n],
            scratch: vec![Complex::default(); fft.get_inplace_scratch_len()],
            power: vec![0.0; n / 2 + 1],
            fft,
            config: config.clone(),
        })
    }

    pub fn config(&self) -> &MelConfig {
        &self.config
    }

    /// Appends the `bands` log energies of the frame whose samples are `head` followed by `tail`
    /// (`n_fft` together; the split lets a stream pass its kept samples and the new chunk
    /// without copying them together first).
    pub(crate) fn push_frame(&mut self, head: &[f32], tail: &[f32], out: &mut Vec<f32>) {
        let samples = head.iter().chain(tail).take(self.config.n_fft);
        for ((b, &w), &x) in self.buffer.iter_mut().zip(&self.window).zip(samples) {
            *b = Complex::new(x * w, 0.0);
        }
        self.fft
            .process_with_scratch(&mut self.buffer, &mut self.scratch);
        for (p, b) in self.power.iter_mut().zip(&self.buffer) {
            *p = b.norm_sqr();
        }
        let start = out.len();
        out.resize(start + self.config.bands, 0.0);
        self.filterbank
            .log_energies(&self.power, self.config.floor, &mut out[start..]);
    }
}

/// The log-mel frames of a whole signal, frame after frame (`frame_count × bands` numbers).
pub fn mel_frames(config: &MelConfig, samples: &[f32]) -> Result<Vec<f32>> {
    let mut analyser = MelAnalyser::new(config)?;
    let frames = config.frame_count(samples.len());
    let mut out = Vec::with_capacity(frames * config.bands);
    for t in 0..frames {
        let start = t * config.hop;
        analyser.push_frame(&samples[start..start + config.n_fft], &[], &mut out);
    }
    Ok(out)
}
