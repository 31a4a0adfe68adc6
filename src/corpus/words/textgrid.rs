//! Praat TextGrid, text formats: the long ("ooTextFile" with `xmin = …`, `intervals [1]:`
//! labels) and the short one (bare values, one per line, `!` comments). Both are read as one
//! stream of values, as Praat itself does: quoted strings (`""` escapes a quote), numbers and
//! `<exists>`/`<absent>` flags; labels such as `xmin =` or `intervals [3]:` are skipped.
//!
//! The words come from the interval tier named "words" (case-insensitive), else from the first
//! interval tier. Point tiers are read and skipped.

use super::{Entry, Word};
use crate::{Error, Result};
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
enum Value {
    Str(String),
    Num(f64),
    Flag(bool),
    /// An unquoted word that is neither a number nor one of the long format's labels.
    Bare(String),
}

#[derive(Debug)]
struct Token {
    value: Value,
    line: usize,
}

struct Tier {
    name: String,
    entries: Vec<Entry>,
}

pub(super) fn parse(path: &Path, text: &str) -> Result<Vec<Entry>> {
    if text.trim_start().starts_with("ooBinaryFile") {
        return Err(Error::parse(
            path,
            1,
            "binary TextGrid: save it from Praat as a text file",
        ));
    }
    let tokens = tokenize(path, text)?;
    let mut reader = Reader {
        path,
        tokens: tokens.into_iter(),
        last_line: 1,
    };
    let tiers = reader.textgrid()?;
    let chosen = tiers
        .iter()
        .position(|t| t.name.trim().eq_ignore_ascii_case("words"))
        .or(if tiers.is_empty() { None } else { Some(0) });
    match chosen {
        Some(i) => Ok(tiers
            .into_iter()
            .nth(i)
            .map(|t| t.entries)
            .unwrap_or_default()),
        None => Err(Error::parse(path, 1, "TextGrid has no interval tier")),
    }
}

fn tokenize(path: &Path, text: &str) -> Result<Vec<Token>> {
    let mut tokens = Vec::new();
    let mut chars = text.chars().peekable();
    let mut line = 1;
    while let Some(&c) = chars.peek() {
        match c {
            '\n' => {
                line += 1;
                chars.next();
            }
            c if c.is_whitespace() || c == '=' => {
                chars.next();
            }
            '!' => while chars.next_if(|&c| c != '\n').is_some() {},
            '"' => {
                let start = line;
                chars.next();
                let mut s = String::new();
                loop {
                    match chars.next() {
                        Some('"') if chars.peek() == Some(&'"') => {
                            chars.next();
                            s.push('"');
                        }
                        Some('"') => break,
                        Some(c) => {
                            if c == '\n' {
                                line += 1;
                            }
                            s.push(c);
                        }
                        None => return Err(Error::parse(path, start, "unterminated string")),
                    }
                }
                tokens.push(Token {
                    value: Value::Str(s),
                    line: start,
                });
            }
            _ => {
                let mut word = String::new();
                while let Some(c) = chars.next_if(|&c| !c.is_whitespace() && c != '=' && c != '"') {
                    word.push(c);
                }
                let value = match word.as_str() {
                    "<exists>" => Some(Value::Flag(true)),
                    "<absent>" => Some(Value::Flag(false)),
                    w if is_label(w) => None,
                    w => Some(match w.parse() {
                        Ok(x)
                            if w.starts_with(|c: char| c.is_ascii_digit() || "+-.".contains(c)) =>
                        {
                            Value::Num(x)
                        }
                        _ => Value::Bare(word.clone()),
                    }),
                };
                if let Some(value) = value {
                    tokens.push(Token { value, line });
                }
            }
        }
    }
    Ok(tokens)
}

