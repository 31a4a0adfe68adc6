//! A corpus read for use by `corpus export` and `build-db`: the same refusal rules as
//! `corpus check`, so a take that check calls unusable is refused, never skipped silently.

use super::audio::read_wav;
use super::check::assess;
use super::discover::{discover, TakeFiles};
use super::words::{read_words, Word};
use crate::motion::{bvh, Motion};
use crate::{Error, Result};
use std::path::Path;

/// One usable take, read: its motion at the source rate, 16 kHz mono audio and words.
pub struct UsableTake {
    pub motion: Motion,
    pub samples: Vec<f32>,
    pub words: Vec<Word>,
}

/// The takes of `dir`, refusing an incomplete take or an empty folder; warnings are logged.
pub fn discover_usable(dir: &Path) -> Result<Vec<TakeFiles>> {
    let discovery = discover(dir)?;
    if let Some(p) = discovery.problems.iter().find(|p| p.is_error()) {
        return Err(Error::invalid(format!(
            "{}: {} (run `qpgesture corpus check {}`)",
            dir.display(),
            p.message,
            dir.display()
        )));
    }
    if discovery.takes.is_empty() {
        return Err(Error::invalid(format!(
            "no takes (NAME.bvh + NAME.wav) in {}",
            dir.display()
        )));
    }
    for p in &discovery.problems {
        tracing::warn!("{}", p.message);
    }
    Ok(discovery.takes)
}

/// Reads one take of `dir`, refusing it (naming its problems) when check finds it unusable.
pub fn read_usable(dir: &Path, files: &TakeFiles) -> Result<UsableTake> {
    let (motion, warnings) = bvh::read(&files.bvh)?;
    let (samples, info) = read_wav(&files.wav)?;
    let words = match &files.words {
        Some(path) => read_words(path)?,
        None => Vec::new(),
    };
    let report = assess(
        files,
        Some((&motion, &warnings)),
        Some(&info),
        files.words.as_ref().map(|_| words.as_slice()),
        Vec::new(),
    );
    if !report.usable {
        let list: Vec<String> = report
            .problems
            .iter()
            .filter(|p| p.is_error())
            .map(|p| p.message.clone())
            .collect();
        return Err(Error::invalid(format!(
            "take {} is unusable: {} (run `qpgesture corpus check {}`)",
            files.name,
            list.join("; "),
            dir.display()
        )));
    }
    for p in &report.problems {
        tracing::warn!("take {}: {}", files.name, p.message);
    }
    Ok(UsableTake {
        motion,
        samples,
        words,
    })
}
