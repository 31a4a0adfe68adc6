//! The matching step over reusable scratch: pose ranks, the audio pass, the text pass, the pick
//! by weighted rank sum, phase guidance.

use super::audio::{cosine_min, levenshtein_min};
use super::candidates::{Passes, Source};
use super::controls::{Ablation, AudioMetric, Controls, TieOrder};
use super::data::MatchData;
use super::phase::{phase_distance, velocity_distance};
use super::pose::{frequency_order, ranks_from_order};
use super::rank::{ranks_f32, ranks_u32, TieBreak};
use super::sliding::{sliding_min, SlidingScratch};
use super::state::{
    rng_for, rng_for_many, State, RNG_MISMATCHED, RNG_TIES_AUDIO, RNG_TIES_SUM, RNG_TIES_TEXT,
};
use super::text::text_min;
use super::{Candidate, Modality, StepChoice, StepInput, STEP_CODES};
use crate::matching::levenshtein::{QueryMasks, MAX_QUERY_LEN, NO_POSITION};
use crate::{Error, Result};
use rand::Rng;

/// The scratch of a step, sized for one database: after [`Matcher::new`] a step allocates
/// nothing (a database of another size resizes it once).
#[derive(Debug, Clone)]
pub struct Matcher {
    pub(super) allowed: Vec<bool>,
    /// Per position, under restricting controls: a full step starts there and all its codes are
    /// allowed.
    pub(super) segment_ok: Vec<bool>,
    pub(super) pose_rank: Vec<u32>,
    pub(super) freq_rank: Vec<u32>,
    pub(super) freq_order: Vec<u16>,
    /// Address and length of the frequency slice `freq_order` was computed from.
    pub(super) freq_source: (usize, usize),
    pub(super) audio_dist_u32: Vec<u32>,
    pub(super) audio_dist: Vec<f32>,
    pub(super) audio_pos: Vec<u32>,
    pub(super) audio_rank: Vec<u32>,
    pub(super) text_dist: Vec<f32>,
    pub(super) text_pos: Vec<u32>,
    pub(super) text_rank: Vec<u32>,
    pub(super) sentence_dist: Vec<f32>,
    /// One bit per sentence: its exact text distance is in `sentence_dist` (compact text pass).
    pub(super) sentence_scored: Vec<u64>,
    pub(super) score: Vec<f64>,
    pub(super) order: Vec<u32>,
    pub(super) buckets: Vec<u32>,
    /// The step's order of equal audio distances, text distances and rank sums.
    pub(super) audio_ties: TieBreak,
    pub(super) text_ties: TieBreak,
    pub(super) sum_ties: TieBreak,
    pub(super) masks: QueryMasks,
    /// Scratch of the sliding audio pass, when the data has an audio index (else empty).
    pub(super) sliding: SlidingScratch,
}

impl Matcher {
    pub fn new(data: &MatchData) -> Matcher {
        let mut m = Matcher {
            allowed: Vec::new(),
            segment_ok: Vec::new(),
            pose_rank: Vec::new(),
            freq_rank: Vec::new(),
            freq_order: Vec::new(),
            freq_source: (0, usize::MAX),
            audio_dist_u32: Vec::new(),
            audio_dist: Vec::new(),
            audio_pos: Vec::new(),
            audio_rank: Vec::new(),
            text_dist: Vec::new(),
            text_pos: Vec::new(),
            text_rank: Vec::new(),
            sentence_dist: Vec::new(),
            sentence_scored: Vec::new(),
            score: Vec::new(),
            order: Vec::new(),
            buckets: Vec::new(),
            audio_ties: TieBreak::default(),
            text_ties: TieBreak::default(),
            sum_ties: TieBreak::default(),
            masks: QueryMasks::new(),
            sliding: SlidingScratch::default(),
        };
        m.fit(data);
        m
    }

    /// The total capacity of the scratch, in elements: constant across steps on one database.
    pub fn scratch_capacity(&self) -> usize {
        self.allowed.capacity()
            + self.segment_ok.capacity()
            + self.pose_rank.capacity()
            + self.freq_rank.capacity()
            + self.freq_order.capacity()
            + self.audio_dist_u32.capacity()
            + self.audio_dist.capacity()
            + self.audio_pos.capacity()
            + self.audio_rank.capacity()
            + self.text_dist.capacity()
            + self.text_pos.capacity()
            + self.text_rank.capacity()
            + self.sentence_dist.capacity()
            + self.sentence_scored.capacity()
            + self.score.capacity()
            + self.order.capacity()
            + self.buckets.capacity()
            + self.audio_ties.capacity()
            + self.text_ties.capacity()
            + self.sum_ties.capacity()
            + self.sliding.capacity()
    }

