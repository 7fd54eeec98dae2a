//! Command definitions (clap) and their implementations.

mod args;
mod commands;
#[cfg(feature = "design")]
mod optimize;
mod material;

pub use args::run;
