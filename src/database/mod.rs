//! The motion database: one versioned, checksummed, little-endian file, memory-
//! mapped when loaded, that hands the matcher its borrowed structure-of-arrays view
//! ([`MatchParts`](crate::matching::matcher::MatchParts)).
//!
//! - [`format`]: the byte layout, the checksum and the in-place casts.
//! - [`header`]: the JSON header (skeleton, fps, settings, model hashes, takes, counts).
//! - [`write`]: [`Contents`] (the owned arrays) and [`write()`].
//! - [`load`]: [`Database`], the opened file.
//! - [`build`]: the pipeline from a corpus folder and a model set to [`Contents`].

pub mod build;
pub mod default;
pub mod format;
pub mod header;
pub mod info;
pub mod load;
pub mod write;

pub use build::{build, BuildOptions, BuildSummary};
pub use default::default_path;
pub use header::{
    ClipEntry, Counts, Header, ModelHash, Settings, TakeEntry, WindowAnchor,
    DEFAULT_SAMPLES_PER_CODE, DEFAULT_TEXT_RADIUS_CODES, DEFAULT_WINDOW_SAMPLES,
    MAX_TEXT_RADIUS_CODES,
};
pub use load::Database;
pub use write::{write, Contents};
