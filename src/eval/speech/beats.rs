//! Kinematic beats (local minima of the motion's speed) and their alignment with audio beats.
//!
//! - Bailando (Li et al. 2022, `utils/metrics_new.py` `calc_db` / `BA`): the mean joint speed per
//!   frame, `scipy.ndimage.gaussian_filter` with σ = 5 frames (60 fps), motion beats at
//!   `scipy.signal.argrelextrema(v, np.less)` (order 1); the score is averaged over the **music**
//!   beats: `BA = (1/|B_a|) Σ_{a ∈ B_a} exp(−min_{m ∈ B_m} (a − m)² / (2σ²))` with σ² = 9 frames²
//!   (σ = 3 frames = 0.05 s at 60 fps). Bailando's paper writes the same sum over the motion
//!   beats; [`motion_beat_alignment`] is that form.
//! - BEAT (Liu et al. 2022, PantoMatrix `utils/metric.py` `alignment`): per joint the speed's
//!   minima by `argrelextrema(v, np.less, order)` (order 2 at 15 fps in BEAT's trainer; later
//!   PantoMatrix code uses order 7 and keeps only minima above a mean-velocity threshold), the
//!   audio beats librosa onsets backtracked to the preceding RMS minimum, and `GAHR(pose, audio,
//!   σ = 0.3 s)`: again the mean over the **audio** beats of `exp(−min d² / (2σ²))`.
//!
//! Here both use one speed curve (the mean speed of the arm joints; BEAT scores one joint) and
//! the onsets of [`super::onsets`]: raw for Bailando's score, backtracked to the RMS minimum
//! ([`super::backtrack`]) for BEAT's. Bailando's music beats are a per-frame beat flag of its
//! dataset's music features; speech has no musical beat, so both use onsets.

use serde::Serialize;

/// Parameters of motion beats and of both alignment scores, in seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeatParams {
    /// Gaussian smoothing of the speed before its minima (Bailando: 5 frames at 60 fps).
    pub smooth_sigma_s: f64,
    /// A minimum must be below this many neighbours on each side (`argrelextrema`'s `order`).
    pub order: usize,
    /// Minima at or below this speed (cm/s) are dropped (BEAT's later threshold; 0: none).
    pub min_speed: f64,
    /// Bailando's σ: 3 frames at 60 fps.
    pub bailando_sigma_s: f64,
    /// BEAT's σ.
    pub beat_sigma_s: f64,
}

impl Default for BeatParams {
    fn default() -> Self {
        BeatParams {
            smooth_sigma_s: 5.0 / 60.0,
            order: 1,
            min_speed: 0.0,
            bailando_sigma_s: 3.0 / 60.0,
            beat_sigma_s: 0.3,
        }
    }
}

/// `scipy.ndimage.gaussian_filter1d(x, sigma)` with its defaults: a normalised kernel of radius
/// `⌊4σ + 0.5⌋`, edges extended by half-sample reflection (`d c b a | a b c d | d c b a`).
/// `sigma ≤ 0` returns `x` unchanged.
pub fn gaussian_filter(x: &[f64], sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 || x.is_empty() {
        return x.to_vec();
    }
    let radius = (4.0 * sigma + 0.5) as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let n = x.len() as isize;
    let at = |i: isize| {
        // Half-sample symmetric reflection, periodic with period 2n.
        let m = i.rem_euclid(2 * n);
        let j = if m < n { m } else { 2 * n - 1 - m };
        x[j as usize]
    };
    (0..n)
        .map(|i| {
            kernel
                .iter()
                .zip(-radius..=radius)
                .map(|(w, k)| w * at(i + k))
                .sum::<f64>()
                / total
        })
        .collect()
}

/// `argrelextrema(x, cmp, order)` with scipy's `mode='clip'`: `i` such that `cmp(x[i], x[j])`
/// for every `j` within `order` of `i`, indices clipped to the ends (so the ends never qualify).
fn extrema(x: &[f64], order: usize, cmp: impl Fn(f64, f64) -> bool) -> Vec<usize> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    (0..n)
        .filter(|&i| {
            (1..=order.max(1)).all(|k| {
                let (a, b) = (i.saturating_sub(k), (i + k).min(n - 1));
                cmp(x[i], x[a]) && cmp(x[i], x[b])
            })
        })
        .collect()
}

/// Strict local minima (`argrelextrema(x, np.less, order)`).
pub fn local_minima(x: &[f64], order: usize) -> Vec<usize> {
    extrema(x, order, |a, b| a < b)
}

/// Strict local maxima (`argrelextrema(x, np.greater, order)`).
pub fn local_maxima(x: &[f64], order: usize) -> Vec<usize> {
    extrema(x, order, |a, b| a > b)
}

/// Motion beats in seconds (frame index / fps) of a speed curve (cm/s per frame) with
/// [`BeatParams::default`]: the strict local minima of the speed smoothed by a Gaussian of
/// σ = 5/60 s (5 frames at 60 fps, Bailando's), order 1, no speed threshold.
pub fn motion_beats(speed: &[f64], fps: f64) -> Vec<f64> {
    motion_beats_with(speed, fps, &BeatParams::default())
}

/// [`motion_beats`] with explicit parameters.
pub fn motion_beats_with(speed: &[f64], fps: f64, p: &BeatParams) -> Vec<f64> {
    let smooth = gaussian_filter(speed, p.smooth_sigma_s * fps);
    local_minima(&smooth, p.order)
        .into_iter()
        .filter(|&i| p.min_speed <= 0.0 || smooth[i] > p.min_speed)
        .map(|i| i as f64 / fps)
        .collect()
}