/// The labels of the long text format (`xmin =`, `intervals [3]:`, `tiers? <exists>`, …).
fn is_label(word: &str) -> bool {
    const LABELS: [&str; 18] = [
        "File",
        "type",
        "Object",
        "class",
        "xmin",
        "xmax",
        "tiers?",
        "size",
        "item",
        "[]:",
        "intervals",
        "intervals:",
        "points",
        "points:",
        "name",
        "text",
        "number",
        "mark",
    ];
    LABELS.contains(&word)
        || word
            .strip_prefix('[')
            .and_then(|w| w.strip_suffix("]:"))
            .is_some_and(|n| n.chars().all(|c| c.is_ascii_digit()))
}

struct Reader<'a> {
    path: &'a Path,
    tokens: std::vec::IntoIter<Token>,
    last_line: usize,
}

impl Reader<'_> {
    fn next(&mut self, what: &str) -> Result<Token> {
        match self.tokens.next() {
            Some(t) => {
                self.last_line = t.line;
                Ok(t)
            }
            None => Err(Error::parse(
                self.path,
                self.last_line,
                format!("file ends where {what} was expected"),
            )),
        }
    }

    fn string(&mut self, what: &str) -> Result<(String, usize)> {
        let t = self.next(what)?;
        match t.value {
            Value::Str(s) => Ok((s, t.line)),
            other => Err(self.unexpected(what, &other, t.line)),
        }
    }

    fn number(&mut self, what: &str) -> Result<(f64, usize)> {
        let t = self.next(what)?;
        match t.value {
            Value::Num(x) => Ok((x, t.line)),
            other => Err(self.unexpected(what, &other, t.line)),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize> {
        let (x, line) = self.number(what)?;
        if x >= 0.0 && x.fract() == 0.0 && x < 1e9 {
            Ok(x as usize)
        } else {
            Err(Error::parse(
                self.path,
                line,
                format!("{what} must be a count, found {x}"),
            ))
        }
    }

    fn unexpected(&self, what: &str, found: &Value, line: usize) -> Error {
        let found = match found {
            Value::Str(s) => format!("the string {s:?}"),
            Value::Num(x) => format!("the number {x}"),
            Value::Flag(true) => "<exists>".into(),
            Value::Flag(false) => "<absent>".into(),
            Value::Bare(w) => format!("{w:?}"),
        };
        Error::parse(self.path, line, format!("expected {what}, found {found}"))
    }

    /// The interval tiers, in file order.
    fn textgrid(&mut self) -> Result<Vec<Tier>> {
        let (file_type, line) = self.string("the file type \"ooTextFile\"")?;
        if file_type != "ooTextFile" {
            return Err(Error::parse(
                self.path,
                line,
                format!("file type {file_type:?}, expected \"ooTextFile\""),
            ));
        }
        let (class, line) = self.string("the object class \"TextGrid\"")?;
        if class != "TextGrid" {
            return Err(Error::parse(
                self.path,
                line,
                format!("object class {class:?}, expected \"TextGrid\""),
            ));
        }
        self.number("the TextGrid's xmin")?;
        self.number("the TextGrid's xmax")?;
        let t = self.next("<exists> or <absent> (tiers?)")?;
        match t.value {
            Value::Flag(true) => {}
            Value::Flag(false) => return Ok(Vec::new()),
            other => return Err(self.unexpected("<exists> or <absent> (tiers?)", &other, t.line)),
        }
        let n = self.count("the number of tiers")?;
        let mut tiers = Vec::new();
        for k in 1..=n {
            if let Some(tier) = self.tier(k)? {
                tiers.push(tier);
            }
        }
        Ok(tiers)
    }

    /// One tier; `None` for a point tier.
    fn tier(&mut self, k: usize) -> Result<Option<Tier>> {
        let (class, line) = self.string(&format!("the class of tier {k}"))?;
        let (name, _) = self.string(&format!("the name of tier {k}"))?;
        self.number(&format!("the xmin of tier {name:?}"))?;
        self.number(&format!("the xmax of tier {name:?}"))?;
        match class.as_str() {
            "IntervalTier" => {
                let n = self.count(&format!("the number of intervals of tier {name:?}"))?;
                let mut entries = Vec::with_capacity(n);
                for i in 1..=n {
                    let what =
                        |field: &str| format!("the {field} of interval {i} of tier {name:?}");
                    let (start, line) = self.number(&what("xmin"))?;
                    let (end, _) = self.number(&what("xmax"))?;
                    let (text, _) = self.string(&what("text"))?;
                    entries.push(Entry {
                        line,
                        word: Word { text, start, end },
                    });
                }
                Ok(Some(Tier { name, entries }))
            }
            "TextTier" => {
                let n = self.count(&format!("the number of points of tier {name:?}"))?;
                for i in 1..=n {
                    self.number(&format!("the time of point {i} of tier {name:?}"))?;
                    self.string(&format!("the mark of point {i} of tier {name:?}"))?;
                }
                Ok(None)
            }
            other => Err(Error::parse(
                self.path,
                line,
                format!("tier class {other:?}, expected \"IntervalTier\" or \"TextTier\""),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LONG: &str = r#"File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0 
xmax = 2.5 
tiers? <exists> 
size = 3 
item []: 
    item [1]:
        class = "TextTier" 
        name = "beats" 
        xmin = 0 
        xmax = 2.5 
        points: size = 1 
        points [1]:
            number = 0.7 
            mark = "x" 
    item [2]:
        class = "IntervalTier" 
        name = "phones" 
        xmin = 0 
        xmax = 2.5 
        intervals: size = 1 
        intervals [1]:
            xmin = 0 
            xmax = 2.5 
            text = "AH0" 
    item [3]:
        class = "IntervalTier" 
        name = "Words" 
        xmin = 0 
        xmax = 2.5 
        intervals: size = 3 
        intervals [1]:
            xmin = 0 
            xmax = 1 
            text = "" 
        intervals [2]:
            xmin = 1 
            xmax = 1.75 
            text = "say ""hi""" 
        intervals [3]:
            xmin = 1.75 
            xmax = 2.5 
            text = "there" 
"#;

    const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n2.5\n<exists>\n1\n\"IntervalTier\"\n\"utterance\"\n0\n2.5\n2\n0\n1.25\n\"hello\" ! a comment\n1.25\n2.5\n\"wörld\"\n";

    fn words(text: &str) -> Vec<(String, f64, f64, usize)> {
        parse(Path::new("t.TextGrid"), text)
            .unwrap()
            .into_iter()
            .map(|e| (e.word.text, e.word.start, e.word.end, e.line))
            .collect()
    }

    #[test]
    fn long_format_picks_the_words_tier() {
        let w = words(LONG);
        assert_eq!(w.len(), 3);
        assert_eq!(w[1], ("say \"hi\"".into(), 1.0, 1.75, 39));
        assert_eq!(w[2].0, "there");
    }

    #[test]
    fn short_format_falls_back_to_the_first_interval_tier() {
        let w = words(SHORT);
        assert_eq!(
            w,
            [
                ("hello".into(), 0.0, 1.25, 13),
                ("wörld".into(), 1.25, 2.5, 16)
            ]
        );
    }

    #[test]
    fn truncated_and_malformed_files_name_a_line() {
        let cut: String = LONG.lines().take(38).collect::<Vec<_>>().join("\n");
        let err = parse(Path::new("t.TextGrid"), &cut)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("t.TextGrid:"), "{err}");
        assert!(err.contains("file ends"), "{err}");
        let bad = LONG.replace("xmax = 1.75", "xmax = \"oops\"");
        let err = parse(Path::new("t.TextGrid"), &bad)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("t.TextGrid:40:"), "{err}");
        let err = parse(
            Path::new("t.TextGrid"),
            "File type = \"ooTextFile\"\nObject class = \"Sound\"\n",
        )
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("t.TextGrid:2:"), "{err}");
    }

    #[test]
    fn no_tiers() {
        let text = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<absent>\n";
        assert!(parse(Path::new("t.TextGrid"), text).is_err());
    }
}
