//! The TextGrid word reader on arbitrary bytes (any encoding the readers decode): an error or
//! words that keep the readers' promises (finite, ordered times; no silence markers).
#![no_main]

use libfuzzer_sys::fuzz_target;
use qpgesture::corpus::parse_words;
use qpgesture::corpus::words::is_non_word;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(words) = parse_words(Path::new("fuzz.TextGrid"), data) else {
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
});
