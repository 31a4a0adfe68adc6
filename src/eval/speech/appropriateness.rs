//! Appropriateness on the synthetic speaker, whose rules say where gestures belong.
//!
//! - [`audio`]: the share of the rules' beats (their stroke times) that have a speed peak of the
//!   generated motion within ±`window_s`, against the same share for random times (a
//!   time-shuffled control).
//! - [`text`]: the share of the rules' keyword events whose step played a database segment of the
//!   same keyword gesture, and of the same keyword word; against the chance level.

use super::beats::{gaussian_filter, local_maxima};
use super::rules::{RuleEvent, Rules};
use super::segments::{all_segments, segment, Codes, Segment};
use crate::database::TakeEntry;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};

/// Parameters of [`audio`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AudioParams {
    /// A beat counts when a speed peak lies within this many seconds of its stroke time.
    pub window_s: f64,
    /// Gaussian smoothing of the speed before its peaks (σ, seconds).
    pub peak_sigma_s: f64,
    /// Peaks less prominent than this (cm/s, scipy's `peak_prominences`) are ignored. 3 cm/s
    /// keeps every beat of the synthetic speaker's own motion (its beats' peaks stand 5–10 cm/s
    /// above their surroundings in the 8 joints' mean speed) and drops the small bumps that
    /// would inflate the control; at 10 cm/s half the natural beats are lost (measured on seed 7).
    pub min_prominence: f64,
    /// Random-time draws of the control.
    pub shuffles: usize,
    /// `ChaCha8Rng::seed_from_u64` of the control.
    pub seed: u64,
}

impl Default for AudioParams {
    fn default() -> Self {
        AudioParams {
            window_s: 0.15,
            peak_sigma_s: 2.0 / 60.0,
            min_prominence: 3.0,
            shuffles: 100,
            seed: 5,
        }
    }
}

/// [`audio`]'s result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AudioAppropriateness {
    /// Rule beats inside the motion's duration, and those with a peak within the window.
    pub beats: usize,
    pub hits: usize,
    pub share: f64,
    /// The mean share over the shuffles, and its hits per shuffle.
    pub control_share: f64,
    pub control_hits: f64,
    /// Speed peaks found in the motion.
    pub peaks: usize,
    pub duration_s: f64,
    pub params: AudioParams,
}

/// scipy's `peak_prominences` of peak `i`: its height over the higher of the lowest points
/// between it and the nearest higher sample on each side (or the signal's end).
pub fn prominence(x: &[f64], i: usize) -> f64 {
    let left = x[..i].iter().rposition(|&v| v > x[i]).map_or(0, |j| j + 1);
    let right = x[i + 1..]
        .iter()
        .position(|&v| v > x[i])
        .map_or(x.len(), |j| i + 1 + j);
    let lowest = |s: &[f64]| s.iter().copied().fold(x[i], f64::min);
    x[i] - lowest(&x[left..=i]).max(lowest(&x[i..right]))
}

/// Speed peaks in seconds: strict local maxima (order 1) of the speed smoothed by a Gaussian of
/// σ = `peak_sigma_s`, at least `min_prominence` prominent in the smoothed curve.
pub fn speed_peaks(speed: &[f64], fps: f64, p: &AudioParams) -> Vec<f64> {
    let smooth = gaussian_filter(speed, p.peak_sigma_s * fps);
    local_maxima(&smooth, 1)
        .into_iter()
        .filter(|&i| prominence(&smooth, i) >= p.min_prominence)
        .map(|i| i as f64 / fps)
        .collect()
}

/// How many of `times` have an element of sorted `peaks` within `window`.
fn hits(times: &[f64], peaks: &[f64], window: f64) -> usize {
    times
        .iter()
        .filter(|&&t| {
            let i = peaks.partition_point(|&p| p < t - window);
            peaks.get(i).is_some_and(|&p| p <= t + window)
        })
        .count()
}

