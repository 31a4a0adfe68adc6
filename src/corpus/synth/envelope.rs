//! Energy measures on one word's audio: silence trimming and syllable-nucleus peaks.
//!
//! These define the word times. With `th` = [`TRIM_DB`] below the RMS of the word's loudest
//! 20 ms window (windows every 1 ms), a word starts at the first sample of magnitude ≥ √2·`th` in
//! the first window whose RMS reaches `th`, and ends after the last such sample in the last such
//! window. The window spans at least one pitch period, so the RMS does not flicker with the
//! voice's pulses; the sample search makes the boundary sharp within the window.

use super::phonemes::Syllables;

/// Trim threshold relative to the word's loudest 20 ms window.
pub const TRIM_DB: f32 = -30.0;
/// Trim window and hop, seconds.
pub const TRIM_WINDOW_S: f64 = 0.020;
pub const TRIM_HOP_S: f64 = 0.001;
/// Envelope window and hop, in seconds.
pub const ENV_WINDOW_S: f64 = 0.030;
pub const ENV_HOP_S: f64 = 0.005;
/// Two envelope maxima are separate nuclei only when the envelope dips this far between them.
const NUCLEUS_DIP_DB: f32 = -4.0;
/// Maxima quieter than this (relative to the word's loudest frame) are not nuclei.
const NUCLEUS_FLOOR_DB: f32 = -18.0;

pub fn db_to_gain(db: f32) -> f32 {
    10f32.powf(db / 20.0)
}

/// First and one-past-last sample of the sound (see the module docs); `None` for silence.
pub fn trim(samples: &[f32], rate: u32, db: f32) -> Option<(usize, usize)> {
    let window = ((TRIM_WINDOW_S * f64::from(rate)).round() as usize).max(1);
    let hop = ((TRIM_HOP_S * f64::from(rate)).round() as usize).max(1);
    let env = rms_envelope(samples, window, hop);
    let top = env.iter().fold(0f32, |m, v| m.max(*v));
    if top <= 1e-6 {
        return None;
    }
    let th = top * db_to_gain(db);
    let first = env.iter().position(|v| *v >= th)? * hop;
    let last = env.iter().rposition(|v| *v >= th)? * hop;
    let last_end = (last + window).min(samples.len());
    // A sound whose RMS is `th` peaks at about √2·`th`: samples below that are its quiet edge.
    let peak = th * std::f32::consts::SQRT_2;
    let start = first + samples[first..].iter().position(|v| v.abs() >= peak)?;
    let end = samples[..last_end].iter().rposition(|v| v.abs() >= peak)? + 1;
    Some((start, end.max(start + 1)))
}

/// RMS over `window` samples every `hop` samples; frame `k` covers `[k·hop, k·hop + window)`
/// (the last frames are zero-padded).
pub fn rms_envelope(samples: &[f32], window: usize, hop: usize) -> Vec<f32> {
    let hop = hop.max(1);
    let frames = samples.len().div_ceil(hop);
    (0..frames)
        .map(|k| {
            let a = k * hop;
            let b = (a + window).min(samples.len());
            let sum: f64 = samples[a..b].iter().map(|s| f64::from(*s).powi(2)).sum();
            (sum / window.max(1) as f64).sqrt() as f32
        })
        .collect()
}

