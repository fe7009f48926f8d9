//! Arguments shared by every command that lowers a scenario.

use std::path::PathBuf;

/// The scenario file, the parameter values and the coarse-run overrides.
#[derive(Debug, Clone, clap::Args)]
pub struct ScenarioArgs {
    /// The `.cell` scenario file.
    pub file: PathBuf,
    /// A parameter value, `NAME=VALUE` with the parameter's unit (`s_d=0.5`,
    /// `x1=-40cm`); parameters not given take their start values.
    #[arg(long = "at", value_name = "NAME=VALUE")]
    pub at: Vec<String>,
    /// Override the cell side for a quick coarse run (`6cm`).
    #[arg(long, value_name = "LENGTH")]
    pub cell_size: Option<String>,
    /// Override every sensor's image size (`160x120`).
    #[arg(long, value_name = "WxH")]
    pub image_size: Option<String>,
    /// Override the model of J: `consistent` (the default of every
    /// scenario), or the paper's model read literally, `paper` (with the
    /// file's aggregation), `paper-union` or `paper-mean` (docs/model.md).
    #[arg(long, value_name = "MODEL")]
    pub model: Option<String>,
}

/// Parses `--model`: the model and, for the paper's, its aggregation
/// (`None`: the file's own).
pub fn parse_model(text: &str) -> Result<(crate::ir::Model, Option<crate::ir::Aggregate>), String> {
    use crate::ir::{Aggregate, Model};
    match text.trim() {
        "consistent" => Ok((Model::Consistent, None)),
        "paper" => Ok((Model::Paper, None)),
        "paper-union" => Ok((Model::Paper, Some(Aggregate::Union))),
        "paper-mean" => Ok((Model::Paper, Some(Aggregate::Mean))),
        other => Err(format!(
            "`{other}` is not a model; write consistent, paper, paper-union or paper-mean"
        )),
    }
}

/// Parses `160x120` into `(160, 120)`.
pub fn parse_image_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(|| {
        format!("`{text}` is not an image size; write it as WIDTHxHEIGHT, for example 160x120")
    })?;
    let parse = |t: &str| {
        t.trim()
            .parse::<u32>()
            .ok()
            .filter(|&v| v > 0 && v <= 16384)
            .ok_or_else(|| format!("`{text}`: image sides must be whole numbers from 1 to 16384"))
    };
    Ok((parse(w)?, parse(h)?))
}

/// The parameter vector for `--at NAME=VALUE ...`: start values, with the
/// given ones replaced. Values take the parameter's dimension (`0.5`,
/// `-40cm`, `30deg`).
pub fn resolve_at(scenario: &crate::ir::Scenario, at: &[String]) -> Result<Vec<f64>, String> {
    let mut s = scenario.start();
    for item in at {
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| format!("`--at {item}`: write it as NAME=VALUE, for example s_d=0.5"))?;
        let name = name.trim();
        let index = scenario.param_index(name).ok_or_else(|| {
            let known: Vec<&str> = scenario.params.iter().map(|p| p.name.as_str()).collect();
            format!(
                "`--at {item}`: no parameter `{name}`; the scenario declares: {}",
                known.join(", ")
            )
        })?;
        let dimension = scenario.params[index].dimension;
        s[index] = crate::units::parse_quantity(value, dimension)
            .map_err(|e| format!("`--at {item}`: {e}"))?;
    }
    Ok(s)
}

/// Why a command could not get its scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    /// The file has errors (already shown on stderr): exit status 1.
    Scenario(String),
    /// A bad command-line value (`--cell-size`, `--image-size`): exit status 2.
    Usage(String),
}

impl LoadError {
    pub fn exit_code(&self) -> std::process::ExitCode {
        std::process::ExitCode::from(match self {
            LoadError::Scenario(_) => 1,
            LoadError::Usage(_) => 2,
        })
    }
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Scenario(m) | LoadError::Usage(m) => f.write_str(m),
        }
    }
}

impl From<LoadError> for String {
    fn from(e: LoadError) -> String {
        e.to_string()
    }
}

/// Reads and checks the scenario file of a command that lowers it, renders
/// its diagnostics (warnings too) on stderr as `cellc check` would, and
/// applies the coarse-run overrides. Every lowering command starts here.
pub fn load_scenario(args: &ScenarioArgs) -> Result<crate::ir::Scenario, LoadError> {
    load_scenario_file(&args.file, args)
}

/// `load_scenario` for another file with the same overrides (a sweep's
/// `--compare` scenarios).
pub fn load_scenario_file(
    file: &std::path::Path,
    args: &ScenarioArgs,
) -> Result<crate::ir::Scenario, LoadError> {
    use std::io::IsTerminal;
    let checked = crate::check::check_file(file);
    let style = crate::report::diagnostics::Style {
        colour: std::io::stderr().is_terminal()
            && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()),
        width: 100,
    };
    for d in &checked.diagnostics {
        eprint!(
            "{}",
            crate::report::diagnostics::render_human(d, &checked.sources, style)
        );
    }
    let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
    match checked.scenario {
        Some(scenario) if errors == 0 => apply_overrides(scenario, args),
        _ => Err(LoadError::Scenario(format!(
            "{} has {errors} error(s); `cellc check {}` lists them",
            file.display(),
            file.display()
        ))),
    }
}

/// Shows diagnostics that an evaluation raised about `file` (warnings such
/// as `prob::advice`'s) on stderr, with the file's text around their spans:
/// the file is read again for its text.
pub fn show_diagnostics(file: &std::path::Path, diagnostics: &[crate::diag::Diagnostic]) {
    use std::io::IsTerminal;
    if diagnostics.is_empty() {
        return;
    }
    let sources = crate::check::check_file(file).sources;
    let style = crate::report::diagnostics::Style {
        colour: std::io::stderr().is_terminal()
            && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()),
        width: 100,
    };
    for d in diagnostics {
        eprint!(
            "{}",
            crate::report::diagnostics::render_human(d, &sources, style)
        );
    }
}

/// Applies `--model`, `--cell-size` and `--image-size`, in that order.
pub fn apply_overrides(
    mut scenario: crate::ir::Scenario,
    args: &ScenarioArgs,
) -> Result<crate::ir::Scenario, LoadError> {
    if let Some(text) = &args.model {
        let (model, aggregate) =
            parse_model(text).map_err(|e| LoadError::Usage(format!("--model: {e}")))?;
        let aggregate = aggregate.unwrap_or(scenario.objective.aggregate);
        scenario = scenario.with_model(model, aggregate);
    }
    if let Some(text) = &args.cell_size {
        let cell_m = crate::units::parse_quantity(text, crate::ir::Dimension::Length)
            .map_err(|e| LoadError::Usage(format!("--cell-size: {e}")))?;
        if cell_m <= 0.0 {
            return Err(LoadError::Usage(format!(
                "--cell-size {text}: the cell side must be positive"
            )));
        }
        scenario = scenario.with_cell_size(cell_m);
    }
    if let Some(text) = &args.image_size {
        let (w, h) =
            parse_image_size(text).map_err(|e| LoadError::Usage(format!("--image-size: {e}")))?;
        scenario = scenario.with_image_size(w, h);
    }
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_sizes() {
        assert_eq!(parse_image_size("160x120").unwrap(), (160, 120));
        assert!(parse_image_size("160").is_err());
        assert!(parse_image_size("0x120").is_err());
    }
}