/// Audio appropriateness of a speed curve (cm/s per frame at `fps`) against the rule beats'
/// stroke times (seconds). Beats outside `[0, frames / fps)` are left out. The control draws as
/// many times uniformly over `[0, duration)`, `shuffles` times, from one seeded ChaCha8 stream.
pub fn audio(
    beat_times: &[f64],
    speed: &[f64],
    fps: f64,
    p: &AudioParams,
) -> Result<AudioAppropriateness> {
    if !(fps.is_finite() && fps > 0.0) || speed.is_empty() {
        return Err(Error::invalid(format!(
            "audio appropriateness: a speed curve of {} frames at {fps} fps",
            speed.len()
        )));
    }
    let duration = speed.len() as f64 / fps;
    let beats: Vec<f64> = beat_times
        .iter()
        .copied()
        .filter(|&t| (0.0..duration).contains(&t))
        .collect();
    let peaks = speed_peaks(speed, fps, p);
    let found = hits(&beats, &peaks, p.window_s);
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut control = 0usize;
    let mut random = vec![0.0; beats.len()];
    for _ in 0..p.shuffles {
        for r in random.iter_mut() {
            *r = rng.random_range(0.0..duration);
        }
        control += hits(&random, &peaks, p.window_s);
    }
    let share = |h: f64| {
        if beats.is_empty() {
            0.0
        } else {
            h / beats.len() as f64
        }
    };
    let control_hits = control as f64 / p.shuffles.max(1) as f64;
    Ok(AudioAppropriateness {
        beats: beats.len(),
        hits: found,
        share: share(found as f64),
        control_share: share(control_hits),
        control_hits,
        peaks: peaks.len(),
        duration_s: duration,
        params: p.clone(),
    })
}

/// One gesture's part of [`TextAppropriateness`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GestureShare {
    pub events: usize,
    pub gesture_hits: usize,
    pub word_hits: usize,
    /// The share of database step segments that overlap this gesture.
    pub chance: f64,
}

/// [`text`]'s result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextAppropriateness {
    /// Keyword events in the speech's rules, and those no step covers (past the motion's end).
    pub keywords: usize,
    pub uncovered: usize,
    /// Events whose step played the same gesture / the same keyword word.
    pub gesture_hits: usize,
    pub word_hits: usize,
    pub gesture_share: f64,
    pub word_share: f64,
    /// The share a step playing a uniformly random database segment would reach, each event
    /// weighted by its gesture's chance.
    pub chance_share: f64,
    pub per_gesture: BTreeMap<String, GestureShare>,
    /// What the matching is measured on: `anchor` (the event's time the step must cover) and
    /// `span` (the part of a source gesture the segment must overlap).
    pub anchor: &'static str,
    pub span: &'static str,
}

/// The source take's keyword events a segment overlaps (`[start, end)` against stroke start to
/// hold end).
fn overlapping<'a>(
    seg: &Segment,
    takes: &[TakeEntry],
    sources: &'a HashMap<String, Rules>,
) -> Result<Vec<&'a RuleEvent>> {
    let name = &takes[seg.take].name;
    let rules = sources.get(name).ok_or_else(|| {
        Error::NotFound(format!(
            "text appropriateness: no rules file for the database's take {name}"
        ))
    })?;
    Ok(rules
        .keywords()
        .filter(|e| {
            let (a, b) = e.stroke_to_hold();
            seg.start < b && a < seg.end
        })
        .collect())
}

