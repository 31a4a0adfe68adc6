//! `qpgesture corpus`: placeholder wiring, replaced by the owner of this command.

use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CorpusArgs {}

pub fn run(_args: CorpusArgs) -> crate::Result<ExitCode> {
    Err(crate::Error::Internal("not built yet".into()))
}
