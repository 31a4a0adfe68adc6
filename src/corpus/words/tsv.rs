//! GENEA-style word lists: one `start<TAB>end<TAB>word` line per word, seconds.
//!
//! Tolerated: a header line (a first line whose start and end fields are not numbers), blank
//! lines, `\r\n` endings, extra columns after the word (ignored), and comma-separated lines
//! (`start,end,word`, where the word is everything after the second comma) in files without
//! tabs.

use super::{Entry, Word};
use crate::{Error, Result};
use std::path::Path;

pub(super) fn parse(path: &Path, text: &str) -> Result<Vec<Entry>> {
    let mut entries = Vec::new();
    let mut seen_content = false;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let row = raw.trim_end_matches('\r');
        if row.trim().is_empty() {
            continue;
        }
        let first = !seen_content;
        seen_content = true;
        let fields = split(row);
        let (start, end) = match (number(fields.first()), number(fields.get(1))) {
            (Some(s), Some(e)) => (s, e),
            _ if first => continue, // a header
            _ => {
                return Err(Error::parse(
                    path,
                    line,
                    format!("expected `start<TAB>end<TAB>word` in seconds, found {row:?}"),
                ))
            }
        };
        let text = fields.get(2).map(|s| s.trim()).unwrap_or_default();
        entries.push(Entry {
            line,
            word: Word {
                text: text.to_owned(),
                start,
                end,
            },
        });
    }
    Ok(entries)
}

fn split(row: &str) -> Vec<&str> {
    if row.contains('\t') {
        row.split('\t').collect()
    } else if row.contains(',') {
        row.splitn(3, ',').collect()
    } else {
        row.split_whitespace().collect()
    }
}

fn number(field: Option<&&str>) -> Option<f64> {
    field.and_then(|f| f.trim().parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(text: &str) -> Vec<(String, f64, f64)> {
        parse(Path::new("w.tsv"), text)
            .unwrap()
            .into_iter()
            .map(|e| (e.word.text, e.word.start, e.word.end))
            .collect()
    }

    #[test]
    fn tabs_header_commas_and_blanks() {
        let w = words("start\tend\tword\r\n0.1\t0.4\thello\r\n\n0.5\t0.9\tworld\textra\n");
        assert_eq!(w, [("hello".into(), 0.1, 0.4), ("world".into(), 0.5, 0.9)]);
        let w = words("0,1.5,well, yes\n");
        assert_eq!(w, [("well, yes".into(), 0.0, 1.5)]);
        let w = words("1 2 word\n");
        assert_eq!(w, [("word".into(), 1.0, 2.0)]);
    }

    #[test]
    fn bad_line_reports_its_number() {
        let err = parse(Path::new("w.tsv"), "0\t1\ta\n\nx\t2\tb\n").unwrap_err();
        assert!(err.to_string().starts_with("w.tsv:3:"), "{err}");
    }

    #[test]
    fn a_missing_word_is_empty() {
        assert_eq!(words("0\t1\n"), [(String::new(), 0.0, 1.0)]);
    }
}
