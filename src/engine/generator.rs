//! The matching half of the engine: planned steps in, chosen codes out, state carried along.

use super::plan::PlannedStep;
use crate::matching::matcher::{
    Controls, MatchData, Matcher, State, StepChoice, StepInput, STEP_CODES,
};
use crate::{Error, Result};

/// One step as it was decided.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    pub planned: PlannedStep,
    pub choice: StepChoice,
}

/// Chooses the codes of each step in turn over one database with one set of controls. Same
/// database, controls (seed included) and planned steps: same choices.
#[derive(Debug, Clone)]
pub struct Generator<'a> {
    data: MatchData<'a>,
    matcher: Matcher,
    state: State,
    controls: Controls,
}

impl<'a> Generator<'a> {
    /// Fails when the controls do not fit the database (unknown codes or joints, bad weights) or
    /// leave no segment to play.
    pub fn new(data: MatchData<'a>, controls: Controls) -> Result<Generator<'a>> {
        check_controls(&data, &controls)?;
        let state = State::initial(&data, &controls)?;
        let matcher = Matcher::new(&data);
        Ok(Generator {
            data,
            matcher,
            state,
            controls,
        })
    }

    pub fn controls(&self) -> &Controls {
        &self.controls
    }

    pub fn data(&self) -> &MatchData<'a> {
        &self.data
    }

    /// Matches `planned` with the embedding of its context (`None` without words, or when text
    /// is off); the cosine audio ablation reads the window's features from `planned`.
    pub fn step(&mut self, planned: PlannedStep, text: Option<&[f32]>) -> Result<StepRecord> {
        let input = StepInput {
            audio_window: &planned.audio_window,
            audio_features: planned.audio_features.as_deref(),
            text,
            state: &self.state,
        };
        let choice = self.matcher.step(&self.data, &input, &self.controls)?;
        self.state = self.state.advance(&self.data, &choice)?;
        Ok(StepRecord { planned, choice })
    }
}

/// Refuses controls a step would refuse, before the first step: weights that are not finite
/// and non-negative, codes or joints outside the database, and controls that leave no segment
/// of a whole step whose codes are all allowed.
fn check_controls(data: &MatchData, controls: &Controls) -> Result<()> {
    let mut allowed = vec![false; data.codebook_size()];
    if !controls.fill_mask(data, &mut allowed)? {
        return Ok(());
    }
    // A segment may start at p when a full step follows and all its codes are allowed.
    let mut run = 0usize;
    for p in (0..data.positions()).rev() {
        run = if allowed[data.code(p) as usize] {
            run + 1
        } else {
            0
        };
        if run >= STEP_CODES && data.has_step(p) {
            return Ok(());
        }
    }
    Err(Error::invalid(
        "no database segment satisfies the controls: the allowed, forbidden and height controls \
         leave no step whose codes are all allowed",
    ))
}
