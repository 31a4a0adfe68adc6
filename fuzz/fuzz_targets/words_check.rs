//! What the three word-reader targets check: `data` read as a word file with `extension` is an
//! error or words that keep the readers' promises (finite, ordered times; no silence markers).

use qpgesture::corpus::parse_words;
use qpgesture::corpus::words::is_non_word;
use std::path::Path;

pub fn check(extension: &str, data: &[u8]) {
    let Ok(words) = parse_words(Path::new(&format!("fuzz.{extension}")), data) else {
        return;
    };
    for w in &words {
        assert!(
            w.start.is_finite() && w.end.is_finite() && w.start >= 0.0,
            "{w:?}"
        );
        assert!(w.start <= w.end, "{w:?}");
        assert!(!is_non_word(&w.text), "{w:?}");
    }
    for pair in words.windows(2) {
        assert!(pair[0].start <= pair[1].start, "{pair:?}");
    }
}
