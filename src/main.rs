//! The `cellc` binary: parses arguments and dispatches to `cellc::cli`.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Optimal placement of depth and presence sensors around a robot work cell.
#[derive(Debug, Parser)]
#[command(name = "cellc", version, about, long_about = None)]
struct Cli {
    /// A folder where a URDF's `package://NAME/...` paths are looked for
    /// (`DIR/NAME/...`, or `DIR/...` when DIR is the package NAME); may be
    /// repeated. Searched before the robot's `packages` statement,
    /// ROS_PACKAGE_PATH and the folders above the URDF file.
    #[arg(long = "package-path", value_name = "DIR", global = true)]
    package_path: Vec<std::path::PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check scenario files and report every problem at once.
    Check(cellc::cli::check::Args),
    /// Lower a scenario at one value of s and write the compiled model.
    Lower(cellc::cli::lower::Args),
    /// Evaluate the cost J(s) of a placement (or of a stream of placements).
    Eval(cellc::cli::eval::Args),
    /// Check robot configurations against a snapshot of what the sensors see.
    Collide(Box<cellc::cli::collide::Args>),
    /// Find the placement s* that minimises J(s) subject to the constraints.
    Solve(cellc::cli::solve::Args),
    /// Sweep J(s) over one or two parameters; CSV and plots.
    Sweep(cellc::cli::sweep::Args),
    /// Format scenario files in the canonical layout.
    Fmt(cellc::cli::fmt::Args),
    /// Run the language server over stdio (for editors).
    Lsp(cellc::cli::lsp::Args),
    /// List the sensor presets, with where their figures were published.
    Presets(cellc::cli::presets::Args),
    /// Report what a placement means: mounting sheet, quality, tolerances.
    Report(cellc::cli::report::Args),
}

fn main() -> ExitCode {
    cellc::keep_freed_memory();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            // clap's own exit codes: 0 for --help/--version, 2 for usage errors.
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    cellc::check::set_package_path(cli.package_path);
    match cli.command {
        Command::Check(args) => cellc::cli::check::run(args),
        Command::Lower(args) => cellc::cli::lower::run(args),
        Command::Eval(args) => cellc::cli::eval::run(args),
        Command::Collide(args) => cellc::cli::collide::run(*args),
        Command::Solve(args) => cellc::cli::solve::run(args),
        Command::Sweep(args) => cellc::cli::sweep::run(args),
        Command::Fmt(args) => cellc::cli::fmt::run(args),
        Command::Lsp(args) => cellc::cli::lsp::run(args),
        Command::Presets(args) => cellc::cli::presets::run(args),
        Command::Report(args) => cellc::cli::report::run(args),
    }
}
