//! Tests: random Hermitian PSD pencils `A = T^H P T`, `B = T^H Q T` at ~1e-12
//! absolute magnitudes, checked against independent references.

mod backends;
mod one_patch;
mod support;
