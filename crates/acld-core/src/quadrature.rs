//! Gauss-Legendre quadrature (helper writes this).
