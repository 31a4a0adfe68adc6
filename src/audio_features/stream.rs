//! The log-mel front end chunk by chunk: any chunking gives the batch frames, bit for bit.

use super::analyser::MelAnalyser;
use super::config::MelConfig;
use crate::Result;

/// Keeps the samples from the next frame's start on (fewer than `n_fft`, in a buffer allocated
/// once) and computes each frame as soon as its last sample arrives, with the same code and the
/// same samples as [`mel_frames`](super::mel_frames).
#[derive(Debug)]
pub struct MelStream {
    analyser: MelAnalyser,
    kept: Vec<f32>,
    frames: usize,
}

impl MelStream {
    pub fn new(config: &MelConfig) -> Result<MelStream> {
        Ok(MelStream {
            analyser: MelAnalyser::new(config)?,
            kept: Vec::with_capacity(config.n_fft),
            frames: 0,
        })
    }

    pub fn config(&self) -> &MelConfig {
        self.analyser.config()
    }

    /// Frames emitted so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Takes the next samples; appends every frame they complete to `out` (`bands` numbers each)
    /// and returns how many.
    pub fn push(&mut self, chunk: &[f32], out: &mut Vec<f32>) -> usize {
        let (n, hop) = (self.config().n_fft, self.config().hop);
        let kept = self.kept.len();
        let total = kept + chunk.len();
        let mut start = 0;
        let mut made = 0;
        // `start` indexes the kept samples followed by the chunk.
        while start + n <= total {
            if start < kept {
                let head = &self.kept[start..];
                let tail = &chunk[..n - head.len()];
                self.analyser.push_frame(head, tail, out);
            } else {
                let s = start - kept;
                self.analyser.push_frame(&chunk[s..s + n], &[], out);
            }
            made += 1;
            start += hop;
        }
        // Keep [start, total): fewer than n samples, as hop ≤ n.
        if start < kept {
            self.kept.drain(..start);
            self.kept.extend_from_slice(chunk);
        } else {
            self.kept.clear();
            self.kept.extend_from_slice(&chunk[start - kept..]);
        }
        self.frames += made;
        made
    }
}
