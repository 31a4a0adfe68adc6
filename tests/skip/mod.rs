//! How a test that cannot run says so. A test that needs what `scripts/setup.sh` makes or the
//! licensed takes in `../shared/data` carries `#[ignore = "needs …"]`, so that a plain
//! `cargo test` lists it as ignored; `scripts/test.sh` runs it with `--include-ignored`. Where
//! what it needs is missing even so, the test calls [`skip`] and returns: a line on stderr and,
//! where `QPGESTURE_SKIP_LOG` names a file (`scripts/test.sh` sets it), a line appended there,
//! which the script counts and prints at its end. A skipped test is never a silent pass.
#![allow(dead_code)]

use std::io::Write;

/// Records that the running test is skipped because `reason`.
pub fn skip(reason: impl std::fmt::Display) {
    let test = std::thread::current()
        .name()
        .unwrap_or("(unnamed test)")
        .to_string();
    let line = format!("{}::{test}: {reason}", env!("CARGO_CRATE_NAME"));
    eprintln!("SKIPPED {line}");
    let Some(path) = std::env::var_os("QPGESTURE_SKIP_LOG") else {
        return;
    };
    let written = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut f| f.write_all(format!("{line}\n").as_bytes()));
    if let Err(e) = written {
        panic!(
            "could not record the skip in {}: {e}",
            path.to_string_lossy()
        );
    }
}
