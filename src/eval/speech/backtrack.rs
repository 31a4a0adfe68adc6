//! BEAT's audio beats: librosa onsets backtracked to the preceding minimum of the RMS energy
//! (`onset.onset_backtrack(onset_raw, rms[0])` in PantoMatrix's `alignment.load_audio`).
//!
//! The RMS frames are those of the onset detector (`n_fft`, `hop` of [`OnsetParams`], periodic
//! Hann window, uncentred); librosa's `feature.rms` of a windowed STFT is, by Parseval, the same
//! windowed energy up to a constant factor, which does not move its minima. A backtracked onset
//! is reported at its RMS frame's centre, `(t·hop + n_fft/2) / sr`, the time librosa's centred
//! frame index stands for.

use super::onsets::OnsetParams;

/// The RMS of each Hann-windowed frame `[t·hop, t·hop + n_fft)` of `samples`.
pub fn rms_frames(samples: &[f32], params: &OnsetParams) -> Vec<f64> {
    let (n, hop) = (params.n_fft, params.hop.max(1));
    if samples.len() < n || n == 0 {
        return Vec::new();
    }
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
        .collect();
    (0..=(samples.len() - n) / hop)
        .map(|t| {
            let frame = &samples[t * hop..t * hop + n];
            let energy: f64 = frame
                .iter()
                .zip(&window)
                .map(|(&x, w)| (f64::from(x) * w).powi(2))
                .sum();
            (energy / n as f64).sqrt()
        })
        .collect()
}

/// librosa's `onset_backtrack` minima: frames `i` with `e[i] ≤ e[i − 1]` and `e[i] < e[i + 1]`,
/// and frame 0 (so every event has one before it).
pub fn backtrack_minima(energy: &[f64]) -> Vec<usize> {
    let mut minima = vec![0];
    for i in 1..energy.len().saturating_sub(1) {
        if energy[i] <= energy[i - 1] && energy[i] < energy[i + 1] {
            minima.push(i);
        }
    }
    minima
}

/// Each event time moved back to the latest energy minimum whose frame time is at or before it
/// (`match_events(events, minima, right=False)`); `frame_time` maps a frame to seconds.
pub fn backtrack(events: &[f64], energy: &[f64], frame_time: impl Fn(usize) -> f64) -> Vec<f64> {
    let minima = backtrack_minima(energy);
    events
        .iter()
        .map(|&e| {
            let i = minima.partition_point(|&m| frame_time(m) <= e);
            frame_time(minima[i.saturating_sub(1)])
        })
        .collect()
}

/// Raw onset times moved back to the preceding RMS minimum, as BEAT's audio beats.
pub fn backtrack_rms(samples: &[f32], onsets: &[f64], params: &OnsetParams) -> Vec<f64> {
    let rms = rms_frames(samples, params);
    let rate = f64::from(params.sample_rate);
    backtrack(onsets, &rms, |t| {
        (t * params.hop) as f64 / rate + params.n_fft as f64 / (2.0 * rate)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_by_hand() {
        // e = 3 1 1 2 0 4 4: i = 1 (1 ≤ 3, 1 < 1? no); i = 2 (1 ≤ 1, 1 < 2) → 2; i = 4 (0 ≤ 2,
        // 0 < 4) → 4; i = 5 (4 ≤ 0? no). With frame 0: [0, 2, 4].
        let e = [3.0, 1.0, 1.0, 2.0, 0.0, 4.0, 4.0];
        assert_eq!(backtrack_minima(&e), vec![0, 2, 4]);
        // Frames at 0.1 s each: an event at 0.35 s goes back to frame 2 (0.2 s), one at 0.45 s
        // to frame 4 (0.4 s), one at 0.1 s to frame 0.
        let t = backtrack(&[0.35, 0.45, 0.1], &e, |i| i as f64 / 10.0);
        assert_eq!(t, vec![0.2, 0.4, 0.0]);
    }

    #[test]
    fn rms_of_a_constant_signal() {
        // x = 1 everywhere: RMS² = Σ w² / n = 3/8 for a periodic Hann window of any even n.
        let p = OnsetParams::default();
        let r = rms_frames(&vec![1.0; 1000], &p);
        // (1000 − 512) / 160 + 1 = 4 frames.
        assert_eq!(r.len(), 4);
        assert!((r[0] - (3.0f64 / 8.0).sqrt()).abs() < 1e-9, "{r:?}");
    }
}
