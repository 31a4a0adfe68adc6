//! The pick: the candidates of one source, ordered by weighted rank sum.

use super::controls::Controls;
use super::step::Matcher;
use super::{Candidate, Modality, RankDistance};
use crate::matching::levenshtein::NO_POSITION;

/// Which speech passes ran in a step, hence which ranks and distances a candidate reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Passes {
    pub(super) audio: bool,
    pub(super) text: bool,
}

/// Which per-code arrays a candidate list is built from.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Source {
    Audio,
    Text,
    Pose,
}

impl Matcher {
    /// The k-th and (k+1)-th candidates of one source (k clamped so that the pair exists when
    /// two candidates do).
    pub(super) fn two(
        &mut self,
        source: Source,
        k: usize,
        modalities: [Modality; 2],
        controls: &Controls,
        passes: Passes,
    ) -> (Option<Candidate>, Option<Candidate>) {
        let n = self.order_codes(source, controls);
        if n == 0 {
            return (None, None);
        }
        let k = k.min(n.saturating_sub(2));
        let first = self.candidate(source, k, modalities[0], controls, passes);
        let second =
            (k + 1 < n).then(|| self.candidate(source, k + 1, modalities[1], controls, passes));
        (Some(first), second)
    }

    /// The k-th candidate of one source (k clamped to the last).
    pub(super) fn nth(
        &mut self,
        source: Source,
        k: usize,
        modality: Modality,
        controls: &Controls,
        passes: Passes,
    ) -> Option<Candidate> {
        let n = self.order_codes(source, controls);
        (n > 0).then(|| self.candidate(source, k.min(n - 1), modality, controls, passes))
    }

    /// Fills `order` with the allowed codes that have a position for `source`, by weighted rank
    /// sum, ties in the step's `sum_ties` order; returns how many.
    fn order_codes(&mut self, source: Source, controls: &Controls) -> usize {
        let w = controls.weights;
        let (pos, rank, weight) = match source {
            Source::Audio => (&self.audio_pos, Some(&self.audio_rank), w.audio),
            Source::Text => (&self.text_pos, Some(&self.text_rank), w.text),
            Source::Pose => (&self.audio_pos, None, 0.0),
        };
        let fw = f64::from(controls.frequency_weight);
        self.order.clear();
        for code in 0..self.allowed.len() {
            if !self.allowed[code] || pos[code] == NO_POSITION {
                continue;
            }
            let modality = rank.map_or(0.0, |r| f64::from(weight) * f64::from(r[code]));
            self.score[code] = f64::from(w.pose) * f64::from(self.pose_rank[code])
                + fw * f64::from(self.freq_rank[code])
                + modality;
            self.order.push(code as u32);
        }
        let (score, ties) = (&self.score, &self.sum_ties);
        self.order.sort_unstable_by(|&a, &b| {
            score[a as usize]
                .total_cmp(&score[b as usize])
                .then(ties.key(a as usize).cmp(&ties.key(b as usize)))
        });
        self.order.len()
    }

    fn candidate(
        &self,
        source: Source,
        index: usize,
        modality: Modality,
        controls: &Controls,
        passes: Passes,
    ) -> Candidate {
        let code = self.order[index] as usize;
        let position = match source {
            Source::Audio | Source::Pose => self.audio_pos[code],
            Source::Text => self.text_pos[code],
        };
        Candidate {
            modality,
            code: code as u32,
            position,
            order: index as u32,
            pose_rank: self.pose_rank[code],
            frequency_rank: self.freq_rank[code],
            frequency_term: f64::from(self.freq_rank[code]) * f64::from(controls.frequency_weight),
            audio: passes.audio.then(|| RankDistance {
                rank: self.audio_rank[code],
                distance: self.audio_dist[code],
            }),
            text: passes.text.then(|| RankDistance {
                rank: self.text_rank[code],
                distance: self.text_dist[code],
            }),
            score: self.score[code],
            phase_distance: None,
            velocity_distance: None,
        }
    }
}
