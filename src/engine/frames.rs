//! Codes to frames, step by step, with the same result however the codes arrive.
//!
//! The VQ-VAE decoder is non-causal: a code's frames depend on codes on both sides
//! (`context_codes` each way, FORMATS.md). Decoding a whole sequence at once would make a
//! stream's frames wait for its end, so frames are decoded in chunks of one step (4 codes):
//! chunk `j` is decoded with up to `context_codes` codes before it and `lookahead_codes` codes
//! after it, and only its own 32 frames are kept. The preceding codes carry the motion across the
//! join with the previous chunk; the look-ahead lets the end of a chunk see where the motion goes
//! next. Two decodes with different context still disagree a little where they meet, which shows
//! as a jolt at every join (join smoothness 3.8 on held-out synthetic takes decoded from their
//! own codes by the earlier 256-code VQ-VAE; 6.5 in `tests/reconstruct.rs`), so a chunk's first
//! [`JOIN_CROSSFADE_FRAMES`] frames (at most the look-ahead's frames; none without look-ahead)
//! are cross-faded from the previous decode's look-ahead frames, which cover the same codes.
//! The chunks within `context_codes` of the start are decoded after copies of the first code
//! (the pose held before the motion starts), so that frame 0 is not the decoder's edge.
//! A chunk is decoded as soon as its look-ahead has arrived (or the codes have ended), and its
//! input depends only on the code sequence, so offline generation and a stream give the same
//! frames.

use crate::matching::matcher::STEP_CODES;
use crate::models::{Frame, VqvaeDecoder};
use crate::Result;

/// The default look-ahead: one step.
pub const DEFAULT_LOOKAHEAD_CODES: usize = STEP_CODES;

/// Frames over which a chunk fades in from the previous decode (at most its look-ahead frames).
pub const JOIN_CROSSFADE_FRAMES: usize = 16;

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
    /// The previous decode's frames past its chunk: how that decode continued
    /// into the chunk that comes next (at most [`JOIN_CROSSFADE_FRAMES`]).
    ahead: Vec<Frame>,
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
            ahead: Vec::new(),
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
            // Chunks near the start lack codes before them: they are decoded after copies of
            // the first code, as if the speaker had held its pose (see `lead_codes`).
            let lead = lead_codes(start, self.context);
            let own = &self.codes[left - self.offset..right - self.offset];
            let input: Vec<u32> = match own.first() {
                Some(&first) if lead > 0 => std::iter::repeat_n(first, lead)
                    .chain(own.iter().copied())
                    .collect(),
                _ => own.to_vec(),
            };
            let frames = self.decoder.decode(&input)?;
            let per_code = self.decoder.params().downsample;
            let from = (lead + start - left) * per_code;
            let to = from + (end - start) * per_code;
            let at = out.len();
            out.extend_from_slice(&frames[from..to]);
            crossfade(&self.ahead, &mut out[at..]);
            self.ahead.clear();
            self.ahead
                .extend_from_slice(&frames[to..frames.len().min(to + JOIN_CROSSFADE_FRAMES)]);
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

/// Copies of the first code decoded before the chunk starting at code `start`, so that every
/// chunk has `context` codes before it. Without them the first frames would be the decoder's
/// edge, not the motion: frame 0 jumped several times the motion's largest frame steps to
/// frame 1. With them the motion starts from the first code's own pose, held.
fn lead_codes(start: usize, context: usize) -> usize {
    context.saturating_sub(start)
}

/// Fades a chunk in from `ahead`, the previous decode's version of its first frames: frame `i`
/// is `(1 − w)·ahead[i] + w·chunk[i]` with `w` rising smoothly from near 0 to near 1 over
/// `ahead.len()` frames, so that neither decode's edge shows at the join.
fn crossfade(ahead: &[Frame], chunk: &mut [Frame]) {
    let n = ahead.len() as f32 + 1.0;
    for (i, (frame, before)) in chunk.iter_mut().zip(ahead).enumerate() {
        let t = (i as f32 + 1.0) / n;
        let w = t * t * (3.0 - 2.0 * t);
        for (x, &b) in frame.iter_mut().zip(before) {
            *x = (1.0 - w) * b + w * *x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crossfade_starts_near_the_previous_decode_and_ends_on_the_chunk() {
        let ahead = vec![[1.0f32; crate::motion::FRAME_DIM]; 4];
        let mut chunk = vec![[0.0f32; crate::motion::FRAME_DIM]; 6];
        crossfade(&ahead, &mut chunk);
        // w = smoothstep(i + 1 / 5): 0.104, 0.352, 0.648, 0.896; frames past `ahead` untouched.
        let expect = [0.896f32, 0.648, 0.352, 0.104, 0.0, 0.0];
        for (frame, e) in chunk.iter().zip(expect) {
            assert!((frame[0] - e).abs() < 1e-6, "{} vs {e}", frame[0]);
            assert!(frame.iter().all(|&x| x == frame[0]));
        }
    }

    #[test]
    fn nothing_ahead_leaves_the_chunk_as_decoded() {
        let mut chunk = vec![[0.5f32; crate::motion::FRAME_DIM]; 3];
        crossfade(&[], &mut chunk);
        assert!(chunk.iter().flatten().all(|&x| x == 0.5));
    }
}