/// Local maxima of the envelope that stand out as syllable nuclei: above the floor and
/// separated from their neighbours by a dip of at least [`NUCLEUS_DIP_DB`].
pub fn nuclei(env: &[f32]) -> Vec<usize> {
    let top = env.iter().fold(0f32, |m, v| m.max(*v));
    if top <= 0.0 {
        return Vec::new();
    }
    let floor = top * db_to_gain(NUCLEUS_FLOOR_DB);
    let mut peaks: Vec<usize> = (0..env.len())
        .filter(|&k| {
            let left = if k == 0 { 0.0 } else { env[k - 1] };
            let right = env.get(k + 1).copied().unwrap_or(0.0);
            env[k] >= floor && env[k] > left && env[k] >= right
        })
        .collect();
    // Merge neighbours without a deep enough dip, keeping the louder, until none is left.
    loop {
        let merge = peaks.windows(2).position(|w| {
            let dip = env[w[0]..=w[1]].iter().fold(f32::MAX, |m, v| m.min(*v));
            dip > env[w[0]].min(env[w[1]]) * db_to_gain(NUCLEUS_DIP_DB)
        });
        let Some(i) = merge else { break };
        let drop = if env[peaks[i]] >= env[peaks[i + 1]] {
            i + 1
        } else {
            i
        };
        peaks.remove(drop);
    }
    peaks
}

/// The time (seconds from the first sample) of the stressed syllable's energy peak: the
/// primary-stressed nucleus when the envelope shows as many nuclei as the phonemes have
/// syllables, otherwise the loudest envelope frame within the stressed syllable's share of the
/// word when it is cut into equal parts.
pub fn stressed_peak(samples: &[f32], rate: u32, syl: Syllables) -> f64 {
    let window = (ENV_WINDOW_S * f64::from(rate)).round() as usize;
    let hop = (ENV_HOP_S * f64::from(rate)).round() as usize;
    let env = rms_envelope(samples, window, hop);
    if env.is_empty() {
        return 0.0;
    }
    let found = nuclei(&env);
    let frame = if found.len() == syl.count {
        found[syl.primary.min(found.len() - 1)]
    } else {
        let n = syl.count.max(1);
        let k = syl.primary.min(n - 1);
        let a = env.len() * k / n;
        let b = (env.len() * (k + 1) / n).max(a + 1).min(env.len());
        (a..b)
            .max_by(|&x, &y| env[x].total_cmp(&env[y]).then(y.cmp(&x)))
            .unwrap_or(a)
    };
    // A frame's time is its window centre.
    ((frame * hop) as f64 + window as f64 / 2.0) / f64::from(rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(rate: u32, spans: &[(f64, f64, f32)], len: f64) -> Vec<f32> {
        let n = (len * f64::from(rate)) as usize;
        (0..n)
            .map(|i| {
                let t = i as f64 / f64::from(rate);
                spans
                    .iter()
                    .filter(|(a, b, _)| t >= *a && t < *b)
                    .map(|(a, b, g)| {
                        let w = (std::f64::consts::PI * (t - a) / (b - a)).sin();
                        g * (w * (2.0 * std::f64::consts::PI * 200.0 * t).sin()) as f32
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn trim_finds_the_sound() {
        // 1 kHz rate: 20-sample windows every sample. A burst at 100..140 over a −60 dB floor.
        let mut s = vec![0.0005; 100];
        s.extend([0.5f32, -0.5].repeat(20));
        s.extend(vec![0.0005; 50]);
        assert_eq!(trim(&s, 1000, -30.0), Some((100, 140)));
        assert_eq!(trim(&[0.0; 10], 1000, -30.0), None);
    }

    #[test]
    fn stressed_peak_picks_the_stressed_of_two_syllables() {
        let rate = 22050;
        // Two syllables: 0.05–0.20 s (quiet) and 0.25–0.45 s (loud).
        let s = tone(rate, &[(0.05, 0.20, 0.3), (0.25, 0.45, 0.8)], 0.5);
        let first = Syllables {
            count: 2,
            primary: 0,
            has_primary: true,
        };
        let second = Syllables {
            primary: 1,
            ..first
        };
        assert!((stressed_peak(&s, rate, first) - 0.125).abs() < 0.02);
        assert!((stressed_peak(&s, rate, second) - 0.35).abs() < 0.02);
        // Phonemes say three syllables: equal thirds, the middle third's loudest frame.
        let three = Syllables {
            count: 3,
            primary: 1,
            has_primary: true,
        };
        let t = stressed_peak(&s, rate, three);
        assert!((0.16..=0.36).contains(&t), "{t}");
    }
}
