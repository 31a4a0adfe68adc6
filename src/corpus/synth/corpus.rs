//! A whole corpus: the take plan, parallel generation across takes, and `corpus.json`.

use super::espeak::Espeak;
use super::speech::{Speaker, WordCache};
use super::style::Style;
use super::take::{self, TakeSpec, TakeSummary, SUFFIXES};
use crate::{Error, Result};
use indicatif::ProgressBar;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

pub const CORPUS_FORMAT: &str = "qpgesture-synth/1";
pub const MANIFEST: &str = "corpus.json";
/// Default take length, seconds.
pub const DEFAULT_TAKE_SECONDS: f64 = 60.0;
/// The shortest take that holds the lead-in, one sentence and the tail.
pub const MIN_TAKE_SECONDS: f64 = 8.0;

/// What to generate.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    pub out: PathBuf,
    pub minutes: f64,
    pub seed: u64,
    /// Number of takes (their length is then `minutes · 60 / takes`).
    pub takes: Option<usize>,
    /// Take length in seconds (the count is then `round(minutes · 60 / take_seconds)`).
    pub take_seconds: Option<f64>,
    /// Worker threads (0: one per available core).
    pub jobs: usize,
}

/// `corpus.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    pub format: &'static str,
    pub generator: String,
    pub espeak: String,
    pub seed: u64,
    pub minutes: f64,
    pub take_seconds: f64,
    pub duration_seconds: f64,
    pub style: Style,
    pub takes: Vec<TakeSummary>,
    /// SHA-256 over the bytes of every take file, takes in name order, each take's files in the
    /// order `.bvh`, `.wav`, `.json`, `.rules.json`.
    pub sha256: String,
}

/// The takes for the options: equal lengths that add up to `minutes`.
pub fn plan_takes(o: &SynthOptions) -> Result<Vec<TakeSpec>> {
    if !(o.minutes.is_finite() && o.minutes > 0.0 && o.minutes <= 6000.0) {
        return Err(Error::invalid(format!(
            "--minutes must be in (0, 6000], got {}",
            o.minutes
        )));
    }
    let total = o.minutes * 60.0;
    let count = match (o.takes, o.take_seconds) {
        (Some(_), Some(_)) => {
            return Err(Error::invalid("give --takes or --take-seconds, not both"));
        }
        (Some(0), None) => return Err(Error::invalid("--takes must be at least 1")),
        (Some(n), None) => n,
        (None, s) => {
            let s = s.unwrap_or(DEFAULT_TAKE_SECONDS);
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::invalid(format!(
                    "--take-seconds must be positive, got {s}"
                )));
            }
            ((total / s).round() as usize).max(1)
        }
    };
    let seconds = total / count as f64;
    if seconds < MIN_TAKE_SECONDS {
        return Err(Error::invalid(format!(
            "takes of {seconds:.2} s are too short: at least {MIN_TAKE_SECONDS} s each"
        )));
    }
    Ok((0..count)
        .map(|index| TakeSpec {
            index,
            name: take::take_name(o.seed, index),
            seconds,
        })
        .collect())
}

