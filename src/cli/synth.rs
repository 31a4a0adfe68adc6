//! `qpgesture synth`: placeholder wiring, replaced by the owner of this command.

use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct SynthArgs {}

pub fn run(_args: SynthArgs) -> crate::Result<ExitCode> {
    Err(crate::Error::Internal("not built yet".into()))
}
