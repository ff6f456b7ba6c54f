//! MCAP frame logs (in progress).
