//! Word-level transcripts: Praat TextGrid (long and short text formats), GENEA TSV and JSON.
//!
//! Every reader yields [`Word`]s in seconds from the take's start, validated (finite,
//! non-negative, `start <= end`), with silence and non-speech markers dropped, sorted by start
//! (then end). Markers dropped, compared case-insensitively after trimming: the empty text and
//! `sil`, `sp`, `spn`, `<eps>`, `<sil>`, `<sp>`, `<spn>`, `<unk>`, the labels Montreal Forced
//! Aligner, Kaldi and HTK-style aligners put on pauses, spoken noise and unknown words. An
//! unknown word carries no text to embed, so it is treated like noise.

mod json;
mod text;
mod textgrid;
mod tsv;

pub use text::read_text;

use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One transcribed word, times in seconds from the take's start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Word {
    pub text: String,
    pub start: f64,
    pub end: f64,
}

/// The file extensions that hold words, in the order discovery prefers them.
pub const EXTENSIONS: [&str; 3] = ["TextGrid", "tsv", "json"];

const NON_WORDS: [&str; 9] = [
    "", "sil", "sp", "spn", "<eps>", "<sil>", "<sp>", "<spn>", "<unk>",
];

/// Whether a label marks silence or non-speech rather than a word.
pub fn is_non_word(text: &str) -> bool {
    let t = text.trim();
    NON_WORDS.iter().any(|m| m.eq_ignore_ascii_case(t))
}

/// Reads a transcript by its extension (`.TextGrid`, `.tsv`, `.json`; case-insensitive).
pub fn read_words(path: &Path) -> Result<Vec<Word>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_words(path, &bytes)
}

/// Reads a transcript held in memory, by the extension of `path` (which also labels errors),
/// with the same checks as [`read_words`].
pub fn parse_words(path: &Path, bytes: &[u8]) -> Result<Vec<Word>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    let text = text::decode(path, bytes)?;
    let entries = match ext.as_str() {
        "textgrid" => textgrid::parse(path, &text)?,
        "tsv" | "csv" => tsv::parse(path, &text)?,
        "json" => json::parse(path, &text)?,
        _ => {
            return Err(Error::invalid(format!(
                "{}: not a transcript (expected .TextGrid, .tsv or .json)",
                path.display()
            )))
        }
    };
    finish(path, entries)
}

/// A word as a reader found it, with the 1-based line it starts on.
#[derive(Debug, Clone)]
struct Entry {
    line: usize,
    word: Word,
}

/// Validates times, drops non-words, trims texts and sorts.
fn finish(path: &Path, entries: Vec<Entry>) -> Result<Vec<Word>> {
    let mut words = Vec::with_capacity(entries.len());
    for Entry { line, mut word } in entries {
        if !word.start.is_finite() || !word.end.is_finite() {
            return Err(Error::parse(path, line, "word time is not a finite number"));
        }
        if word.start < 0.0 {
            return Err(Error::parse(
                path,
                line,
                format!("word {:?} starts before 0 ({} s)", word.text, word.start),
            ));
        }
        if word.start > word.end {
            return Err(Error::parse(
                path,
                line,
                format!(
                    "word {:?} starts after it ends ({} s > {} s)",
                    word.text, word.start, word.end
                ),
            ));
        }
        if is_non_word(&word.text) {
            continue;
        }
        word.text = word.text.trim().to_owned();
        words.push(word);
    }
    words.sort_by(|a, b| a.start.total_cmp(&b.start).then(a.end.total_cmp(&b.end)));
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(line: usize, text: &str, start: f64, end: f64) -> Entry {
        Entry {
            line,
            word: Word {
                text: text.into(),
                start,
                end,
            },
        }
    }

    #[test]
    fn finish_sorts_and_drops_non_words() {
        let words = finish(
            Path::new("w.tsv"),
            vec![
                entry(1, " b ", 2.0, 3.0),
                entry(2, "SIL", 0.0, 1.0),
                entry(3, "a", 1.0, 1.5),
                entry(4, "<unk>", 1.5, 2.0),
            ],
        )
        .unwrap();
        let texts: Vec<_> = words.iter().map(|w| w.text.as_str()).collect();
        assert_eq!(texts, ["a", "b"]);
    }

    #[test]
    fn finish_rejects_bad_times_with_line() {
        for (s, e) in [
            (2.0, 1.0),
            (-0.5, 1.0),
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
        ] {
            let err = finish(Path::new("w.tsv"), vec![entry(7, "x", s, e)]).unwrap_err();
            assert!(err.to_string().starts_with("w.tsv:7:"), "{err}");
        }
    }

    #[test]
    fn bytes_read_by_the_extension_of_their_name() {
        let tsv = "0.5\t1.0\tfirst\n";
        let words = parse_words(Path::new("w.TSV"), tsv.as_bytes()).unwrap();
        assert_eq!(words[0].text, "first");
        let json = br#"[{"text":"a","start":0,"end":1}]"#;
        assert_eq!(parse_words(Path::new("w.json"), json).unwrap()[0].end, 1.0);
        let err = parse_words(Path::new("w.txt"), b"a").unwrap_err();
        assert!(err.to_string().contains("not a transcript"), "{err}");
    }

    #[test]
    fn non_words() {
        assert!(is_non_word(""));
        assert!(is_non_word("  sp "));
        assert!(is_non_word("<EPS>"));
        assert!(!is_non_word("spin"));
        assert!(!is_non_word("i"));
    }
}
