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
