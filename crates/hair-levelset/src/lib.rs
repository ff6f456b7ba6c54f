//! hair-levelset (in progress)
