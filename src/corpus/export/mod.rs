//! `qpgesture corpus export`: the training-tensors file of docs/FORMATS.md ("Training
//! tensors"), which Python reads without parsing BVH.
//!
//! Decisions: export refuses a corpus that `corpus check` finds unusable (an incomplete take, an
//! unreadable file, a missing canonical joint, motion and audio more than 0.5 s apart), naming
//! the first unusable take, rather than silently leaving takes out. Motion and audio keep their
//! own lengths (`take_frames` and `take_audio` say each). A mirrored copy keeps its original's
//! name (`"mirrored": true`), words and clip boundaries, and points at its audio.

mod clips;
mod frames;
mod hash;
pub(crate) mod tensors;

pub use clips::{clip_ranges, split_times, CLIP_GAP};
pub use hash::corpus_sha256;

use super::check::progress;
use super::discover::TakeFiles;
use super::usable::{discover_usable, read_usable, UsableTake};
use super::words::Word;
use crate::motion::canonical::CANONICAL_JOINTS;
use crate::{Error, Result};
use frames::{standardize, TakeFrames, FPS, FRAME_DIM};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use tensors::Tensor;

/// The `format` metadata value.
pub const FORMAT: &str = "qpgesture-tensors/1";

#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// Add the left/right mirrored copy of every take (after all originals).
    pub mirror: bool,
}

impl Default for ExportOptions {
    fn default() -> Self {
        ExportOptions { mirror: true }
    }
}

/// What an export wrote.
#[derive(Debug, Clone, Serialize)]
pub struct ExportSummary {
    pub out: PathBuf,
    /// Original takes (mirrored copies not counted).
    pub takes: usize,
    pub mirrored: bool,
    pub frames: usize,
    pub clips: usize,
    pub audio_seconds: f64,
    pub corpus_sha256: String,
}

impl fmt::Display for ExportSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wrote {}: {} takes{}, {} frames ({:.1} min at {FPS} fps), {} clips, {:.1} s of audio, corpus sha256 {}",
            self.out.display(),
            self.takes,
            if self.mirrored { " + mirrored copies" } else { "" },
            self.frames,
            self.frames as f64 / FPS / 60.0,
            self.clips,
            self.audio_seconds,
            self.corpus_sha256
        )
    }
}

/// One take as exported (an original or a mirrored copy).
struct Exported {
    name: String,
    mirrored: bool,
    source_fps: f64,
    frames: TakeFrames,
    /// Index of the original take, whose audio range and words this take uses.
    original: usize,
}

/// An original take's audio range and words.
struct Source {
    audio: (usize, usize),
    words: Vec<Word>,
}

#[derive(Serialize)]
struct TakeMeta<'a> {
    name: &'a str,
    mirrored: bool,
    source_fps: f64,
    frames: usize,
    words: &'a [Word],
}

