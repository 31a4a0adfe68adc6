//! Where the default database lives: a file the binary finds by path, not bytes inside it.

use std::path::PathBuf;

/// The file name of the default database in the default models directory.
pub const DEFAULT_FILE: &str = "synthetic.qpgdb";

/// The default database: `QPGESTURE_DB` when set, else `models/default/synthetic.qpgdb` of this
/// source tree, which `scripts/setup.sh` builds from the synthetic speaker with the default
/// models.
pub fn default_path() -> PathBuf {
    match std::env::var_os("QPGESTURE_DB").filter(|v| !v.is_empty()) {
        Some(path) => PathBuf::from(path),
        None => {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/models/default")).join(DEFAULT_FILE)
        }
    }
}

/// What makes the default database, for "missing" messages.
pub const PRODUCER: &str = "`bash scripts/setup.sh` (the synthetic speaker through `build-db`)";
