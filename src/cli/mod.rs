//! The commands of the `cellc` binary. Each submodule owns one subcommand:
//! its clap `Args` and its `run`, which does the I/O and rendering around the
//! library stages. `main.rs` only dispatches.

pub mod check;
pub mod collide;
pub mod common;
pub mod eval;
pub mod external;
pub mod fmt;
pub mod lower;
pub mod lsp;
pub mod presets;
pub mod report;
pub mod solve;
pub mod sweep;
