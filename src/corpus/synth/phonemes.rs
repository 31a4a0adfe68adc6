//! Syllables and stress from espeak-ng's phoneme mnemonics (`-x`).
//!
//! In that notation vowels are written with the letters `a e i o u A E I O U V @ 3 0`, possibly
//! followed by modifiers (`:` length, `#` and the digits `2`/`5` for variants); a run of vowel
//! letters is one syllable nucleus (`aI`, `oU`, `i@3`). A primary stress mark `'` or a
//! secondary one `,` stands immediately before the vowel of the syllable it stresses
//! (`t@m'A:roU`, `'EvrI2T,IN`).

/// The syllable structure of one word.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Syllables {
    /// Number of vowel nuclei (at least 1).
    pub count: usize,
    /// Index of the syllable with primary stress; the first one when the word has no `'`.
    pub primary: usize,
    /// Whether the word carries a primary stress mark at all.
    pub has_primary: bool,
}

fn is_vowel(c: char) -> bool {
    matches!(
        c,
        'a' | 'e' | 'i' | 'o' | 'u' | 'A' | 'E' | 'I' | 'O' | 'U' | 'V' | '@' | '3' | '0'
    )
}

fn is_modifier(c: char) -> bool {
    matches!(c, ':' | '#' | '2' | '5' | ';' | '-')
}

/// Parses one word's mnemonics.
pub fn syllables(word: &str) -> Syllables {
    let mut count = 0;
    let mut primary = None;
    let mut in_vowel = false;
    let mut pending_primary = false;
    for c in word.chars() {
        if is_vowel(c) {
            if !in_vowel {
                if pending_primary && primary.is_none() {
                    primary = Some(count);
                }
                pending_primary = false;
                count += 1;
            }
            in_vowel = true;
        } else if is_modifier(c) {
            // A modifier continues whatever it follows.
        } else if c == '\'' {
            pending_primary = true;
            in_vowel = false;
        } else {
            // Consonants and the secondary mark `,` end a nucleus.
            if c == ',' {
                pending_primary = false;
            }
            in_vowel = false;
        }
    }
    Syllables {
        count: count.max(1),
        primary: primary.unwrap_or(0),
        has_primary: primary.is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_nuclei_and_finds_primary_stress() {
        let s = syllables("'EvrI2T,IN");
        assert_eq!((s.count, s.primary, s.has_primary), (3, 0, true));
        let s = syllables("t@m'A:roU");
        assert_eq!((s.count, s.primary), (3, 1));
        let s = syllables("aId'i@");
        assert_eq!((s.count, s.primary), (2, 1));
        let s = syllables("p'i:t#3");
        assert_eq!((s.count, s.primary), (2, 0));
        let s = syllables("h'i@3");
        assert_eq!((s.count, s.primary), (1, 0));
        let s = syllables("Imp'o@t@nt");
        assert_eq!((s.count, s.primary), (3, 1));
    }

    #[test]
    fn unstressed_words_have_no_primary() {
        assert!(!syllables("D@2").has_primary);
        assert!(!syllables("b,Vt").has_primary);
        assert_eq!(syllables("").count, 1);
    }
}
