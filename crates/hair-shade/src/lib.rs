//! hair-shade (in progress)
