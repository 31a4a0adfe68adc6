//! `qpgesture models`: placeholder wiring, replaced by the owner of this command.

use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ModelsArgs {}

pub fn run(_args: ModelsArgs) -> crate::Result<ExitCode> {
    Err(crate::Error::Internal("not built yet".into()))
}
