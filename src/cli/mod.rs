//! Command definitions (clap) and their implementations.

mod args;
mod commands;
mod material;
mod sensitivity;

pub use args::run;
