//! Command definitions (clap) and their implementations.

mod args;
mod commands;

pub use args::run;
