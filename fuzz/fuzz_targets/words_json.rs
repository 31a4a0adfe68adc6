//! The json word reader on arbitrary bytes (any encoding the readers decode): an error or
//! words that keep the readers' promises (finite, ordered times; no silence markers).
#![no_main]

#[path = "words_check.rs"]
mod words_check;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| words_check::check("json", data));
