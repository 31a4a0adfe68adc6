//! Secondary motion tied to the speech: on stressed syllables the torso leans in a little and the
//! head nods down (a head beat), added to every frame on top of the gestures and the idle motion.
//!
//! Each head beat is a smooth bump `A · (1 − u²)³`, `u = (t − time) / HALF_WIDTH_S` for
//! `|u| < 1` (zero elsewhere), whose apex is the syllable's stress time; its size `A` is drawn
//! per beat. Bumps of close syllables add up.

use super::skeleton::*;
use super::speech::Word;
use rand::Rng;
use serde::Serialize;

/// Half the duration of a head beat, seconds.
pub const HALF_WIDTH_S: f64 = 0.28;
/// Per joint angle, the X rotation (degrees; +X bends forward / tips the face down) of a head beat
/// of scale 1.
pub const LEAN: [(usize, f64); 6] = [
    (SPINE, 2.4),
    (SPINE1, 1.5),
    (SPINE2, 0.8),
    (NECK, 3.0),
    (NECK1, 1.2),
    (HEAD, 2.6),
];
/// The range each head beat's scale is drawn from.
pub const SCALE: std::ops::Range<f64> = 0.5..1.3;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeadBeat {
    pub time: f64,
    pub scale: f64,
}

/// The head beats of a take, in time order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadBeats {
    pub beats: Vec<HeadBeat>,
}

impl HeadBeats {
    /// One head beat on every stressed word's stress time, except inside `busy` spans (where the
    /// head performs a keyword gesture of its own). A scale is drawn for every stressed word, in
    /// word order, whether or not it gets a beat.
    pub fn draw<R: Rng>(words: &[Word], busy: &[(f64, f64)], amplitude: f64, rng: &mut R) -> Self {
        let mut beats = Vec::new();
        for w in words.iter().filter(|w| w.stressed) {
            let scale = (rng.random_range(SCALE) * amplitude * 1000.0).round() / 1000.0;
            if busy
                .iter()
                .any(|(a, b)| w.stress > a - HALF_WIDTH_S && w.stress < b + HALF_WIDTH_S)
            {
                continue;
            }
            beats.push(HeadBeat {
                time: w.stress,
                scale,
            });
        }
        beats.sort_by(|a, b| a.time.total_cmp(&b.time));
        HeadBeats { beats }
    }

    /// Adds the head beats' Euler offsets at time `t` to `angles`.
    pub fn add_to(&self, t: f64, angles: &mut [[f64; 3]; JOINT_COUNT]) {
        let first = self.beats.partition_point(|b| b.time < t - HALF_WIDTH_S);
        for b in self.beats[first..]
            .iter()
            .take_while(|b| b.time < t + HALF_WIDTH_S)
        {
            let u = (t - b.time) / HALF_WIDTH_S;
            let bump = (1.0 - u * u).max(0.0).powi(3) * b.scale;
            for (joint, degrees) in LEAN {
                angles[joint][0] += degrees * bump;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_head_beat_peaks_on_its_time_and_vanishes_outside() {
        let h = HeadBeats {
            beats: vec![HeadBeat {
                time: 2.0,
                scale: 1.0,
            }],
        };
        let at = |t: f64| {
            let mut a = [[0.0; 3]; JOINT_COUNT];
            h.add_to(t, &mut a);
            a[HEAD][0]
        };
        assert!((at(2.0) - 2.6).abs() < 1e-12);
        assert!(at(1.9) < at(2.0) && at(2.1) < at(2.0));
        assert_eq!(at(2.0 + HALF_WIDTH_S + 1e-9), 0.0);
        assert_eq!(at(1.0), 0.0);
    }
}
