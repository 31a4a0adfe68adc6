//! What one step leaves for the next.

use super::controls::{Controls, FirstCode};
use super::data::MatchData;
use super::{
    StepChoice, CODE_FRAMES, MAX_VELOCITY_DIM, N_PHASE, PHASE_DIM, STEP_CODES, STEP_FRAMES,
};
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The previous code c₋₁, the phase of the last 8 frames emitted, the velocity of the last
/// frame emitted (the first `velocity_dim` numbers; zeros when the database has none) and the
/// number of steps taken. Fixed size, so advancing allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    pub prev_code: u32,
    pub phase_tail: [[f32; PHASE_DIM]; N_PHASE],
    pub velocity_tail: [f32; MAX_VELOCITY_DIM],
    pub step: u64,
}

/// A deterministic generator for one purpose of one step of one seed.
pub(crate) fn rng_for(seed: u64, step: u64, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(purpose);
    rng.set_word_pos(u128::from(step) * 16);
    rng
}

/// Streams of [`rng_for`] and [`rng_for_many`].
pub(crate) const RNG_FIRST_CODE: u64 = 1;
pub(crate) const RNG_MISMATCHED: u64 = 2;
pub(crate) const RNG_TIES_AUDIO: u64 = 3;
pub(crate) const RNG_TIES_TEXT: u64 = 4;
pub(crate) const RNG_TIES_SUM: u64 = 5;

/// [`rng_for`] for purposes that draw many numbers a step: each step starts 2³² words into the
/// stream after the previous one (rather than 16), so the steps' draws never overlap.
pub(crate) fn rng_for_many(seed: u64, step: u64, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(purpose);
    rng.set_word_pos(u128::from(step) << 32);
    rng
}

impl State {
    /// The state before the first step: c₋₁ by `controls.first_code` and `controls.seed`; the
    /// phase tail and velocity are those of one database position holding c₋₁ (the first such
    /// position for [`FirstCode::MostFrequent`], a seeded pick among them for
    /// [`FirstCode::Random`]).
    pub fn initial(data: &MatchData, controls: &Controls) -> Result<State> {
        let p = data.parts();
        if p.codes.is_empty() {
            return Err(Error::mismatch("match data", "no code positions"));
        }
        let mut rng = rng_for(controls.seed, 0, RNG_FIRST_CODE);
        let code = match controls.first_code {
            FirstCode::MostFrequent => {
                let mut best = 0usize;
                for (c, &f) in p.frequency.iter().enumerate() {
                    if f > p.frequency[best] {
                        best = c;
                    }
                }
                best as u32
            }
            FirstCode::Random => {
                let c = data.codebook_size();
                let held = |code: u32| p.frequency[code as usize] > 0.0;
                let count = (0..c as u32).filter(|&k| held(k)).count();
                if count == 0 {
                    return Err(Error::mismatch(
                        "match data",
                        "no code has a frequency above 0",
                    ));
                }
                let pick = rng.random_range(0..count);
                (0..c as u32)
                    .filter(|&k| held(k))
                    .nth(pick)
                    .ok_or_else(|| Error::Internal("first code out of range".into()))?
            }
        };
        let holding = p.codes.iter().filter(|&&k| k == code).count();
        if holding == 0 {
            return Err(Error::mismatch(
                "match data",
                format!("the first code {code} occurs at no position"),
            ));
        }
        let nth = match controls.first_code {
            FirstCode::MostFrequent => 0,
            FirstCode::Random => rng.random_range(0..holding),
        };
        let position = p
            .codes
            .iter()
            .enumerate()
            .filter(|&(_, &k)| k == code)
            .nth(nth)
            .map(|(i, _)| i)
            .ok_or_else(|| Error::Internal("first position out of range".into()))?;
        let first = data.first_frame(position);
        Ok(State::at(
            data,
            code,
            first + CODE_FRAMES - N_PHASE,
            position,
            0,
        ))
    }

    /// The state after emitting `choice`: c₋₁ is its last code, the tails are those of its
    /// segment's last frames.
    pub fn advance(&self, data: &MatchData, choice: &StepChoice) -> Result<State> {
        let position = choice.position as usize;
        if position >= data.positions() || !data.has_step(position) {
            return Err(Error::invalid(format!(
                "step choice at position {position}, which starts no full step"
            )));
        }
        let last = position + STEP_CODES - 1;
        let tail_start = data.first_frame(position) + STEP_FRAMES - N_PHASE;
        Ok(State::at(
            data,
            data.code(last),
            tail_start,
            last,
            self.step + 1,
        ))
    }

    /// Phase from frame `tail_start` on and the last-frame velocity of `velocity_position`.
    fn at(
        data: &MatchData,
        code: u32,
        tail_start: usize,
        velocity_position: usize,
        step: u64,
    ) -> State {
        let mut state = State {
            prev_code: code,
            phase_tail: [[0.0; PHASE_DIM]; N_PHASE],
            velocity_tail: [0.0; MAX_VELOCITY_DIM],
            step,
        };
        for (i, frame) in state.phase_tail.iter_mut().enumerate() {
            frame.copy_from_slice(data.phase_frame(tail_start + i));
        }
        if let Some(v) = data.velocity_last(velocity_position) {
            state.velocity_tail[..v.len()].copy_from_slice(v);
        }
        state
    }
}
