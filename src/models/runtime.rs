//! The ONNX Runtime shared library: where it is, loading it once, and building sessions.
//!
//! `ort` is built with `load-dynamic`: nothing of ONNX Runtime is linked, the library is
//! `dlopen`ed at the first use. [`find_library`] looks, in this order, at
//! 1. `QPGESTURE_ORT_LIB` (a file, or a directory holding the library),
//! 2. `ORT_DYLIB_PATH` (the same; `ort`'s own variable),
//! 3. beside the executable and at `<exe dir>/../../.runtime/onnxruntime/` (a binary under
//!    `target/<profile>/` of this repository),
//! 4. `<this crate's source dir>/.runtime/onnxruntime/` (fixed at compile time, so that tests and
//!    `cargo run` find what `scripts/fetch_onnxruntime.sh` put there).
//!
//! An environment variable that is set is taken at its word: when it names nothing usable the
//! search stops there rather than silently using another copy.

use crate::{Error, Result};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The ONNX Runtime version the project pins (`scripts/fetch_onnxruntime.sh`).
pub const ORT_VERSION: &str = "1.31.1";

/// File names of the library, most specific first.
#[cfg(target_os = "linux")]
const LIBRARY_NAMES: &[&str] = &["libonnxruntime.so.1.31.1", "libonnxruntime.so"];
#[cfg(target_os = "macos")]
const LIBRARY_NAMES: &[&str] = &["libonnxruntime.1.31.1.dylib", "libonnxruntime.dylib"];
#[cfg(target_os = "windows")]
const LIBRARY_NAMES: &[&str] = &["onnxruntime.dll"];
#[cfg(not(any(target_os = "linux", target_os = "macos", target_os = "windows")))]
const LIBRARY_NAMES: &[&str] = &["libonnxruntime.so"];

/// Where [`find_library`] looks; [`Lookup::from_env`] fills it from the process.
#[derive(Debug, Clone, Default)]
pub struct Lookup {
    /// `QPGESTURE_ORT_LIB`, when set and non-empty.
    pub qpgesture_ort_lib: Option<OsString>,
    /// `ORT_DYLIB_PATH`, when set and non-empty.
    pub ort_dylib_path: Option<OsString>,
    /// The running executable.
    pub exe: Option<PathBuf>,
    /// The crate's source directory (`CARGO_MANIFEST_DIR` at compile time).
    pub manifest_dir: Option<PathBuf>,
}

impl Lookup {
    pub fn from_env() -> Self {
        let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty());
        Lookup {
            qpgesture_ort_lib: var("QPGESTURE_ORT_LIB"),
            ort_dylib_path: var("ORT_DYLIB_PATH"),
            exe: std::env::current_exe().ok(),
            manifest_dir: Some(PathBuf::from(env!("CARGO_MANIFEST_DIR"))),
        }
    }

    /// The directories searched after the environment variables, in order.
    fn dirs(&self) -> Vec<PathBuf> {
        let mut dirs = Vec::new();
        if let Some(exe_dir) = self.exe.as_deref().and_then(Path::parent) {
            dirs.push(exe_dir.to_path_buf());
            dirs.push(exe_dir.join("../../.runtime/onnxruntime"));
        }
        if let Some(root) = &self.manifest_dir {
            dirs.push(root.join(".runtime/onnxruntime"));
        }
        dirs
    }
}

/// The library file to load, or [`Error::Unavailable`] naming every place looked at and what to
/// run. Pure: reads only the file system, loads nothing.
pub fn find_library(lookup: &Lookup) -> Result<PathBuf> {
    for (var, value) in [
        ("QPGESTURE_ORT_LIB", &lookup.qpgesture_ort_lib),
        ("ORT_DYLIB_PATH", &lookup.ort_dylib_path),
    ] {
        if let Some(value) = value {
            let path = PathBuf::from(value);
            if path.is_file() {
                return Ok(path);
            }
            let candidates = in_dir(&path);
            if let Some(found) = candidates.iter().find(|p| p.is_file()) {
                return Ok(found.clone());
            }
            let mut looked = vec![format!("{var}={}", path.display())];
            looked.extend(candidates.iter().map(|p| p.display().to_string()));
            return Err(not_found(&looked));
        }
    }
    let candidates: Vec<PathBuf> = lookup.dirs().iter().flat_map(|d| in_dir(d)).collect();
    match candidates.iter().find(|p| p.is_file()) {
        Some(found) => Ok(normalize(found)),
        None => Err(not_found(
            &candidates
                .iter()
                .map(|p| normalize(p).display().to_string())
                .collect::<Vec<_>>(),
        )),
    }
}

