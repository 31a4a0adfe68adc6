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

/// Input samples per block; fewer at rates below 8,192 Hz (see [`block_len`]).
const CHUNK: usize = 4096;

/// Input samples per block at `from` Hz: [`CHUNK`], or at low rates the largest power of two
/// at most half a second, so that one block (and the silence [`StreamResampler::finish`] pads
/// the last one with) never stands for more than about a second of audio, whatever the rate.
fn block_len(from: u32) -> usize {
    CHUNK.min((from as usize).next_power_of_two() / 2).max(1)
}

/// Resamples mono `samples` from `from` Hz to `to` Hz.
pub fn resample(samples: &[f32], from: u32, to: u32) -> Result<Vec<f32>> {
    let mut r = StreamResampler::new(from, to)?;
    let mut out = r.push(samples)?;
    out.extend(r.finish()?);
    Ok(out)
}

/// [`resample`] fed in pieces: the input is cut into fixed blocks whatever the pieces, so the
/// output is exactly the batch output however the signal arrives.
pub struct StreamResampler {
    from: u32,
    to: u32,
    /// `None` when the rates are equal (a copy).
    inner: Option<Box<SincFixedIn<f32>>>,
    /// Input samples per block.
    block: usize,
    /// Input not yet processed, lead-in zeros included.
    pending: Vec<f32>,
    /// Input samples received.
    received: u64,
    /// Outputs still to drop at the start (the alignment), and outputs given so far.
    skip: usize,
    given: u64,
}

impl std::fmt::Debug for StreamResampler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamResampler")
            .field("from", &self.from)
            .field("to", &self.to)
            .field("received", &self.received)
            .finish()
    }
}

impl StreamResampler {
    pub fn new(from: u32, to: u32) -> Result<StreamResampler> {
        if from == 0 || to == 0 {
            return Err(Error::invalid(format!(
                "cannot resample from {from} Hz to {to} Hz"
            )));
        }
        let g = gcd(from, to) as usize;
        let (p, q) = (from as usize / g, to as usize / g);
        let inner = if from == to {
            None
        } else {
            let params = SincInterpolationParameters {
                sinc_len: 256,
                f_cutoff: 0.95,
                oversampling_factor: 256,
                interpolation: SincInterpolationType::Cubic,
                window: WindowFunction::BlackmanHarris2,
            };
            let r =
                SincFixedIn::<f32>::new(to as f64 / from as f64, 1.0, params, block_len(from), 1)
                    .map_err(|e| Error::Internal(format!("resampler: {e}")))?;
            Some(Box::new(r))
        };
        Ok(StreamResampler {
            from,
            to,
            inner,
            block: block_len(from),
            pending: vec![0.0; p - 1],
            received: 0,
            skip: q - 1,
            given: 0,
        })
    }

    /// Output samples the whole input gives: `round(N · to / from)`.
    fn wanted(&self) -> u64 {
        (self.received as f64 * self.to as f64 / self.from as f64).round() as u64
    }

    /// Adds input; returns the output samples that became final.
    pub fn push(&mut self, samples: &[f32]) -> Result<Vec<f32>> {
        self.received += samples.len() as u64;
        if self.inner.is_none() {
            self.given += samples.len() as u64;
            return Ok(samples.to_vec());
        }
        self.pending.extend_from_slice(samples);
        let mut out = Vec::new();
        while self.pending.len() >= self.block {
            self.process_block(&mut out)?;
        }
        Ok(out)
    }

    /// Ends the input: returns the rest of the output, padding the signal with silence.
    pub fn finish(&mut self) -> Result<Vec<f32>> {
        let mut out = Vec::new();
        if self.inner.is_none() {
            return Ok(out);
        }
        let wanted = self.wanted();
        while self.given < wanted {
            self.pending.resize(self.pending.len().max(self.block), 0.0);
            self.process_block(&mut out)?;
        }
        let extra = (self.given - wanted) as usize;
        out.truncate(out.len().saturating_sub(extra));
        self.given = wanted;
        Ok(out)
    }

    fn process_block(&mut self, out: &mut Vec<f32>) -> Result<()> {
        let Some(r) = self.inner.as_mut() else {
            return Ok(());
        };
        let block = r
            .process(&[&self.pending[..self.block]], None)
            .map_err(|e| Error::Internal(format!("resampler: {e}")))?;
        self.pending.drain(..self.block);
        let mut produced: &[f32] = &block[0];
        let dropped = self.skip.min(produced.len());
        produced = &produced[dropped..];
        self.skip -= dropped;
        out.extend_from_slice(produced);
        self.given += produced.len() as u64;
        Ok(())
    }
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
    fn pieces_give_the_batch_output() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for from in [8000, 22050, 44100, 48000] {
            let x = sine(300.0, from, 30_000);
            let whole = resample(&x, from, 16000).unwrap();
            let mut r = StreamResampler::new(from, 16000).unwrap();
            let (mut out, mut i) = (Vec::new(), 0);
            while i < x.len() {
                let n = rng.random_range(1..9000).min(x.len() - i);
                out.extend(r.push(&x[i..i + n]).unwrap());
                i += n;
            }
            out.extend(r.finish().unwrap());
            assert_eq!(out, whole, "{from} Hz");
        }
    }

    #[test]
    fn blocks_stand_for_at_most_about_a_second_whatever_the_rate() {
        assert_eq!(block_len(48_000), CHUNK);
        assert_eq!(block_len(8_000), CHUNK);
        assert_eq!(block_len(1), 1);
        for from in [1, 3, 100, 1000, 4000, 8000, 192_000] {
            assert!(block_len(from) as f64 / f64::from(from) <= 1.0, "{from} Hz");
        }
        // At 1 Hz, one sample is a second: its 16,000 outputs, not an hour of padding.
        let mut r = StreamResampler::new(1, 16000).unwrap();
        let mut out = r.push(&[0.5]).unwrap();
        assert!(out.len() <= 16_000, "{}", out.len());
        out.extend(r.finish().unwrap());
        assert_eq!(out.len(), 16_000);
    }

    #[test]
    fn same_rate_is_a_copy_and_zero_rates_fail() {
        assert_eq!(resample(&[0.5, -0.5], 16000, 16000).unwrap(), [0.5, -0.5]);
        assert!(resample(&[0.5], 0, 16000).is_err());
    }
}