/// Generates the corpus into `o.out`, ticking `progress` once per take.
pub fn generate(o: &SynthOptions, progress: &ProgressBar) -> Result<Manifest> {
    let specs = plan_takes(o)?;
    let espeak = Espeak::locate()?;
    prepare_dir(&o.out)?;
    let style = Style::draw(&mut take::rng(o.seed, 0));
    let cache = WordCache::default();
    let speaker = Speaker {
        espeak: &espeak,
        style: &style,
        cache: &cache,
    };
    let jobs = match o.jobs {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
    .min(specs.len())
    .max(1);
    progress.set_length(specs.len() as u64);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<TakeSummary>>>> =
        Mutex::new((0..specs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= specs.len() || failed.load(Ordering::SeqCst) {
                    break;
                }
                let r = take::generate(&specs[i], o.seed, &style, &speaker, &o.out);
                if r.is_err() {
                    failed.store(true, Ordering::SeqCst);
                }
                if let Ok(mut all) = results.lock() {
                    all[i] = Some(r);
                }
                progress.inc(1);
            });
        }
    });
    let results = results
        .into_inner()
        .map_err(|_| Error::Internal("a take worker panicked".into()))?;
    let mut takes = Vec::with_capacity(specs.len());
    for r in results {
        match r {
            Some(Ok(t)) => takes.push(t),
            Some(Err(e)) => return Err(e),
            None if failed.load(Ordering::SeqCst) => continue,
            None => return Err(Error::Internal("a take was not generated".into())),
        }
    }
    let manifest = Manifest {
        format: CORPUS_FORMAT,
        generator: format!("qpgesture {}", env!("CARGO_PKG_VERSION")),
        espeak: espeak.version.clone(),
        seed: o.seed,
        minutes: o.minutes,
        take_seconds: specs
            .first()
            .map_or(0.0, |s| (s.seconds * 1e6).round() / 1e6),
        duration_seconds: (takes.iter().map(|t| t.duration).sum::<f64>() * 1e6).round() / 1e6,
        style: style.clone(),
        sha256: corpus_hash(&o.out, &takes)?,
        takes,
    };
    let path = o.out.join(MANIFEST);
    let mut text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Error::Internal(format!("{}: {e}", path.display())))?;
    text.push('\n');
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Ok(manifest)
}

fn corpus_hash(dir: &Path, takes: &[TakeSummary]) -> Result<String> {
    let mut names: Vec<&str> = takes.iter().map(|t| t.name.as_str()).collect();
    names.sort_unstable();
    let mut h = Sha256::new();
    for n in names {
        for s in SUFFIXES {
            h.update(take::read(&dir.join(format!("{n}{s}")))?);
        }
    }
    Ok(hex::encode(h.finalize()))
}

/// Creates the directory. An existing one may hold only files of an earlier synthetic corpus
/// (`corpus.json` and `synth_s*` take files, even from an interrupted run); they are removed
/// first, so that no stale take survives a smaller run. Anything else is refused.
fn prepare_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .map(|e| e.map(|e| e.path()).map_err(|err| Error::io(dir, err)))
        .collect::<Result<_>>()?;
    let ours = |p: &Path| {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        p.is_file()
            && (name == MANIFEST
                || (name.starts_with("synth_s") && SUFFIXES.iter().any(|s| name.ends_with(s))))
    };
    if let Some(foreign) = entries.iter().find(|p| !ours(p)) {
        return Err(Error::invalid(format!(
            "{} holds {}, which is not part of a synthetic corpus; give an empty or new directory",
            dir.display(),
            foreign.display()
        )));
    }
    for p in entries {
        std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(minutes: f64, takes: Option<usize>, secs: Option<f64>) -> SynthOptions {
        SynthOptions {
            out: PathBuf::from("x"),
            minutes,
            seed: 1,
            takes,
            take_seconds: secs,
            jobs: 1,
        }
    }

    #[test]
    fn take_plans_add_up_to_the_minutes() {
        let p = plan_takes(&opts(20.0, None, None)).expect("plan");
        assert_eq!(p.len(), 20);
        assert!(p.iter().all(|t| (t.seconds - 60.0).abs() < 1e-9));
        let p = plan_takes(&opts(0.5, Some(2), None)).expect("plan");
        assert_eq!(p.len(), 2);
        assert!((p[0].seconds - 15.0).abs() < 1e-9);
        let p = plan_takes(&opts(1.0, None, Some(25.0))).expect("plan");
        assert_eq!(p.len(), 2);
        assert!((p.iter().map(|t| t.seconds).sum::<f64>() - 60.0).abs() < 1e-9);
        assert_eq!(p[1].name, "synth_s1_001");
    }

    #[test]
    fn bad_options_are_invalid_input() {
        for o in [
            opts(0.0, None, None),
            opts(f64::NAN, None, None),
            opts(1.0, Some(0), None),
            opts(1.0, Some(2), Some(30.0)),
            opts(0.1, Some(3), None),
        ] {
            let e = plan_takes(&o).expect_err("invalid");
            assert_eq!(e.kind(), crate::ErrorKind::InvalidInput);
        }
    }
}
