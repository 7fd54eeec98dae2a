//! Mode shapes (helper writes this).
