//! The matching half of the engine: planned steps in, chosen codes out, state carried along.

use super::plan::PlannedStep;
use crate::matching::matcher::{Controls, MatchData, Matcher, State, StepChoice, StepInput};
use crate::Result;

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
