//! Bounds on what a client may send, so that what a request costs follows the audio time it
//! declares and the bytes it sends, never a rate or a length it picks: the lowest sample rate,
//! the longest word and the most words in one step's text context.

use crate::corpus::Word;
use crate::error::echo;
use crate::{Error, Result};
use std::collections::BTreeMap;

/// The input limits of one stream (or `Generate` request).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputLimits {
    /// The lowest sample rate a client may declare, in Hz. Below it a few bytes would stand for
    /// hours of audio.
    pub min_sample_rate: u32,
    /// The most characters of one word.
    pub max_word_chars: usize,
    /// The most words of one step's text context.
    pub max_context_words: usize,
}

impl Default for InputLimits {
    fn default() -> Self {
        InputLimits {
            min_sample_rate: 8_000,
            max_word_chars: 100,
            max_context_words: 64,
        }
    }
}

impl InputLimits {
    /// Refuses a sample rate below the limit (or above `max`).
    pub fn check_sample_rate(&self, rate: u32, max: u32) -> Result<()> {
        if rate < self.min_sample_rate || rate > max {
            return Err(Error::invalid(format!(
                "sample rate {rate} Hz: must be {} to {max} Hz",
                self.min_sample_rate
            )));
        }
        Ok(())
    }
}

/// Admits a stream's words one by one, in order of start, refusing a word longer than
/// [`InputLimits::max_word_chars`] and a word that would put more than
/// [`InputLimits::max_context_words`] words into one step's context.
///
/// A context is the words whose centres lie within `radius` of a step's centre, so all its
/// words lie within `2·radius` of each other. A word is refused when that many words already
/// lie within `2·radius` of its centre: then the last word of any context saw all the others
/// there when it came, and no context holds more than the limit. Words come in order of start
/// and a centre is never before its start, so centres more than `2·radius` before the newest
/// start are forgotten; what is kept is bounded by how far words may reach past the audio.
#[derive(Debug, Clone)]
pub struct WordBudget {
    limits: InputLimits,
    /// The width of a context: twice the text radius, in seconds.
    width: f64,
    /// Word centres (as the bits of a non-negative `f64`, which order as the numbers do) and how
    /// many words have each.
    centres: BTreeMap<u64, usize>,
}

impl WordBudget {
    pub fn new(limits: InputLimits, text_radius_seconds: f64) -> WordBudget {
        WordBudget {
            limits,
            width: 2.0 * text_radius_seconds.max(0.0),
            centres: BTreeMap::new(),
        }
    }

    /// Refuses a word that is too long; checks nothing else.
    pub fn check_length(&self, word: &Word) -> Result<()> {
        let max = self.limits.max_word_chars;
        if word.text.chars().nth(max).is_some() {
            return Err(Error::invalid(format!(
                "word {} is longer than {max} characters",
                echo(&word.text)
            )));
        }
        Ok(())
    }

    /// Admits `word` (finite, `0 ≤ start ≤ end`, not starting before the previous word), or
    /// refuses it, leaving the budget as it was.
    pub fn admit(&mut self, word: &Word) -> Result<()> {
        self.check_length(word)?;
        let centre = 0.5 * (word.start + word.end);
        let forget_before = (word.start - self.width).max(0.0);
        while let Some((&c, _)) = self.centres.first_key_value() {
            if f64::from_bits(c) >= forget_before {
                break;
            }
            self.centres.pop_first();
        }
        let max = self.limits.max_context_words;
        let lo = (centre - self.width).max(0.0).to_bits();
        let hi = (centre + self.width).to_bits();
        let mut near = 0usize;
        for (_, n) in self.centres.range(lo..=hi) {
            near += n;
            if near >= max {
                return Err(Error::invalid(format!(
                    "word {} at {} s: {max} words already lie within {} s of it, and a step's text \
                     context holds at most {max} words",
                    echo(&word.text),
                    word.start,
                    self.width
                )));
            }
        }
        *self.centres.entry(centre.to_bits()).or_default() += 1;
        Ok(())
    }
}

/// Checks a whole utterance's words (`Generate`) as a stream would admit them.
pub fn check_words(words: &[Word], limits: InputLimits, text_radius_seconds: f64) -> Result<()> {
    let mut order: Vec<&Word> = words.iter().collect();
    order.sort_by(|a, b| a.start.total_cmp(&b.start));
    let mut budget = WordBudget::new(limits, text_radius_seconds);
    for w in order {
        if !(w.start.is_finite() && w.end.is_finite()) || w.start < 0.0 || w.end < w.start {
            return Err(Error::invalid(format!(
                "word {}: start and end must be finite seconds with 0 ≤ start ≤ end",
                echo(&w.text)
            )));
        }
        budget.admit(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn word(text: &str, start: f64, end: f64) -> Word {
        Word {
            text: text.into(),
            start,
            end,
        }
    }

    fn limits() -> InputLimits {
        InputLimits {
            min_sample_rate: 8000,
            max_word_chars: 5,
            max_context_words: 3,
        }
    }

    #[test]
    fn long_words_are_refused_with_their_text_cut() {
        let mut b = WordBudget::new(limits(), 0.5);
        assert!(b.admit(&word("hello", 0.0, 0.1)).is_ok());
        let long = "x".repeat(10_000);
        let e = b.admit(&word(&long, 0.2, 0.3)).unwrap_err();
        assert!(e.to_string().contains("longer than 5"), "{e}");
        assert!(e.to_string().len() < 200, "{e}");
        assert!(b.admit(&word("héllo", 0.2, 0.3)).is_ok());
    }

    #[test]
    fn dense_words_are_refused_and_sparse_ones_are_not() {
        let mut b = WordBudget::new(limits(), 0.5);
        for i in 0..3 {
            b.admit(&word("a", 0.1 * f64::from(i), 0.1 * f64::from(i)))
                .unwrap();
        }
        let e = b.admit(&word("b", 0.3, 0.3)).unwrap_err();
        assert!(e.to_string().contains("at most 3 words"), "{e}");
        // Words a second apart never share a context.
        let mut b = WordBudget::new(limits(), 0.5);
        for i in 0..1000 {
            b.admit(&word("a", 1.5 * f64::from(i), 1.5 * f64::from(i) + 0.2))
                .unwrap();
        }
        assert!(b.centres.len() <= 3, "{}", b.centres.len());
    }

    #[test]
    fn long_lasting_words_still_count_where_their_centres_are() {
        let mut b = WordBudget::new(limits(), 0.5);
        for i in 0..3 {
            b.admit(&word("a", f64::from(i), 200.0 - f64::from(i)))
                .unwrap();
        }
        assert!(b.admit(&word("a", 3.0, 197.0)).is_err());
    }

    #[test]
    fn a_whole_utterance_is_checked_in_order_of_start() {
        let words = [
            word("a", 0.3, 0.3),
            word("b", 0.0, 0.1),
            word("c", 0.2, 0.2),
        ];
        assert!(check_words(&words, limits(), 0.5).is_ok());
        let mut dense = words.to_vec();
        dense.push(word("d", 0.1, 0.1));
        assert!(check_words(&dense, limits(), 0.5).is_err());
        assert!(check_words(&[word("a", f64::NAN, 0.0)], limits(), 0.5).is_err());
    }

    #[test]
    fn sample_rates_below_the_minimum_are_refused() {
        let l = limits();
        assert!(l.check_sample_rate(8000, 192_000).is_ok());
        let e = l.check_sample_rate(1, 192_000).unwrap_err();
        assert!(e.to_string().contains("8000 to 192000"), "{e}");
        assert!(l.check_sample_rate(192_001, 192_000).is_err());
    }
}
