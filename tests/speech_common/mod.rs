//! Shared by the engine, session and server tests: whether setup made the default database and
//! text encoder, and synthetic speech to feed them.
#![allow(dead_code)]

use indicatif::ProgressBar;
use qpgesture::corpus::synth::{self, SynthOptions};
use qpgesture::corpus::{read_words, Word};
use qpgesture::database::default_path;
use qpgesture::models::default_dir;
use qpgesture::models::set::card_path;
use qpgesture::models::Role;
use std::path::{Path, PathBuf};

/// Whether `models/default` has the text encoder and the default database (both made by
/// `scripts/setup.sh`); prints why a test skips when not.
pub fn defaults_present() -> bool {
    let text = card_path(&default_dir(), Role::TextEncoder);
    for path in [text, default_path()] {
        if !path.is_file() {
            super::skip::skip(format_args!(
                "{} is absent (made by scripts/setup.sh)",
                path.display()
            ));
            return false;
        }
    }
    true
}

/// One synthetic take of `seconds` by speaker seed `seed` (the default database is seed 1, so
/// other seeds speak other sentences), in `dir`: its WAV and its words.
pub fn synthetic_take(dir: &Path, seed: u64, seconds: f64) -> (PathBuf, Vec<Word>) {
    let out = dir.join(format!("speech-{seed}"));
    synth::generate(
        &SynthOptions {
            out: out.clone(),
            minutes: seconds / 60.0,
            seed,
            takes: Some(1),
            take_seconds: None,
            jobs: 1,
        },
        &ProgressBar::hidden(),
    )
    .unwrap_or_else(|e| panic!("synth-corpus failed (is espeak-ng installed?): {e}"));
    let wav = std::fs::read_dir(&out)
        .expect("corpus dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "wav"))
        .expect("a WAV");
    let words = read_words(&wav.with_extension("TextGrid"))
        .or_else(|_| read_words(&wav.with_extension("json")))
        .expect("words");
    (wav, words)
}
