//! The `acld` command-line program: a thin layer over the library crates.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    // An interrupted run leaves no hidden temporary file behind.
    acld::output::remove_temporaries_on_signal();
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}
