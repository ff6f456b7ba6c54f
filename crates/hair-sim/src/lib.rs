//! hair-sim (in progress)