/// Text appropriateness. `keywords`: the speech's keyword events; `codes`: what each generated
/// step played; `takes`/`db_fps`: the database's take list and frame rate; `sources`: each
/// source take's rules by take name (a mirrored take uses its original's: same gesture names).
///
/// An event is matched when the step covering its `time` (the stroke's speed peak, the stressed
/// syllable) played a segment that overlaps, in its source take, a keyword gesture of the same
/// `gesture` name (stroke start to hold end); a word match also needs the same word
/// (case-insensitive). Chance for a gesture: the share of all step start positions of the
/// database whose segment overlaps such a gesture.
pub fn text(
    keywords: &[&RuleEvent],
    codes: &Codes,
    takes: &[TakeEntry],
    db_fps: f64,
    sources: &HashMap<String, Rules>,
) -> Result<TextAppropriateness> {
    let all = all_segments(takes, db_fps);
    let mut overlaps = Vec::with_capacity(all.len());
    for s in &all {
        overlaps.push(overlapping(s, takes, sources)?);
    }
    let chance_of = |g: &str| {
        let n = overlaps
            .iter()
            .filter(|o| o.iter().any(|e| e.gesture == g))
            .count();
        n as f64 / all.len().max(1) as f64
    };
    let mut per_gesture: BTreeMap<String, GestureShare> = BTreeMap::new();
    let (mut uncovered, mut gesture_hits, mut word_hits) = (0, 0, 0);
    for e in keywords {
        let entry = per_gesture
            .entry(e.gesture.clone())
            .or_insert_with(|| GestureShare {
                events: 0,
                gesture_hits: 0,
                word_hits: 0,
                chance: chance_of(&e.gesture),
            });
        entry.events += 1;
        let Some(step) = codes.step_at(e.time) else {
            uncovered += 1;
            continue;
        };
        let seg = segment(takes, db_fps, step.position as usize).ok_or_else(|| {
            Error::mismatch(
                "codes JSON",
                format!(
                    "step at frame {} plays position {}, which starts no step in the database",
                    step.first_frame, step.position
                ),
            )
        })?;
        let found = overlapping(&seg, takes, sources)?;
        let same: Vec<_> = found.iter().filter(|s| s.gesture == e.gesture).collect();
        if !same.is_empty() {
            gesture_hits += 1;
            entry.gesture_hits += 1;
        }
        if same.iter().any(|s| s.word.eq_ignore_ascii_case(&e.word)) {
            word_hits += 1;
            entry.word_hits += 1;
        }
    }
    let n = keywords.len();
    let share = |h: usize| if n == 0 { 0.0 } else { h as f64 / n as f64 };
    let chance_share = if n == 0 {
        0.0
    } else {
        per_gesture
            .values()
            .map(|g| g.chance * g.events as f64)
            .sum::<f64>()
            / n as f64
    };
    Ok(TextAppropriateness {
        keywords: n,
        uncovered,
        gesture_hits,
        word_hits,
        gesture_share: share(gesture_hits),
        word_share: share(word_hits),
        chance_share,
        per_gesture,
        anchor: "the event's time (stroke speed peak = stressed syllable)",
        span: "source gesture from stroke start to hold end",
    })
}

#[cfg(test)]
mod tests {
    use super::super::rules::{parse, tests::rules_json};
    use super::super::segments::{tests::takes, Step};
    use super::*;
    use std::path::Path;

    #[test]
    fn prominence_by_hand() {
        // x = 0 3 1 2 0 5 0: peak 1 (3): left end min 0, right up to 5 min 0 → 3.
        // Peak 3 (2): left up to the 3 at index 1: min(1, 2) = 1; right up to 5: min 0;
        // higher base 1 → 2 − 1 = 1. Peak 5 (5): both sides to the ends, min 0 → 5.
        let x = [0.0, 3.0, 1.0, 2.0, 0.0, 5.0, 0.0];
        assert_eq!(prominence(&x, 1), 3.0);
        assert_eq!(prominence(&x, 3), 1.0);
        assert_eq!(prominence(&x, 5), 5.0);
    }

    #[test]
    fn audio_share_and_control_by_hand() {
        // 10 s at 10 fps, speed 0 but single-frame bumps of 10 cm/s at 2.0 s and 6.0 s
        // (no smoothing, prominence 10 ≥ 1): peaks {2.0, 6.0}.
        // Beats 2.1 (hit, 0.1 ≤ 0.15), 4.0 (miss), 5.8 (miss: 0.2), 12.0 (outside): 1 of 3.
        let mut speed = vec![0.0; 100];
        speed[20] = 10.0;
        speed[60] = 10.0;
        let p = AudioParams {
            peak_sigma_s: 0.0,
            shuffles: 2000,
            ..AudioParams::default()
        };
        let a = audio(&[2.1, 4.0, 5.8, 12.0], &speed, 10.0, &p).unwrap();
        assert_eq!((a.beats, a.hits, a.peaks), (3, 1, 2));
        assert!((a.share - 1.0 / 3.0).abs() < 1e-12);
        // A uniform time over [0, 10) hits when within 0.15 s of 2.0 or 6.0: 0.6 / 10 = 0.06.
        assert!((a.control_share - 0.06).abs() < 0.01, "{}", a.control_share);
        // The seed fixes the control.
        let b = audio(&[2.1, 4.0, 5.8], &speed, 10.0, &p).unwrap();
        assert_eq!(a.control_hits, b.control_hits);
        assert!(audio(&[1.0], &[], 60.0, &p).is_err());
    }

