//! The `cellc lsp` command: runs the language server on stdin/stdout for an editor.

use std::process::ExitCode;

/// Run the `.cell` language server over stdio (started by the editor).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Accepted for clients that pass it (VS Code's language client does);
    /// stdio is the only transport.
    #[arg(long)]
    pub stdio: bool,
}

pub fn run(_args: Args) -> ExitCode {
    let (connection, io_threads) = lsp_server::Connection::stdio();
    let outcome = crate::lsp::serve(&connection);
    drop(connection);
    let joined = io_threads.join();
    match (outcome, joined) {
        (Ok(()), Ok(())) => ExitCode::SUCCESS,
        (Err(e), _) => {
            eprintln!("cellc lsp: {e}");
            ExitCode::from(1)
        }
        (_, Err(e)) => {
            eprintln!("cellc lsp: {e}");
            ExitCode::from(1)
        }
    }
}
