//! Shared by the integration tests on the real takes: where they are, or a skip notice.

use std::path::PathBuf;

/// `../shared/data`, or `None` (with a note on stderr) where it is absent.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        super::skip::skip(format_args!(
            "real data not found at {} (../shared/data)",
            dir.display()
        ));
        None
    }
}
