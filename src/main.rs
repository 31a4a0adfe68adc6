use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = qpgesture::cli::Cli::parse();
    qpgesture::cli::init_tracing(cli.verbose);
    match qpgesture::cli::run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            qpgesture::cli::exit_code(&err)
        }
    }
}
