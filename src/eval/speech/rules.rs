//! Reading a synthetic take's `NAME.rules.json` (docs/SYNTHETIC_SPEAKER.md §9, written by
//! `corpus::synth::rules`): the events the metrics need, with their times. Fields the metrics do
//! not use (style, words, idle, per-limb phases) are ignored.

use crate::{Error, Result};
use serde::Deserialize;
use std::path::Path;

/// The `format` every rules file carries.
pub const RULES_FORMAT: &str = "qpgesture-synth-rules/1";

/// One take's rules.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Rules {
    pub format: String,
    pub take: String,
    pub fps: f64,
    /// Seconds.
    pub duration: f64,
    pub events: Vec<RuleEvent>,
}

/// A gesture the rules placed: a beat or a keyword gesture.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RuleEvent {
    /// `beat` or `keyword`.
    pub kind: String,
    /// `beat`, or the keyword gesture's name (`point_self`, `spread`, …).
    pub gesture: String,
    pub word: String,
    pub word_index: usize,
    /// The stroke's speed peak: the word's stressed-syllable time (seconds).
    pub time: f64,
    /// Preparation start and retraction end (hold end without retraction).
    pub start: f64,
    pub end: f64,
    /// The first limb's phases.
    pub phases: RulePhases,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RulePhases {
    pub preparation: [f64; 2],
    pub stroke: [f64; 2],
    pub hold: [f64; 2],
    pub retraction: Option<[f64; 2]>,
}

impl RuleEvent {
    pub fn is_beat(&self) -> bool {
        self.kind == "beat"
    }

    pub fn is_keyword(&self) -> bool {
        self.kind == "keyword"
    }

    /// The gesture's expressive span, stroke start to hold end (seconds): what "playing the
    /// gesture" means for text appropriateness.
    pub fn stroke_to_hold(&self) -> (f64, f64) {
        (self.phases.stroke[0], self.phases.hold[1])
    }
}

impl Rules {
    /// The beats' stroke times (seconds), in file order.
    pub fn beat_times(&self) -> Vec<f64> {
        self.events
            .iter()
            .filter(|e| e.is_beat())
            .map(|e| e.time)
            .collect()
    }

    pub fn keywords(&self) -> impl Iterator<Item = &RuleEvent> {
        self.events.iter().filter(|e| e.is_keyword())
    }
}

/// Reads and checks `path`.
pub fn read(path: &Path) -> Result<Rules> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse(path, &text)
}

/// Parses a rules file's text (`path` labels errors): JSON of the expected shape, the expected
/// `format`, every event a `beat` or `keyword` with finite times in order.
pub fn parse(path: &Path, text: &str) -> Result<Rules> {
    let rules: Rules = serde_json::from_str(text).map_err(|e| {
        Error::parse(
            path,
            e.line(),
            format!("not a synthetic speaker's rules file ({RULES_FORMAT}): {e}"),
        )
    })?;
    let bad = |message: String| Error::parse(path, 1, message);
    if rules.format != RULES_FORMAT {
        return Err(bad(format!(
            "format {:?}, expected {RULES_FORMAT:?}",
            rules.format
        )));
    }
    if !(rules.fps > 0.0 && rules.duration.is_finite() && rules.duration >= 0.0) {
        return Err(bad(format!(
            "fps {} and duration {} (positive, finite)",
            rules.fps, rules.duration
        )));
    }
    for (i, e) in rules.events.iter().enumerate() {
        if !(e.is_beat() || e.is_keyword()) {
            return Err(bad(format!(
                "event {i}: kind {:?} (beat or keyword)",
                e.kind
            )));
        }
        let (a, b) = e.stroke_to_hold();
        if !(e.time.is_finite() && a.is_finite() && b.is_finite() && a <= b) {
            return Err(bad(format!(
                "event {i} ({} {:?}): time {} and stroke-to-hold span {a}..{b}",
                e.gesture, e.word, e.time
            )));
        }
    }
    Ok(rules)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A minimal rules file: `events` as `(kind, gesture, word, time, stroke start, hold end)`.
    pub(crate) fn rules_json(
        take: &str,
        duration: f64,
        events: &[(&str, &str, &str, f64, f64, f64)],
    ) -> String {
        let events: Vec<String> = events
            .iter()
            .enumerate()
            .map(|(i, (kind, gesture, word, time, a, b))| {
                format!(
                    r#"{{"kind": "{kind}", "gesture": "{gesture}", "word": "{word}",
                    "word_index": {i}, "time": {time}, "start": {s}, "end": {b},
                    "limbs": ["right"],
                    "phases": {{"preparation": [{s}, {a}], "stroke": [{a}, {time}],
                                "hold": [{time}, {b}], "retraction": null}}}}"#,
                    s = a - 0.2
                )
            })
            .collect();
        format!(
            r#"{{"format": "{RULES_FORMAT}", "seed": 1, "take": "{take}", "fps": 60.0,
            "sample_rate": 16000, "duration": {duration}, "events": [{}], "skipped": []}}"#,
            events.join(",")
        )
    }

    #[test]
    fn reads_beats_and_keywords() {
        let text = rules_json(
            "t",
            10.0,
            &[
                ("beat", "beat", "went", 1.5, 1.4, 1.7),
                ("keyword", "spread", "big", 3.0, 2.8, 3.4),
            ],
        );
        let r = parse(Path::new("t.rules.json"), &text).unwrap();
        assert_eq!(r.beat_times(), vec![1.5]);
        let k: Vec<_> = r.keywords().collect();
        assert_eq!(k.len(), 1);
        assert_eq!(k[0].gesture, "spread");
        assert_eq!(k[0].stroke_to_hold(), (2.8, 3.4));
    }

    #[test]
    fn malformed_files_are_refused_clearly() {
        let p = Path::new("x.rules.json");
        let e = parse(p, "{\"format\": 3}").unwrap_err().to_string();
        assert!(e.starts_with("x.rules.json:1:"), "{e}");
        assert!(e.contains("rules file"), "{e}");
        let wrong = rules_json("t", 1.0, &[]).replace(RULES_FORMAT, "other/1");
        assert!(parse(p, &wrong).unwrap_err().to_string().contains("format"));
        let kind = rules_json("t", 1.0, &[("wave", "beat", "a", 0.5, 0.4, 0.6)]);
        assert!(parse(p, &kind).unwrap_err().to_string().contains("kind"));
        assert_eq!(
            read(Path::new("/nonexistent/x.rules.json"))
                .unwrap_err()
                .kind(),
            crate::ErrorKind::NotFound
        );
    }
}
