//! hair facade