/// Exports the corpus in `dir` to the safetensors file `out`.
pub fn export(dir: &Path, out: &Path, options: &ExportOptions) -> Result<ExportSummary> {
    let takes = discover_usable(dir)?;

    let bar = progress(takes.len(), "exporting");
    let mut exported = Vec::new();
    let mut mirrored = Vec::new();
    let mut sources = Vec::new();
    let mut audio = Vec::new();
    for (index, files) in takes.iter().enumerate() {
        bar.set_message(files.name.clone());
        let Loaded {
            take,
            mirror,
            samples,
            words,
        } = load_take(dir, files, index, options)?;
        let start = audio.len();
        audio.extend_from_slice(&samples);
        sources.push(Source {
            audio: (start, audio.len()),
            words,
        });
        exported.push(take);
        mirrored.extend(mirror);
        bar.inc(1);
    }
    bar.finish_and_clear();
    exported.extend(mirrored);

    let corpus_sha256 = corpus_sha256(&takes)?;
    let (mean, std) = standardize(
        &mut exported
            .iter_mut()
            .map(|t| &mut t.frames)
            .collect::<Vec<_>>(),
    )?;

    let mut take_frames = vec![0i64];
    let mut clips = Vec::new();
    let mut take_audio = Vec::new();
    let mut metas = Vec::new();
    let mut offset = 0usize;
    for (index, take) in exported.iter().enumerate() {
        let n = take.frames.len();
        let source = &sources[take.original];
        for (a, b) in clip_ranges(&source.words, n, FPS) {
            clips.extend([index as i64, (offset + a) as i64, (offset + b) as i64]);
        }
        offset += n;
        take_frames.push(offset as i64);
        take_audio.extend([source.audio.0 as i64, source.audio.1 as i64]);
        metas.push(TakeMeta {
            name: &take.name,
            mirrored: take.mirrored,
            source_fps: take.source_fps,
            frames: n,
            words: &source.words,
        });
    }

    let metadata = HashMap::from([
        ("format".to_string(), FORMAT.to_string()),
        ("fps".to_string(), format!("{FPS}")),
        (
            "sample_rate".to_string(),
            super::audio::SAMPLE_RATE.to_string(),
        ),
        ("corpus_sha256".to_string(), corpus_sha256.clone()),
        ("joints".to_string(), to_json(&CANONICAL_JOINTS)?),
        ("takes".to_string(), to_json(&metas)?),
    ]);

    let n_takes = exported.len();
    let n_clips = clips.len() / 3;
    let audio_len = audio.len();
    let (frames, velocity) = frames::concat(exported.into_iter().map(|t| t.frames));
    let tensors = [
        ("frames", Tensor::f32(vec![offset, FRAME_DIM], frames)?),
        ("velocity", Tensor::f32(vec![offset, FRAME_DIM], velocity)?),
        ("mean", Tensor::f32(vec![FRAME_DIM], mean)?),
        ("std", Tensor::f32(vec![FRAME_DIM], std)?),
        ("take_frames", Tensor::i64(vec![n_takes + 1], take_frames)?),
        ("clips", Tensor::i64(vec![n_clips, 3], clips)?),
        ("audio", Tensor::f32(vec![audio_len], audio)?),
        ("take_audio", Tensor::i64(vec![n_takes, 2], take_audio)?),
    ];
    tensors::write(out, &tensors, metadata)?;
    Ok(ExportSummary {
        out: out.to_path_buf(),
        takes: sources.len(),
        mirrored: options.mirror,
        frames: offset,
        clips: n_clips,
        audio_seconds: audio_len as f64 / super::audio::SAMPLE_RATE as f64,
        corpus_sha256,
    })
}

/// One take read: its frames, its mirrored copy's, its 16 kHz audio and its words.
struct Loaded {
    take: Exported,
    mirror: Option<Exported>,
    samples: Vec<f32>,
    words: Vec<Word>,
}

/// Reads one take, refuses it when `check` would find it unusable, and computes its frames
/// (and its mirrored copy's).
fn load_take(
    dir: &Path,
    files: &TakeFiles,
    index: usize,
    options: &ExportOptions,
) -> Result<Loaded> {
    let UsableTake {
        motion,
        samples,
        words,
    } = read_usable(dir, files)?;
    let (original, mirrored) = frames::take_frames(&motion, options.mirror)?;
    let mirror = mirrored.map(|frames| Exported {
        name: files.name.clone(),
        mirrored: true,
        source_fps: motion.fps,
        frames,
        original: index,
    });
    let take = Exported {
        name: files.name.clone(),
        mirrored: false,
        source_fps: motion.fps,
        frames: original,
        original: index,
    };
    Ok(Loaded {
        take,
        mirror,
        samples,
        words,
    })
}

fn to_json<T: Serialize + ?Sized>(value: &T) -> Result<String> {
    serde_json::to_string(value).map_err(|e| Error::Internal(format!("metadata to JSON: {e}")))
}
