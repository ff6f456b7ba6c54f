//! One module per subcommand.

pub mod grid;
pub mod inspect;
pub mod render;
pub mod simulate;
pub mod diff;
