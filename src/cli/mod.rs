//! Command definitions (clap) and their implementations.

mod args;
mod commands;
#[cfg(feature = "control")]
mod control;
mod material;

pub use args::run;
