//! hair-grid (in progress)
