//! Band-limited sample-rate conversion with rubato's windowed-sinc resampler, aligned so that
//! output sample `j` is the input signal at time `j / to` (no delay) and the output holds
//! `round(N · to / from)` samples.
//!
//! Alignment: rubato 0.16's `SincFixedIn` evaluates its output `m` at input position
//! `(m + 1)·t − 1` (t = from/to, plus a bias of 1/oversampling of an input sample, here 1/256),
//! starting from a zero history. With `from/to = p/q` in lowest terms, prefixing `p − 1` zeros and
//! dropping the first `q − 1` outputs puts output `j` exactly at input position `j·t`. The
//! alignment test in this module guards that against changes inside rubato.

use crate::{Error, Result};
use rubato::{
    Resampler, SincFixedIn, SincInterpolationParameters, SincInterpolationType, WindowFunction,
};

const CHUNK: usize = 4096;

/// Resamples mono `samples` from `from` Hz to `to` Hz.
pub fn resample(samples: &[f32], from: u32, to: u32) -> Result<Vec<f32>> {
    if from == 0 || to == 0 {
        return Err(Error::invalid(format!(
            "cannot resample from {from} Hz to {to} Hz"
        )));
    }
    if from == to {
        return Ok(samples.to_vec());
    }
    let want = (samples.len() as f64 * to as f64 / from as f64).round() as usize;
    let g = gcd(from, to) as usize;
    let (p, q) = (from as usize / g, to as usize / g);
    let (lead_in, skip) = (p - 1, q - 1);

    let params = SincInterpolationParameters {
        sinc_len: 256,
        f_cutoff: 0.95,
        oversampling_factor: 256,
        interpolation: SincInterpolationType::Cubic,
        window: WindowFunction::BlackmanHarris2,
    };
    let mut resampler = SincFixedIn::<f32>::new(to as f64 / from as f64, 1.0, params, CHUNK, 1)
        .map_err(|e| Error::Internal(format!("resampler: {e}")))?;

    let mut out = Vec::with_capacity(skip + want + CHUNK);
    let mut chunk = vec![0f32; CHUNK];
    let mut fed = 0usize; // input positions fed so far, lead-in included
    while out.len() < skip + want {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let i = fed + k;
            *slot = if i >= lead_in {
                samples.get(i - lead_in).copied().unwrap_or(0.0)
            } else {
                0.0
            };
        }
        fed += CHUNK;
        let block = resampler
            .process(&[&chunk], None)
            .map_err(|e| Error::Internal(format!("resampler: {e}")))?;
        out.extend_from_slice(&block[0]);
    }
    out.drain(..skip);
    out.truncate(want);
    Ok(out)
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn sine(freq: f64, rate: u32, n: usize) -> Vec<f32> {
        (0..n)
            .map(|i| (TAU * freq * i as f64 / rate as f64).sin() as f32)
            .collect()
    }

    #[test]
    fn lengths_are_rounded() {
        for (n, from, to, want) in [
            (44100, 44100, 16000, 16000),
            (1001, 48000, 16000, 334),
            (7, 8000, 16000, 14),
            (0, 22050, 16000, 0),
        ] {
            assert_eq!(resample(&vec![0.1; n], from, to).unwrap().len(), want);
        }
    }

    #[test]
    fn output_is_aligned_with_input_time() {
        for from in [8000, 22050, 44100, 48000, 44101] {
            let x = sine(440.0, from, from as usize);
            let y = resample(&x, from, 16000).unwrap();
            let expect = sine(440.0, 16000, y.len());
            let worst = y[400..y.len() - 400]
                .iter()
                .zip(&expect[400..])
                .map(|(a, b)| (a - b).abs())
                .fold(0f32, f32::max);
            assert!(worst < 5e-3, "{from} Hz: max error {worst}");
        }
    }

    #[test]
    fn same_rate_is_a_copy_and_zero_rates_fail() {
        assert_eq!(resample(&[0.5, -0.5], 16000, 16000).unwrap(), [0.5, -0.5]);
        assert!(resample(&[0.5], 0, 16000).is_err());
    }
}
