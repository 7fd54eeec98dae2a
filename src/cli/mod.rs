//! Command definitions (clap) and their implementations.

mod args;
mod commands;
#[cfg(feature = "control")]
mod control;

pub use args::run;
