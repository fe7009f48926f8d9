//! Stage 2: spanned AST -> validated scenario IR (`crate::ir`), with every semantic diagnostic.

use crate::diag::{Diagnostic, Sources};
use crate::ir::Scenario;
use std::path::Path;

/// The outcome of checking one scenario file: the IR when there is no
/// error, every diagnostic (errors and warnings), and the source texts the
/// spans refer to.
#[derive(Debug, Clone)]
pub struct Checked {
    pub scenario: Option<Scenario>,
    pub diagnostics: Vec<Diagnostic>,
    pub sources: Sources,
}

/// Reads, parses and checks a scenario file (and the files it `use`s).
pub fn check_file(path: &Path) -> Checked {
    let _ = path;
    // Placeholder until the front end lands (issue 2).
    Checked {
        scenario: None,
        diagnostics: Vec::new(),
        sources: Sources::default(),
    }
}
