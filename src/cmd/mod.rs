//! One module per subcommand.

pub mod bench;
pub mod demo;
pub mod diff;
pub mod grid;
pub mod inspect;
pub mod render;
pub mod replay;
pub mod replay_usd;
pub mod simulate;
