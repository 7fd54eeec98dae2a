//! Command definitions (clap) and their implementations.

mod args;
mod commands;
<<<<<<< HEAD
#[cfg(feature = "design")]
mod optimize;
=======
mod material;
>>>>>>> main

pub use args::run;