fn in_dir(dir: &Path) -> Vec<PathBuf> {
    LIBRARY_NAMES.iter().map(|name| dir.join(name)).collect()
}

/// `a/b/../../c` → `c` without touching the file system (the paths here need no symlink care).
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for part in path.components() {
        match part {
            std::path::Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

fn not_found(looked: &[String]) -> Error {
    Error::Unavailable(format!(
        "ONNX Runtime 1.31 shared library not found (looked in {}); run `scripts/setup.sh` (or \
         `scripts/fetch_onnxruntime.sh`), or set QPGESTURE_ORT_LIB",
        looked.join(", ")
    ))
}

static ENVIRONMENT: OnceLock<std::result::Result<ort::environment::Environment, String>> =
    OnceLock::new();

/// The process-wide ONNX Runtime environment, loading the library on the first call. A failure
/// is remembered: every later call returns the same [`Error::Unavailable`].
pub fn environment() -> Result<&'static ort::environment::Environment> {
    ENVIRONMENT
        .get_or_init(|| {
            let path = find_library(&Lookup::from_env()).map_err(|e| e.to_string())?;
            let builder = ort::init_from(&path).map_err(|e| {
                format!(
                    "could not load ONNX Runtime from {}: {e}; run `scripts/fetch_onnxruntime.sh \
                     --force`, or set QPGESTURE_ORT_LIB to an ONNX Runtime {ORT_VERSION} library",
                    path.display()
                )
            })?;
            tracing::debug!("ONNX Runtime loaded from {}", path.display());
            let env = builder
                .with_name("qpgesture")
                .build()
                .map_err(|e| format!("ONNX Runtime environment: {e}"))?;
            // ONNX Runtime's own INFO lines (every graph transformer) would flood the log;
            // `ORT_LOG` (fatal, error, warning, info, verbose) still chooses when set.
            if std::env::var_os("ORT_LOG").is_none() {
                env.set_log_level(ort::logging::LogLevel::Warning);
            }
            Ok(env)
        })
        .as_ref()
        .map_err(|message| Error::Unavailable(message.clone()))
}

/// How much graph optimisation ONNX Runtime does when it builds a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GraphOptimization {
    Disable,
    Basic,
    Extended,
    /// Everything, layout optimisations included (ONNX Runtime's default).
    #[default]
    All,
}

/// Options for every session built from a card.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SessionConfig {
    /// Threads inside one operator. Default 1: the server batches requests and runs several
    /// sessions side by side, and one thread also makes results bit-for-bit reproducible.
    pub intra_threads: usize,
    pub optimization: GraphOptimization,
    /// Identical sessions per model, so that this many callers run it at once (the server: one
    /// per compute worker).
    pub replicas: usize,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            intra_threads: 1,
            optimization: GraphOptimization::All,
            replicas: 1,
        }
    }
}

/// A CPU session for `onnx`, with `config`. `what` names the model in errors.
pub fn build_session(
    what: &str,
    onnx: &Path,
    config: &SessionConfig,
) -> Result<ort::session::Session> {
    use ort::session::builder::GraphOptimizationLevel as Level;
    let env = environment()?;
    let level = match config.optimization {
        GraphOptimization::Disable => Level::Disable,
        GraphOptimization::Basic => Level::Level1,
        GraphOptimization::Extended => Level::Level2,
        GraphOptimization::All => Level::All,
    };
    let fail = |e: String| Error::mismatch(what, format!("ONNX Runtime: {e}"));
    ort::session::Session::builder(env)
        .map_err(|e| fail(e.to_string()))?
        .with_intra_threads(config.intra_threads.max(1))
        .map_err(|e| fail(e.to_string()))?
        .with_inter_threads(1)
        .map_err(|e| fail(e.to_string()))?
        .with_optimization_level(level)
        .map_err(|e| fail(e.to_string()))?
        .commit_from_file(onnx)
        .map_err(|e| fail(format!("cannot load {}: {e}", onnx.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_drops_parent_components() {
        assert_eq!(
            normalize(Path::new("/r/target/debug/../../.runtime/x")),
            PathBuf::from("/r/.runtime/x")
        );
    }
}