    fn sources() -> HashMap<String, Rules> {
        // Take "a": a spread on "big" over 1.3–1.5 s, a think on "know" over 4.1–4.3 s.
        let text = rules_json(
            "a",
            5.0,
            &[
                ("keyword", "spread", "big", 1.4, 1.3, 1.5),
                ("keyword", "think", "know", 4.2, 4.1, 4.3),
            ],
        );
        let rules = parse(Path::new("a.rules.json"), &text).unwrap();
        HashMap::from([("a".to_string(), rules)])
    }

    #[test]
    fn text_share_by_hand() {
        // The speech: "huge" (spread) at 0.2 s, "idea" (think) at 0.6 s, "big" (spread) at
        // 1.2 s, "no" (head_shake) at 5.0 s.
        let speech = parse(
            Path::new("s.rules.json"),
            &rules_json(
                "s",
                6.0,
                &[
                    ("keyword", "spread", "huge", 0.2, 0.1, 0.3),
                    ("keyword", "think", "idea", 0.6, 0.5, 0.7),
                    ("keyword", "spread", "big", 1.2, 1.1, 1.3),
                    ("keyword", "head_shake", "no", 5.0, 4.9, 5.1),
                ],
            ),
        )
        .unwrap();
        // Steps of 32 frames at 60 fps: [0, 0.533) plays position 1 (frames 68..100 =
        // 1.133–1.667 s of "a": overlaps the spread); [0.533, 1.067) plays position 6 (4.0–4.533
        // s: the think); [1.067, 1.6) plays position 12 (the mirror's position 2, 1.267–1.8 s:
        // the spread, word "big"). Nothing covers 5.0 s.
        let codes = Codes {
            fps: 60.0,
            steps: vec![(0, 1), (32, 6), (64, 12)]
                .into_iter()
                .map(|(first_frame, position)| Step {
                    first_frame,
                    position,
                })
                .collect(),
        };
        let events: Vec<_> = speech.keywords().collect();
        let t = text(&events, &codes, &takes(), 60.0, &sources()).unwrap();
        // Gesture: huge ✓, idea ✓, big ✓, no ✗ (uncovered) → 3 / 4. Word: only "big" → 1 / 4.
        assert_eq!((t.keywords, t.uncovered), (4, 1));
        assert_eq!((t.gesture_hits, t.word_hits), (3, 1));
        assert_eq!(t.gesture_share, 0.75);
        assert_eq!(t.word_share, 0.25);
        // Chance. Step segments per take: 1.0–1.533, 1.133–1.667, 1.267–1.8 (all overlap the
        // spread at 1.3–1.5) and 4.0–4.533 (the think): spread 6 / 8, think 2 / 8, head_shake 0.
        // Weighted like the events: (2 · 0.75 + 0.25 + 0) / 4 = 0.4375.
        assert_eq!(t.per_gesture["spread"].chance, 0.75);
        assert_eq!(t.per_gesture["think"].chance, 0.25);
        assert_eq!(t.per_gesture["head_shake"].chance, 0.0);
        assert!((t.chance_share - 0.4375).abs() < 1e-12);
    }

    #[test]
    fn text_refuses_unknown_positions_and_missing_rules() {
        let speech = parse(
            Path::new("s.rules.json"),
            &rules_json("s", 1.0, &[("keyword", "spread", "big", 0.2, 0.1, 0.3)]),
        )
        .unwrap();
        let events: Vec<_> = speech.keywords().collect();
        let codes = Codes {
            fps: 60.0,
            steps: vec![Step {
                first_frame: 0,
                position: 3,
            }],
        };
        let e = text(&events, &codes, &takes(), 60.0, &sources()).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::Mismatch);
        let e = text(&events, &codes, &takes(), 60.0, &HashMap::new()).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::NotFound);
    }
}
