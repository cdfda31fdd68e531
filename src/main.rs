//! The `pushdrag` binary: parses the command line and dispatches to [`pushdrag::cli`].

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = pushdrag::cli::Cli::parse();
    match pushdrag::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::from(2)
        }
    }
}