    fn fit(&mut self, data: &MatchData) {
        let c = data.codebook_size();
        if self.allowed.len() != c {
            self.allowed = vec![true; c];
            self.pose_rank = vec![0; c];
            self.freq_rank = vec![0; c];
            self.freq_order = Vec::with_capacity(c);
            self.audio_dist_u32 = vec![0; c];
            self.audio_dist = vec![0.0; c];
            self.audio_pos = vec![0; c];
            self.audio_rank = vec![0; c];
            self.text_dist = vec![0.0; c];
            self.text_pos = vec![0; c];
            self.text_rank = vec![0; c];
            self.score = vec![0.0; c];
            self.order = Vec::with_capacity(c);
            self.freq_source = (0, usize::MAX);
        }
        for ties in [
            &mut self.audio_ties,
            &mut self.text_ties,
            &mut self.sum_ties,
        ] {
            ties.fit(c);
        }
        if self.segment_ok.len() != data.positions() {
            self.segment_ok = vec![false; data.positions()];
        }
        if self.sentence_dist.len() != data.sentence_count() {
            self.sentence_dist = vec![0.0; data.sentence_count()];
            self.sentence_scored = vec![0; data.sentence_count().div_ceil(64)];
        }
        // A Levenshtein distance is at most the longer string's length; one more bucket holds
        // the codes never seen.
        let buckets = MAX_QUERY_LEN.max(data.window()) + 2;
        if self.buckets.len() != buckets {
            self.buckets = vec![0; buckets];
        }
        if let Some(index) = data.audio_index() {
            self.sliding.fit(index);
        }
        let frequency = data.parts().frequency;
        let source = (frequency.as_ptr() as usize, frequency.len());
        if self.freq_source != source {
            frequency_order(frequency, &mut self.freq_order);
            self.freq_source = source;
        }
    }

    /// One step: the codes to emit after `input.state` for `input`'s speech.
    ///
    /// The story of a step: [`rank_pose`](Self::rank_pose) ranks the allowed codes by how well
    /// they follow the previous one and by how rare they are; [`audio_pass`](Self::audio_pass)
    /// and [`text_pass`](Self::text_pass) rank them by their best audio and text distances;
    /// [`pick`](Self::pick) takes the candidates with the best weighted rank sums; and
    /// [`guide_by_phase`] keeps the one that joins the motion so far more smoothly.
    pub fn step(
        &mut self,
        data: &MatchData,
        input: &StepInput,
        controls: &Controls,
    ) -> Result<StepChoice> {
        self.fit(data);
        let state = input.state;
        let prev = state.prev_code as usize;
        if prev >= data.codebook_size() {
            return Err(Error::invalid(format!(
                "previous code {prev} of a codebook of {}",
                data.codebook_size()
            )));
        }
        let eligibility = self.restrict_segments(data, controls)?;
        self.rank_pose(data, prev);
        let ablation = controls.ablation;
        if ablation.mismatched {
            return self.random_segment(data, eligibility, controls, state.step);
        }
        if ablation.audio {
            self.audio_pass(data, input, controls, eligibility)?;
        }
        let passes = Passes {
            audio: ablation.audio,
            text: self.text_pass(data, input, controls, eligibility)?,
        };
        let (first, second) = self.pick(data, controls, eligibility, passes, state.step)?;
        guide_by_phase(data, state, ablation, first, second)
    }

    /// Fills `allowed` from the controls and, where they restrict codes, `segment_ok`: a segment
    /// may start at p when a full step follows and all its codes are allowed.
    fn restrict_segments(&mut self, data: &MatchData, controls: &Controls) -> Result<Eligibility> {
        if !controls.fill_mask(data, &mut self.allowed)? {
            return Ok(Eligibility::EveryStep);
        }
        // The allowed codes in a row from p on; a step's positions are consecutive.
        let allowed = &self.allowed;
        let mut run = 0usize;
        for (p, ok) in self.segment_ok.iter_mut().enumerate().rev() {
            run = if allowed[data.code(p) as usize] {
                run + 1
            } else {
                0
            };
            *ok = data.has_step(p) && run >= STEP_CODES;
        }
        Ok(Eligibility::AllowedSegments)
    }

    /// The pose ranks (how closely each allowed code follows `prev`, from the database's
    /// code-distance order) and the frequency ranks (rarer codes first).
    fn rank_pose(&mut self, data: &MatchData, prev: usize) {
        ranks_from_order(data.pose_order(prev), &self.allowed, &mut self.pose_rank);
        ranks_from_order(&self.freq_order, &self.allowed, &mut self.freq_rank);
    }