/// `exp(−d² / (2σ²))` of the nearest `to` for each of `from`, averaged over `from`; 0 when
/// either list is empty.
fn nearest_score(from: &[f64], to: &[f64], sigma: f64) -> f64 {
    if from.is_empty() || to.is_empty() || sigma <= 0.0 {
        return 0.0;
    }
    let total: f64 = from
        .iter()
        .map(|&a| {
            let d2 = to
                .iter()
                .map(|&m| (a - m).powi(2))
                .fold(f64::INFINITY, f64::min);
            (-d2 / (2.0 * sigma * sigma)).exp()
        })
        .sum();
    total / from.len() as f64
}

/// Beat alignment as Bailando's `BA` and BEAT's `GAHR` compute it: for each audio beat, the
/// nearest motion beat's `exp(−(t_a − t_m)² / (2σ²))`, averaged over the audio beats (seconds;
/// Bailando σ = 0.05 s, BEAT σ = 0.3 s). 0 when either list is empty.
pub fn beat_alignment(audio_beats: &[f64], motion_beats: &[f64], sigma: f64) -> f64 {
    nearest_score(audio_beats, motion_beats, sigma)
}

/// The form Bailando's paper writes: averaged over the motion beats, each scored by its nearest
/// audio beat. 0 when either list is empty.
pub fn motion_beat_alignment(audio_beats: &[f64], motion_beats: &[f64], sigma: f64) -> f64 {
    nearest_score(motion_beats, audio_beats, sigma)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_filter_matches_scipy_by_hand() {
        // σ = 0.5: radius ⌊2.5⌋ = 2, weights e^{-2k²} for k = 0, ±1, ±2:
        // 1, 0.135335, 0.000335; total 1.271341.
        // x = [0, 0, 3, 0, 0], centre: 3 / 1.271341 = 2.359714.
        let y = gaussian_filter(&[0.0, 0.0, 3.0, 0.0, 0.0], 0.5);
        assert!((y[2] - 2.359714).abs() < 1e-5, "{y:?}");
        // Next to it: 3 · 0.135335 / 1.271341 = 0.319355.
        assert!((y[1] - 0.319355).abs() < 1e-5);
        // Reflection: x = [1, 2] extends to 2 1 | 1 2 | 2 1; y[0] =
        // (2·w2 + 1·w1 + 1·w0 + 2·w1 + 2·w2) / total = (1 + 3·0.135335 + 4·0.000335) / 1.271341.
        let y = gaussian_filter(&[1.0, 2.0], 0.5);
        let expect = (1.0 + 3.0 * 0.135335 + 4.0 * 0.000335) / 1.271341;
        assert!((y[0] - expect).abs() < 1e-5, "{y:?}");
        assert_eq!(gaussian_filter(&[1.0, 5.0], 0.0), vec![1.0, 5.0]);
    }

    #[test]
    fn extrema_are_strict_and_skip_the_ends() {
        let x = [1.0, 0.0, 2.0, 2.0, 1.0, 3.0, 0.5];
        // 1 (0 < 1, 2) and 4 (1 < 2, 3); 0 and 6 are ends; 2, 3 are a plateau.
        assert_eq!(local_minima(&x, 1), vec![1, 4]);
        assert_eq!(local_maxima(&x, 1), vec![5]);
        // order 2: 1 needs x[1] < x[0], x[2], x[3] (clipped x[-1] = x[0]): yes; 4 needs
        // x[4] < x[2], x[3], x[5], x[6] = 0.5: no.
        assert_eq!(local_minima(&x, 2), vec![1]);
    }

    #[test]
    fn motion_beats_of_a_sampled_cosine() {
        // speed = 10 + 10 cos(2π t) at 30 fps over 3 s: minima at t = 0.5, 1.5, 2.5 s
        // (smoothing a symmetric dip keeps it in place).
        let fps = 30.0;
        let speed: Vec<f64> = (0..90)
            .map(|i| 10.0 + 10.0 * (std::f64::consts::TAU * i as f64 / fps).cos())
            .collect();
        let beats = motion_beats(&speed, fps);
        assert_eq!(beats.len(), 3, "{beats:?}");
        for (b, t) in beats.iter().zip([0.5, 1.5, 2.5]) {
            assert!((b - t).abs() < 1e-9, "{b} vs {t}");
        }
    }

    #[test]
    fn beat_alignment_by_hand() {
        // audio 1.0 and 2.0, motion 1.1 and 3.0, σ = 0.1:
        // 1.0 → 1.1: d² = 0.01, exp(−0.01 / 0.02) = e^{−0.5} = 0.606531;
        // 2.0 → 1.1 or 3.0: d² = 0.81, exp(−40.5) ≈ 0. Mean: 0.303265.
        let s = beat_alignment(&[1.0, 2.0], &[1.1, 3.0], 0.1);
        assert!((s - 0.303265).abs() < 1e-6, "{s}");
        // Over the motion beats: 1.1 → 1.0: 0.606531; 3.0 → 2.0: e^{−50} ≈ 0. Mean 0.303265;
        // with motion [1.1] alone: 0.606531.
        let s = motion_beat_alignment(&[1.0, 2.0], &[1.1], 0.1);
        assert!((s - 0.606531).abs() < 1e-6, "{s}");
        // The audio-side form with motion [1.1]: (0.606531 + e^{−40.5}) / 2.
        let s = beat_alignment(&[1.0, 2.0], &[1.1], 0.1);
        assert!((s - 0.303265).abs() < 1e-6, "{s}");
        assert_eq!(beat_alignment(&[], &[1.0], 0.1), 0.0);
        assert_eq!(beat_alignment(&[1.0], &[], 0.1), 0.0);
    }
}
