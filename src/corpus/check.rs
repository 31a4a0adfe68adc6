//! `qpgesture corpus check`: what each take holds and what is wrong with it.
//!
//! A take is unusable when it has an error: its BVH, WAV or transcript cannot be read, its
//! motion or audio is empty, a canonical joint is missing, or motion and audio durations differ
//! by more than [`MAX_DURATION_GAP`]. Warnings leave it usable: the BVH reader's warnings (such
//! as a `Frames:` line that disagrees with the data), no transcript or an empty one, words that
//! end after the audio. The corpus is usable when every take is and discovery found no
//! incomplete take and at least one take.

use super::audio::{verify_wav, WavInfo};
use super::discover::{discover, TakeFiles};
use super::problem::Problem;
use super::words::{read_words, Word};
use crate::motion::canonical::JointMap;
use crate::motion::{bvh, Motion};
use crate::Result;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Motion and audio durations may differ by this much (seconds).
pub const MAX_DURATION_GAP: f64 = 0.5;
/// Words may end this long after the audio (seconds) before it is reported.
pub const WORD_END_TOLERANCE: f64 = 0.05;

#[derive(Debug, Clone, Serialize)]
pub struct MotionSummary {
    pub file: PathBuf,
    pub source_fps: f64,
    pub frames: usize,
    pub duration: f64,
    pub joints_found: Vec<String>,
    pub joints_missing: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct AudioSummary {
    pub file: PathBuf,
    pub sample_rate: u32,
    pub channels: u16,
    pub encoding: String,
    pub duration: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct WordsSummary {
    pub file: PathBuf,
    pub count: usize,
    /// The end of the last word (seconds), 0 without words.
    pub duration: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct TakeReport {
    pub name: String,
    pub usable: bool,
    pub motion: Option<MotionSummary>,
    pub audio: Option<AudioSummary>,
    pub words: Option<WordsSummary>,
    pub problems: Vec<Problem>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CorpusReport {
    pub dir: PathBuf,
    pub takes: Vec<TakeReport>,
    /// Problems of the folder rather than of a take (incomplete takes, stray transcripts).
    pub problems: Vec<Problem>,
    pub usable: bool,
}

impl CorpusReport {
    pub fn usable_takes(&self) -> usize {
        self.takes.iter().filter(|t| t.usable).count()
    }

    pub fn warnings(&self) -> usize {
        self.problems
            .iter()
            .chain(self.takes.iter().flat_map(|t| &t.problems))
            .filter(|p| !p.is_error())
            .count()
    }
}

/// Checks every take of `dir`. Fails only when the folder cannot be listed; everything wrong
/// with the takes is in the report.
pub fn check(dir: &Path) -> Result<CorpusReport> {
    let discovery = discover(dir)?;
    let bar = progress(discovery.takes.len(), "checking");
    let mut takes = Vec::with_capacity(discovery.takes.len());
    for files in &discovery.takes {
        bar.set_message(files.name.clone());
        takes.push(check_take(files));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut problems = discovery.problems;
    if takes.is_empty() {
        problems.push(Problem::error(format!(
            "no takes (NAME.bvh + NAME.wav) in {}",
            dir.display()
        )));
    }
    let usable = takes.iter().all(|t| t.usable) && !problems.iter().any(Problem::is_error);
    Ok(CorpusReport {
        dir: dir.to_path_buf(),
        takes,
        problems,
        usable,
    })
}

/// Reads one take's files (audio decoded but not resampled) and reports on them.
pub fn check_take(files: &TakeFiles) -> TakeReport {
    let mut load_problems = Vec::new();
    let motion = match bvh::read(&files.bvh) {
        Ok(m) => Some(m),
        Err(e) => {
            load_problems.push(Problem::error(format!("motion unreadable: {e}")));
            None
        }
    };
    let audio = match verify_wav(&files.wav) {
        Ok(info) => Some(info),
        Err(e) => {
            load_problems.push(Problem::error(format!("audio unreadable: {e}")));
            None
        }
    };
    let words = match files.words.as_deref().map(read_words) {
        Some(Ok(w)) => Some(w),
        Some(Err(e)) => {
            load_problems.push(Problem::error(format!("transcript unreadable: {e}")));
            None
        }
        None => None,
    };
    let motion = motion.as_ref().map(|(m, w)| (m, w.as_slice()));
    assess(
        files,
        motion,
        audio.as_ref(),
        words.as_deref(),
        load_problems,
    )
}

/// The report on a take from what could be read of it; `load_problems` are the read failures.
/// Shared with export, which refuses a take this finds unusable.
pub fn assess(
    files: &TakeFiles,
    motion: Option<(&Motion, &[String])>,
    audio: Option<&WavInfo>,
    words: Option<&[Word]>,
    load_problems: Vec<Problem>,
) -> TakeReport {
    let mut problems = load_problems;
    let motion = motion.map(|(m, warnings)| {
        problems.extend(
            warnings
                .iter()
                .map(|w| Problem::warning(format!("motion: {w}"))),
        );
        if m.frames.is_empty() {
            problems.push(Problem::error("motion has no frames"));
        }
        let (found, missing) = canonical_coverage(m);
        if !missing.is_empty() {
            problems.push(Problem::error(format!(
                "missing canonical joints: {}",
                missing.join(", ")
            )));
        }
        MotionSummary {
            file: files.bvh.clone(),
            source_fps: m.fps,
            frames: m.frames.len(),
            duration: m.duration(),
            joints_found: found,
            joints_missing: missing,
        }
    });
    let audio = audio.map(|info| {
        if info.frames == 0 {
            problems.push(Problem::error("audio has no samples"));
        }
        AudioSummary {
            file: files.wav.clone(),
            sample_rate: info.sample_rate,
            channels: info.channels,
            encoding: info.encoding(),
            duration: info.duration(),
        }
    });
    if let (Some(m), Some(a)) = (&motion, &audio) {
        let gap = (m.duration - a.duration).abs();
        if gap > MAX_DURATION_GAP {
            problems.push(Problem::error(format!(
                "motion ({:.2} s) and audio ({:.2} s) differ by {gap:.2} s, more than {MAX_DURATION_GAP} s",
                m.duration, a.duration
            )));
        }
    }
    let words = match (files.words.as_ref(), words) {
        (None, _) => {
            problems.push(Problem::warning(
                "no transcript: no words, no text features, the take is one clip",
            ));
            None
        }
        (Some(_), None) => None, // unreadable, already reported
        (Some(file), Some(words)) => {
            let end = words.iter().map(|w| w.end).fold(0.0, f64::max);
            if words.is_empty() {
                problems.push(Problem::warning("the transcript holds no words"));
            }
            if let Some(a) = &audio {
                let late: Vec<&Word> = words
                    .iter()
                    .filter(|w| w.end > a.duration + WORD_END_TOLERANCE)
                    .collect();
                if let Some(first) = late.first() {
                    problems.push(Problem::warning(format!(
                        "{} word(s) end after the audio ({:.2} s), the first {:?} at {:.2} s",
                        late.len(),
                        a.duration,
                        first.text,
                        first.end
                    )));
                }
            }
            Some(WordsSummary {
                file: file.clone(),
                count: words.len(),
                duration: end,
            })
        }
    };
    TakeReport {
        name: files.name.clone(),
        usable: !problems.iter().any(Problem::is_error),
        motion,
        audio,
        words,
        problems,
    }
}

/// The canonical joints the skeleton has (as "Spine" or, under another name, "Spine (spine_01)")
/// and lacks, in canonical order.
fn canonical_coverage(motion: &Motion) -> (Vec<String>, Vec<String>) {
    let map = JointMap::resolve(&motion.skeleton);
    let found = map
        .found(&motion.skeleton)
        .into_iter()
        .map(|(canonical, joint)| {
            if canonical == joint {
                canonical.to_owned()
            } else {
                format!("{canonical} ({joint})")
            }
        })
        .collect();
    let missing = map.missing().into_iter().map(String::from).collect();
    (found, missing)
}

/// A progress bar over takes on stderr (hidden when stderr is not a terminal).
pub(crate) fn progress(len: usize, verb: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    let template = format!("{verb} {{bar:30}} {{pos}}/{{len}} takes {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style);
    }
    bar
}
