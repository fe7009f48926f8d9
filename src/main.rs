//! The `cellc` binary: parses arguments and dispatches to `cellc::cli`.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Optimal placement of depth and presence sensors around a robot work cell.
#[derive(Debug, Parser)]
#[command(name = "cellc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check scenario files and report every problem at once.
    Check(cellc::cli::check::Args),
    /// Format scenario files in the canonical layout.
    Fmt(cellc::cli::fmt::Args),
    /// Run the language server over stdio (for editors).
    Lsp(cellc::cli::lsp::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            // clap's own exit codes: 0 for --help/--version, 2 for usage errors.
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match cli.command {
        Command::Check(args) => cellc::cli::check::run(args),
        Command::Fmt(args) => cellc::cli::fmt::run(args),
        Command::Lsp(args) => cellc::cli::lsp::run(args),
    }
}