    /// The mismatched baseline: a random eligible segment, drawn from the seed and the step.
    fn random_segment(
        &self,
        data: &MatchData,
        eligibility: Eligibility,
        controls: &Controls,
        step: u64,
    ) -> Result<StepChoice> {
        let eligible = eligible(data, &self.segment_ok, eligibility);
        let count = (0..data.positions()).filter(|&p| eligible(p)).count();
        if count == 0 {
            return Err(no_segment());
        }
        let pick = rng_for(controls.seed, step, RNG_MISMATCHED).random_range(0..count);
        let position = (0..data.positions())
            .filter(|&p| eligible(p))
            .nth(pick)
            .ok_or_else(no_segment)?;
        let code = data.code(position) as usize;
        let first = Candidate {
            modality: Modality::Random,
            code: code as u32,
            position: position as u32,
            order: 0,
            pose_rank: self.pose_rank[code],
            frequency_rank: self.freq_rank[code],
            frequency_term: f64::from(self.freq_rank[code]) * f64::from(controls.frequency_weight),
            audio: None,
            text: None,
            score: 0.0,
            phase_distance: None,
            velocity_distance: None,
        };
        Ok(StepChoice {
            codes: data.segment(position),
            position: position as u32,
            winner: Modality::Random,
            first,
            second: None,
        })
    }

    /// Per code, the smallest audio distance to the test window over its eligible positions
    /// (Levenshtein between token windows, or cosine between features in that ablation), and
    /// the audio ranks.
    fn audio_pass(
        &mut self,
        data: &MatchData,
        input: &StepInput,
        controls: &Controls,
        eligibility: Eligibility,
    ) -> Result<()> {
        let step = input.state.step;
        let eligible = eligible(data, &self.segment_ok, eligibility);
        match controls.ablation.audio_metric {
            AudioMetric::Levenshtein => {
                if input.audio_window.len() != data.window() {
                    return Err(Error::invalid(format!(
                        "audio window of {} symbols, the database's windows have {}",
                        input.audio_window.len(),
                        data.window()
                    )));
                }
                if let Some(index) = data.audio_index() {
                    let restricted = eligibility == Eligibility::AllowedSegments;
                    sliding_min(
                        index,
                        input.audio_window,
                        restricted.then_some(self.segment_ok.as_slice()),
                        &mut self.sliding,
                        &mut self.audio_dist_u32,
                        &mut self.audio_pos,
                    )?;
                } else {
                    self.masks.set_query(input.audio_window)?;
                    levenshtein_min(
                        data,
                        &self.masks,
                        eligible,
                        &mut self.audio_dist_u32,
                        &mut self.audio_pos,
                    )?;
                }
                draw_ties(&mut self.audio_ties, controls, step, RNG_TIES_AUDIO);
                ranks_u32(
                    &self.audio_dist_u32,
                    &self.allowed,
                    &self.audio_ties,
                    &mut self.buckets,
                    &mut self.audio_rank,
                );
                for (out, &d) in self.audio_dist.iter_mut().zip(&self.audio_dist_u32) {
                    *out = if d == u32::MAX {
                        f32::INFINITY
                    } else {
                        d as f32
                    };
                }
            }
            AudioMetric::Cosine => {
                let query = input.audio_features.ok_or_else(|| {
                    Error::invalid(
                        "the cosine audio ablation needs the test window's audio features",
                    )
                })?;
                cosine_min(
                    data,
                    query,
                    eligible,
                    &mut self.audio_dist,
                    &mut self.audio_pos,
                )?;
                draw_ties(&mut self.audio_ties, controls, step, RNG_TIES_AUDIO);
                ranks_f32(
                    &self.audio_dist,
                    &self.allowed,
                    &self.audio_ties,
                    &mut self.order,
                    &mut self.audio_rank,
                );
            }
        }
        Ok(())
    }

    /// Per code, the smallest cosine distance between the text context and the sentences of its
    /// eligible positions, and the text ranks. Returns whether text counts this step: only with
    /// the text pass on, a context, and an eligible position that has words.
    fn text_pass(
        &mut self,
        data: &MatchData,
        input: &StepInput,
        controls: &Controls,
        eligibility: Eligibility,
    ) -> Result<bool> {
        let Some(query) = input.text.filter(|_| controls.ablation.text) else {
            return Ok(false);
        };
        let text_on = match eligibility {
            // `text_min` counts only positions where a full step starts: without restricting
            // controls all of them are eligible, and the check per position can go.
            Eligibility::EveryStep => text_min(
                data,
                query,
                |_| true,
                &mut self.sentence_dist,
                &mut self.sentence_scored,
                &mut self.text_dist,
                &mut self.text_pos,
            )?,
            Eligibility::AllowedSegments => text_min(
                data,
                query,
                eligible(data, &self.segment_ok, eligibility),
                &mut self.sentence_dist,
                &mut self.sentence_scored,
                &mut self.text_dist,
                &mut self.text_pos,
            )?,
        };
        if text_on {
            let step = input.state.step;
            draw_ties(&mut self.text_ties, controls, step, RNG_TIES_TEXT);
            ranks_f32(
                &self.text_dist,
                &self.allowed,
                &self.text_ties,
                &mut self.order,
                &mut self.text_rank,
            );
        }
        Ok(text_on)
    }

