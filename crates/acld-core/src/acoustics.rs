//! Sound power (helper writes this).
