//! Command definitions (clap) and their implementations.

mod args;
mod commands;
mod sensitivity;

pub use args::run;
