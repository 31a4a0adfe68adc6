//! JSON word lists: either `[{"word": …, "start": …, "end": …}, …]` or
//! `{"words": [ … ], …}` (other top-level keys ignored). Each word's text is under `word` or
//! `text`; other keys of a word (confidence, speaker, …) are ignored. Errors name the line of the
//! word they concern.

use super::{Entry, Word};
use crate::{Error, Result};
use serde::Deserialize;
use serde_json::value::RawValue;
use std::path::Path;

#[derive(Deserialize)]
struct Wrapper<'a> {
    #[serde(borrow)]
    words: Vec<&'a RawValue>,
}

#[derive(Deserialize)]
struct JsonWord {
    #[serde(alias = "text")]
    word: String,
    start: f64,
    end: f64,
}

pub(super) fn parse(path: &Path, text: &str) -> Result<Vec<Entry>> {
    let json_err = |e: serde_json::Error, base: usize| {
        Error::parse(path, base + e.line().max(1) - 1, e.to_string())
    };
    let items: Vec<&RawValue> = match text.trim_start().chars().next() {
        Some('[') => serde_json::from_str(text).map_err(|e| json_err(e, 1))?,
        Some('{') => {
            serde_json::from_str::<Wrapper>(text)
                .map_err(|e| json_err(e, 1))?
                .words
        }
        _ => {
            return Err(Error::parse(
                path,
                1,
                "expected a JSON list of words or an object with a \"words\" list",
            ))
        }
    };
    items
        .into_iter()
        .map(|raw| {
            let line = line_of(text, raw.get());
            let w: JsonWord = serde_json::from_str(raw.get()).map_err(|e| json_err(e, line))?;
            Ok(Entry {
                line,
                word: Word {
                    text: w.word,
                    start: w.start,
                    end: w.end,
                },
            })
        })
        .collect()
}

/// The 1-based line on which `part`, a slice borrowed from `whole`, starts.
fn line_of(whole: &str, part: &str) -> usize {
    let offset = (part.as_ptr() as usize).saturating_sub(whole.as_ptr() as usize);
    1 + whole.as_bytes()[..offset.min(whole.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(json: &str) -> Vec<(String, f64, f64, usize)> {
        parse(Path::new("w.json"), json)
            .unwrap()
            .into_iter()
            .map(|e| (e.word.text, e.word.start, e.word.end, e.line))
            .collect()
    }

    #[test]
    fn list_and_object_forms() {
        let list = "[\n {\"word\": \"hi\", \"start\": 0.5, \"end\": 1},\n {\"text\": \"yo\", \"start\": 1, \"end\": 2, \"conf\": 0.9}\n]";
        assert_eq!(
            texts(list),
            [("hi".into(), 0.5, 1.0, 2), ("yo".into(), 1.0, 2.0, 3)]
        );
        let obj = "{\"name\": \"take\",\n \"words\": [\n\n {\"word\": \"a\", \"start\": 0, \"end\": 0.1}]}";
        assert_eq!(texts(obj), [("a".into(), 0.0, 0.1, 4)]);
    }

    #[test]
    fn errors_name_the_line() {
        let missing =
            "[\n{\"word\": \"a\", \"start\": 0, \"end\": 1},\n{\"word\": \"b\",\n \"end\": 1}\n]";
        let err = parse(Path::new("w.json"), missing).unwrap_err().to_string();
        assert!(
            err.starts_with("w.json:3:") || err.starts_with("w.json:4:"),
            "{err}"
        );
        assert!(err.contains("start"), "{err}");
        let syntax = "[\n{\"word\": \"a\",, }]";
        let err = parse(Path::new("w.json"), syntax).unwrap_err().to_string();
        assert!(err.starts_with("w.json:2:"), "{err}");
        assert!(parse(Path::new("w.json"), "42").is_err());
    }
}
