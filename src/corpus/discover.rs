//! Finding the takes of a corpus folder: `NAME.bvh` + `NAME.wav`, optionally with one transcript
//! `NAME.TextGrid`, `NAME.tsv` or `NAME.json` (extensions compared case-insensitively).
//!
//! Decisions: the folder is not searched recursively and hidden files are skipped. A BVH without
//! its WAV or a WAV without its BVH is an error (an incomplete take); a transcript without a take
//! is a warning. With several transcripts the TextGrid wins over the TSV over the JSON, with a
//! warning. A file `A.B.json` (or `.tsv`, `.TextGrid`) where `A` is a take is that take's sidecar
//! (such as the synthetic speaker's `NAME.rules.json`) and is ignored, and so is the corpus
//! manifest `corpus.json` that `synth-corpus` writes. Takes are sorted by name
//! (byte order), so every run sees them in the same order.

use super::problem::Problem;
use super::words::EXTENSIONS;
use crate::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The stem of a corpus-level manifest (`corpus.json`), which is no transcript.
const CORPUS_MANIFEST: &str = "corpus";

/// The files of one take.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TakeFiles {
    pub name: String,
    pub bvh: PathBuf,
    pub wav: PathBuf,
    pub words: Option<PathBuf>,
}

impl TakeFiles {
    /// The take's files in hashing order: BVH, WAV, then the transcript if any.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        [
            Some(self.bvh.as_path()),
            Some(self.wav.as_path()),
            self.words.as_deref(),
        ]
        .into_iter()
        .flatten()
    }
}

#[derive(Debug, Clone, Default)]
pub struct Discovery {
    pub takes: Vec<TakeFiles>,
    /// Corpus-level problems: incomplete takes, stray transcripts, ignored duplicates.
    pub problems: Vec<Problem>,
}

#[derive(Default)]
struct Group {
    bvh: Vec<PathBuf>,
    wav: Vec<PathBuf>,
    /// Indexed like [`EXTENSIONS`].
    words: [Vec<PathBuf>; 3],
}

pub fn discover(dir: &Path) -> Result<Discovery> {
    if !dir.is_dir() {
        return Err(Error::NotFound(format!(
            "{}: no such corpus directory",
            dir.display()
        )));
    }
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        let (Some(stem), Some(ext)) = (
            path.file_stem().and_then(|s| s.to_str()),
            path.extension().and_then(|s| s.to_str()),
        ) else {
            continue;
        };
        if stem.starts_with('.') || !path.is_file() {
            continue;
        }
        let ext = ext.to_ascii_lowercase();
        let group = groups.entry(stem.to_owned()).or_default();
        match ext.as_str() {
            "bvh" => group.bvh.push(path),
            "wav" => group.wav.push(path),
            _ => {
                if let Some(i) = EXTENSIONS.iter().position(|e| e.eq_ignore_ascii_case(&ext)) {
                    group.words[i].push(path);
                }
            }
        }
    }
    groups.retain(|_, g| {
        !g.bvh.is_empty() || !g.wav.is_empty() || g.words.iter().any(|w| !w.is_empty())
    });
    for g in groups.values_mut() {
        g.bvh.sort();
        g.wav.sort();
        g.words.iter_mut().for_each(|w| w.sort());
    }

    let take_names: BTreeSet<&str> = groups
        .iter()
        .filter(|(_, g)| !g.bvh.is_empty() || !g.wav.is_empty())
        .map(|(name, _)| name.as_str())
        .collect();
    let mut out = Discovery::default();
    for (name, group) in &groups {
        let file = |p: &PathBuf| {
            p.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let transcripts: Vec<&PathBuf> = group.words.iter().flatten().collect();
        match (group.bvh.first(), group.wav.first()) {
            (Some(bvh), Some(wav)) => {
                for (kind, list) in [("BVH", &group.bvh), ("WAV", &group.wav)] {
                    for extra in &list[1..] {
                        out.problems.push(Problem::warning(format!(
                            "take {name}: {} ignored, another {kind} file ({}) is used",
                            file(extra),
                            file(&list[0])
                        )));
                    }
                }
                let words = transcripts.first().map(|p| (*p).clone());
                for extra in transcripts.iter().skip(1) {
                    out.problems.push(Problem::warning(format!(
                        "take {name}: transcript {} ignored, {} is used",
                        file(extra),
                        words.as_ref().map(file).unwrap_or_default()
                    )));
                }
                out.takes.push(TakeFiles {
                    name: name.clone(),
                    bvh: bvh.clone(),
                    wav: wav.clone(),
                    words,
                });
            }
            (Some(bvh), None) => out.problems.push(Problem::error(format!(
                "{} has no {name}.wav: incomplete take",
                file(bvh)
            ))),
            (None, Some(wav)) => out.problems.push(Problem::error(format!(
                "{} has no {name}.bvh: incomplete take",
                file(wav)
            ))),
            (None, None) => {
                let sidecar = take_names.iter().any(|t| {
                    name.strip_prefix(t)
                        .is_some_and(|rest| rest.starts_with('.'))
                });
                if !sidecar && name != CORPUS_MANIFEST {
                    for t in transcripts {
                        out.problems.push(Problem::warning(format!(
                            "{} belongs to no take (no {name}.bvh and {name}.wav)",
                            file(t)
                        )));
                    }
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(dir: &Path, names: &[&str]) {
        for n in names {
            std::fs::write(dir.join(n), b"x").unwrap();
        }
    }

    #[test]
    fn finds_takes_orphans_and_sidecars() {
        let dir = tempfile::tempdir().unwrap();
        touch(
            dir.path(),
            &[
                "b.bvh",
                "b.wav",
                "b.json",
                "b.TextGrid",
                "b.rules.json",
                "a.BVH",
                "a.wav",
                "a.tsv",
                "c.bvh",
                "d.wav",
                "e.json",
                ".hidden.bvh",
                "notes.txt",
            ],
        );
        std::fs::create_dir(dir.path().join("sub.bvh")).unwrap();
        let d = discover(dir.path()).unwrap();
        let names: Vec<_> = d.takes.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        assert_eq!(
            d.takes[0].words.as_deref(),
            Some(dir.path().join("a.tsv").as_path())
        );
        assert_eq!(
            d.takes[1].words.as_deref(),
            Some(dir.path().join("b.TextGrid").as_path())
        );
        let errors: Vec<_> = d
            .problems
            .iter()
            .filter(|p| p.is_error())
            .map(|p| p.message.as_str())
            .collect();
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert!(errors[0].starts_with("c.bvh has no c.wav"), "{errors:?}");
        assert!(errors[1].starts_with("d.wav has no d.bvh"), "{errors:?}");
        let warnings: Vec<_> = d
            .problems
            .iter()
            .filter(|p| !p.is_error())
            .map(|p| p.message.as_str())
            .collect();
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(warnings.iter().any(|w| w.contains("b.json ignored")));
        assert!(warnings
            .iter()
            .any(|w| w.starts_with("e.json belongs to no take")));
        assert_eq!(d.takes[1].files().count(), 3);
    }

    #[test]
    fn missing_directory_is_not_found() {
        let err = discover(Path::new("/no/such/corpus")).unwrap_err();
        assert_eq!(err.kind(), crate::ErrorKind::NotFound);
    }
}
