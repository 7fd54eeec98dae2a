//! # acld-report
//!
//! The figures (SVG, drawn with plotters' SVG backend: pure Rust), the numbers of
//! `summary.json` and the markdown of `report.md` that `acld reproduce` and
//! `acld study` write, made from plain data ([`data::Sample`] per frequency of a
//! sweep). The paper's statements are data too ([`paper`]). This crate computes no
//! physics and runs no sweep: the facade (`acld`) does, and converts its rows.

#![warn(missing_docs)]

pub mod compare;
pub mod data;
pub mod markdown;
pub mod paper;
pub mod plots;
pub mod summary;

pub use data::{Bare, FrfSample, Measures, Sample, Voltage};
pub use plotters;
