//! The `hair` command-line tool (work in progress).

fn main() {}
