//! hair-io (in progress)
