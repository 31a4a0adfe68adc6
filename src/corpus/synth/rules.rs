//! The files that say what a take holds: `NAME.json` (words) and `NAME.rules.json` (every
//! gesture event with its times, the words' stress analysis, the style and the idle motion).
//! Times are seconds from the take's start, rounded to the microsecond.

use super::idle::Idle;
use super::schedule::{Event, Kind, Phases, Plan};
use super::secondary::{HeadBeat, HeadBeats};
use super::speech::Word;
use super::style::Style;
use serde::Serialize;
use std::collections::BTreeMap;

pub const RULES_FORMAT: &str = "qpgesture-synth-rules/1";

fn us(t: f64) -> f64 {
    (t * 1e6).round() / 1e6
}

#[derive(Debug, Serialize)]
pub struct WordsFile {
    pub words: Vec<WordTimes>,
}

#[derive(Debug, Serialize)]
pub struct WordTimes {
    pub text: String,
    pub start: f64,
    pub end: f64,
}

impl WordsFile {
    pub fn new(words: &[Word]) -> WordsFile {
        WordsFile {
            words: words
                .iter()
                .map(|w| WordTimes {
                    text: w.text.clone(),
                    start: us(w.start),
                    end: us(w.end),
                })
                .collect(),
        }
    }
}

#[derive(Debug, Serialize)]
pub struct RulesFile<'a> {
    pub format: &'static str,
    pub seed: u64,
    pub take: &'a str,
    pub fps: f64,
    pub sample_rate: u32,
    pub duration: f64,
    pub style: &'a Style,
    pub words: Vec<RuleWord>,
    pub events: Vec<RuleEvent>,
    pub skipped: Vec<RuleSkipped>,
    pub idle: &'a Idle,
    /// The head beats of the secondary motion (`time`, `scale`).
    pub head_beats: &'a [HeadBeat],
}

#[derive(Debug, Serialize)]
pub struct RuleWord {
    pub text: String,
    pub start: f64,
    pub end: f64,
    /// The stressed syllable's energy peak.
    pub stress: f64,
    /// Primary stress kept in the sentence (beat candidate when not a keyword).
    pub stressed: bool,
    pub syllables: usize,
    pub phonemes: String,
    pub keyword: Option<&'static str>,
    pub sentence: usize,
}

#[derive(Debug, Serialize)]
pub struct RuleEvent {
    pub kind: &'static str,
    /// `beat` for beats, the keyword gesture's name otherwise.
    pub gesture: &'static str,
    pub word: String,
    pub word_index: usize,
    /// The stroke's speed peak.
    pub time: f64,
    /// The gesture's span: preparation start to retraction end (hold end without retraction).
    pub start: f64,
    pub end: f64,
    pub limbs: Vec<&'static str>,
    /// The first limb's phases.
    pub phases: RulePhases,
    /// Every limb's phases, by limb name.
    pub limb_phases: BTreeMap<&'static str, RulePhases>,
}

#[derive(Debug, Serialize)]
pub struct RulePhases {
    pub preparation: [f64; 2],
    pub stroke: [f64; 2],
    pub hold: [f64; 2],
    pub retraction: Option<[f64; 2]>,
}

#[derive(Debug, Serialize)]
pub struct RuleSkipped {
    pub word: String,
    pub word_index: usize,
    pub gesture: &'static str,
    pub reason: &'static str,
}

fn span(s: (f64, f64)) -> [f64; 2] {
    [us(s.0), us(s.1)]
}

fn phases(p: &Phases) -> RulePhases {
    RulePhases {
        preparation: span(p.preparation),
        stroke: span(p.stroke),
        hold: span(p.hold),
        retraction: p.retraction.map(span),
    }
}

fn event(e: &Event) -> RuleEvent {
    let (kind, gesture) = match e.kind {
        Kind::Beat => ("beat", "beat"),
        Kind::Keyword(g) => ("keyword", g.name()),
    };
    RuleEvent {
        kind,
        gesture,
        word: e.word.clone(),
        word_index: e.word_index,
        time: us(e.time),
        start: us(e.phases.start()),
        end: us(e.phases.end()),
        limbs: e.limbs.iter().map(|l| l.name()).collect(),
        phases: phases(&e.phases),
        limb_phases: e
            .limb_phases
            .iter()
            .map(|(l, p)| (l.name(), phases(p)))
            .collect(),
    }
}

pub struct TakeFacts<'a> {
    pub seed: u64,
    pub take: &'a str,
    pub sample_rate: u32,
    pub duration: f64,
    pub style: &'a Style,
    pub words: &'a [Word],
    pub plan: &'a Plan,
    pub idle: &'a Idle,
    pub head_beats: &'a HeadBeats,
}

impl<'a> RulesFile<'a> {
    pub fn new(f: &TakeFacts<'a>) -> RulesFile<'a> {
        RulesFile {
            format: RULES_FORMAT,
            seed: f.seed,
            take: f.take,
            fps: super::animate::FPS,
            sample_rate: f.sample_rate,
            duration: us(f.duration),
            style: f.style,
            words: f
                .words
                .iter()
                .map(|w| RuleWord {
                    text: w.text.clone(),
                    start: us(w.start),
                    end: us(w.end),
                    stress: us(w.stress),
                    stressed: w.stressed,
                    syllables: w.syllables,
                    phonemes: w.phonemes.clone(),
                    keyword: w.keyword.map(|g| g.name()),
                    sentence: w.sentence,
                })
                .collect(),
            events: f.plan.events.iter().map(event).collect(),
            skipped: f
                .plan
                .skipped
                .iter()
                .map(|s| RuleSkipped {
                    word: s.word.clone(),
                    word_index: s.word_index,
                    gesture: s.gesture.name(),
                    reason: s.reason,
                })
                .collect(),
            idle: f.idle,
            head_beats: &f.head_beats.beats,
        }
    }
}
