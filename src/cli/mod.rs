//! Command-line front ends of the `rioc` binary, one module per subcommand.

pub mod args;
pub mod doc;
