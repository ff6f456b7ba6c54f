//! One module per subcommand.

pub mod grid;
pub mod inspect;
pub mod simulate;
