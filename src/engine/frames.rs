//! Codes to frames, step by step, with the same result however the codes arrive.
//!
//! The VQ-VAE decoder is non-causal: a code's frames depend on codes on both sides
//! (`context_codes` each way, FORMATS.md). Decoding a whole sequence at once would make a
//! stream's frames wait for its end, so frames are decoded in chunks of one step (4 codes):
//! chunk `j` is decoded with up to `context_codes` codes before it and `lookahead_codes` codes
//! after it, and only its own 32 frames are kept. The preceding codes make the join with the
//! previous chunk smooth; the look-ahead lets the end of a chunk see where the motion goes next.
//! A chunk is decoded as soon as its look-ahead has arrived (or the codes have ended), and its
//! input depends only on the code sequence, so offline generation and a stream give the same
//! frames.

use crate::matching::matcher::STEP_CODES;
use crate::models::{Frame, VqvaeDecoder};
use crate::Result;

/// The default look-ahead: one step.
pub const DEFAULT_LOOKAHEAD_CODES: usize = STEP_CODES;

#[derive(Debug, Clone)]
pub struct FrameDecoder {
    decoder: VqvaeDecoder,
    lookahead: usize,
    context: usize,
    /// Codes from index `offset` on.
    codes: Vec<u32>,
    offset: usize,
    /// The next chunk to decode.
    next_chunk: usize,
    ended: bool,
}

impl FrameDecoder {
    pub fn new(decoder: VqvaeDecoder, lookahead_codes: usize) -> FrameDecoder {
        let context = decoder.params().context_codes;
        FrameDecoder {
            decoder,
            lookahead: lookahead_codes,
            context,
            codes: Vec::new(),
            offset: 0,
            next_chunk: 0,
            ended: false,
        }
    }

    /// Codes of look-ahead a chunk waits for.
    pub fn lookahead_codes(&self) -> usize {
        self.lookahead
    }

    fn total_codes(&self) -> usize {
        self.offset + self.codes.len()
    }

    /// Adds codes; returns the standardised frames that became final (a multiple of 32).
    pub fn push(&mut self, codes: &[u32]) -> Result<Vec<Frame>> {
        self.codes.extend_from_slice(codes);
        self.drain_ready()
    }

    /// No more codes: returns the frames of every chunk not yet decoded.
    pub fn finish(&mut self) -> Result<Vec<Frame>> {
        self.ended = true;
        self.drain_ready()
    }

    fn drain_ready(&mut self) -> Result<Vec<Frame>> {
        let mut out = Vec::new();
        loop {
            let start = self.next_chunk * STEP_CODES;
            let end = (start + STEP_CODES).min(self.total_codes());
            if start >= end || (end - start < STEP_CODES && !self.ended) {
                break;
            }
            let right = end + self.lookahead;
            if right > self.total_codes() && !self.ended {
                break;
            }
            let right = right.min(self.total_codes());
            let left = start.saturating_sub(self.context).max(self.offset);
            let input = &self.codes[left - self.offset..right - self.offset];
            let frames = self.decoder.decode(input)?;
            let per_code = self.decoder.params().downsample;
            let from = (start - left) * per_code;
            out.extend_from_slice(&frames[from..from + (end - start) * per_code]);
            self.next_chunk += 1;
            self.forget();
        }
        Ok(out)
    }

    /// Drops codes no later chunk reads.
    fn forget(&mut self) {
        let needed = (self.next_chunk * STEP_CODES).saturating_sub(self.context);
        if needed > self.offset {
            self.codes.drain(..needed - self.offset);
            self.offset = needed;
        }
    }
}
