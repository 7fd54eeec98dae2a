//! Command definitions (clap) and their implementations.

mod args;
mod commands;
mod material;

pub use args::run;