    /// The candidates phase guidance chooses between, by weighted rank sum (pose, frequency and
    /// the passes that ran): the k-th audio and the k-th text candidate with both passes, else
    /// the k-th and (k+1)-th of the one pass (or of pose and frequency alone, each code at its
    /// first eligible position).
    fn pick(
        &mut self,
        data: &MatchData,
        controls: &Controls,
        eligibility: Eligibility,
        passes: Passes,
        step: u64,
    ) -> Result<(Candidate, Option<Candidate>)> {
        draw_ties(&mut self.sum_ties, controls, step, RNG_TIES_SUM);
        let k = controls.candidate_rank;
        let (first, second) = match (passes.audio, passes.text) {
            (true, true) => {
                let a = self.nth(Source::Audio, k, Modality::Audio, controls, passes);
                let t = self.nth(Source::Text, k, Modality::Text, controls, passes);
                (a, t)
            }
            (true, false) => self.two(
                Source::Audio,
                k,
                [Modality::Audio, Modality::AudioSecond],
                controls,
                passes,
            ),
            (false, true) => self.two(
                Source::Text,
                k,
                [Modality::Text, Modality::TextSecond],
                controls,
                passes,
            ),
            (false, false) => {
                let eligible = eligible(data, &self.segment_ok, eligibility);
                self.audio_pos.fill(NO_POSITION);
                for p in (0..data.positions()).filter(|&p| eligible(p)) {
                    let slot = &mut self.audio_pos[data.code(p) as usize];
                    if *slot == NO_POSITION {
                        *slot = p as u32;
                    }
                }
                self.two(
                    Source::Pose,
                    k,
                    [Modality::Pose, Modality::PoseSecond],
                    controls,
                    passes,
                )
            }
        };
        match (first, second) {
            (Some(a), b) => Ok((a, b)),
            (None, Some(b)) => Ok((b, None)),
            (None, None) => Err(no_segment()),
        }
    }
}

/// Which database positions a step may start its segment at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Eligibility {
    /// Every position a full step starts at: the controls restrict no code.
    EveryStep,
    /// Those whose full step's codes the controls all allow (`Matcher::segment_ok`).
    AllowedSegments,
}

/// Whether a segment may start at a position, under `eligibility`.
fn eligible<'a>(
    data: &'a MatchData<'a>,
    segment_ok: &'a [bool],
    eligibility: Eligibility,
) -> impl Fn(usize) -> bool + Copy + 'a {
    move |p| match eligibility {
        Eligibility::EveryStep => data.has_step(p),
        Eligibility::AllowedSegments => segment_ok[p],
    }
}

/// Phase guidance: of the picked candidates, the one whose segment starts closer to the phase
/// of the motion so far (cosine distance at the join; without phase, in that ablation, the
/// velocity distance). Ties keep the first candidate.
fn guide_by_phase(
    data: &MatchData,
    state: &State,
    ablation: Ablation,
    mut first: Candidate,
    mut second: Option<Candidate>,
) -> Result<StepChoice> {
    let guide = |c: &mut Candidate| -> Result<f32> {
        let start = data.first_frame(c.position as usize);
        if ablation.phase {
            let d = phase_distance(&state.phase_tail, |i| data.phase_frame(start + i));
            c.phase_distance = Some(d);
            Ok(d)
        } else {
            let v = data.velocity_first(c.position as usize).ok_or_else(|| {
                Error::mismatch(
                    "match data",
                    "the no-phase ablation needs per-position velocities, which this database lacks",
                )
            })?;
            let d = velocity_distance(&state.velocity_tail[..v.len()], v);
            c.velocity_distance = Some(d);
            Ok(d)
        }
    };
    let d_first = guide(&mut first)?;
    let mut winner = first;
    if let Some(second) = second.as_mut() {
        if guide(second)? < d_first {
            winner = *second;
        }
    }
    Ok(StepChoice {
        codes: data.segment(winner.position as usize),
        position: winner.position,
        winner: winner.modality,
        first,
        second,
    })
}

/// Sets `ties` to the order [`Controls::tie_order`] asks for at step `step`: the same seed, step
/// and purpose give the same order, however the steps were reached.
fn draw_ties(ties: &mut TieBreak, controls: &Controls, step: u64, purpose: u64) {
    match controls.tie_order {
        TieOrder::Random => ties.shuffle(&mut rng_for_many(controls.seed, step, purpose)),
        TieOrder::LowestId => ties.lowest_id(),
    }
}

fn no_segment() -> Error {
    Error::invalid("no database segment satisfies the controls")
}
