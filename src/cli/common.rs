//! Arguments shared by every command that lowers a scenario.

use crate::check::{AtRole, Checked, Overrides};
use crate::ir::Scenario;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The scenario file, the parameter values and the coarse-run overrides.
/// Every value here goes through the checks of the value it replaces in the
/// file (`check::Overrides`), so `--cell-size -1cm` or a cell size that
/// would not fit in memory is refused as the file's `cell` would be.
#[derive(Debug, Clone, clap::Args)]
pub struct ScenarioArgs {
    /// The `.cell` scenario file.
    pub file: PathBuf,
    /// A parameter value, `NAME=VALUE` with the parameter's unit (`s_d=0.5`,
    /// `x1=-40cm`); parameters not given take their start values.
    #[arg(long = "at", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub at: Vec<String>,
    /// Override the cell side for a quick coarse run (`6cm`).
    #[arg(long, value_name = "LENGTH", allow_hyphen_values = true)]
    pub cell_size: Option<String>,
    /// Override every sensor's image size (`160x120`).
    #[arg(long, value_name = "WxH", allow_hyphen_values = true)]
    pub image_size: Option<String>,
    /// Override the model of J: `consistent` (the default of every
    /// scenario), or the paper's model read literally, `paper` (with the
    /// file's aggregation), `paper-union` or `paper-mean` (docs/model.md).
    #[arg(long, value_name = "MODEL")]
    pub model: Option<String>,
}

impl ScenarioArgs {
    /// The overrides of these arguments, `--at` taken in `role`.
    pub fn overrides(&self, role: AtRole) -> Overrides {
        Overrides {
            cell_size: self.cell_size.clone(),
            image_size: self.image_size.clone(),
            model: self.model.clone(),
            at: self.at.clone(),
            at_role: role,
            ..Overrides::default()
        }
    }
}

/// The parameter indices named by `--at NAME=VALUE` (whose values the
/// checked scenario holds as the parameters' start values).
pub fn named_at(scenario: &Scenario, at: &[String]) -> Vec<usize> {
    at.iter()
        .filter_map(|item| item.split_once('='))
        .filter_map(|(name, _)| scenario.param_index(name.trim()))
        .collect()
}

/// Why a command could not get its scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadError {
    /// The file has errors (already shown on stderr): exit status 1.
    Scenario(String),
    /// A bad command-line value (already shown on stderr): exit status 2.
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

/// Reads and checks the scenario file of a command that lowers it with the
/// command-line overrides applied, and renders the diagnostics (warnings
/// too) on stderr as `cellc check` would. Every lowering command starts
/// here.
/// The shape of a command that loads its scenario with `--at` as the
/// placement and then runs: load errors and run errors on stderr, with
/// their exit codes.
pub fn run_on_scenario(
    args: &ScenarioArgs,
    run: impl FnOnce(&Scenario) -> Result<ExitCode, String>,
) -> ExitCode {
    let overrides = args.overrides(AtRole::Placement);
    let scenario = match load_scenario(&args.file, &overrides) {
        Ok(scenario) => scenario,
        Err(e) => {
            eprintln!("error: {e}");
            return e.exit_code();
        }
    };
    match run(&scenario) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

pub fn load_scenario(file: &Path, overrides: &Overrides) -> Result<Scenario, LoadError> {
    let checked = crate::check::check_file_with(file, overrides);
    report(checked, &file.display().to_string())
}

/// Renders the diagnostics of `checked` on stderr and returns its scenario,
/// or the error to exit with: usage (2) when a command-line value is wrong,
/// scenario (1) when the file is.
pub fn report(checked: Checked, file: &str) -> Result<Scenario, LoadError> {
    use std::io::IsTerminal;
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
    let command_line = checked
        .sources
        .files
        .iter()
        .position(|f| f.path == crate::check::COMMAND_LINE);
    let errors: Vec<_> = checked
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .collect();
    let usage = errors
        .iter()
        .filter(|d| Some(d.primary.span.file as usize) == command_line)
        .count();
    let in_file = errors.len() - usage;
    match checked.scenario {
        Some(scenario) if errors.is_empty() => Ok(scenario),
        _ if in_file == 0 && usage > 0 => Err(LoadError::Usage(format!(
            "{usage} command-line value(s) cannot be used with {file} (shown above)"
        ))),
        _ => Err(LoadError::Scenario(format!(
            "{file} has {in_file} error(s); `cellc check {file}` lists them"
        ))),
    }
}

/// Shows diagnostics that an evaluation raised about `file` (warnings such
/// as `prob::advice`'s) on stderr, with the file's text around their spans:
/// the file is read again for its text.
pub fn show_diagnostics(file: &Path, diagnostics: &[crate::diag::Diagnostic]) {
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

/// Where each sensor goes and which way it points, for the text reports of
/// `cellc eval` and `cellc solve`: the focal centre, the optical axis and
/// the image's up in the world, yaw, pitch and roll, and the quaternion,
/// followed by the conventions (`lower::attitude`).
pub fn sensors_text(sensors: &[crate::prob::SensorPlacement]) -> String {
    let vector = |v: [f64; 3]| {
        format!(
            "({}, {}, {})",
            fixed(v[0], 4),
            fixed(v[1], 4),
            fixed(v[2], 4)
        )
    };
    let mut out = String::new();
    for s in sensors {
        let [yaw, pitch, roll] = s.yaw_pitch_roll_deg;
        let q = s.quaternion_wxyz;
        out += &format!(
            "sensor {}: sees {} cells\n  focal centre  {} m\n  optical axis  {}\n  image up      {}\n  yaw {} deg, pitch {} deg, roll {} deg\n  quaternion    (w, x, y, z) = ({}, {}, {}, {})\n",
            s.name,
            s.n_seen,
            vector(s.position_m),
            vector(s.optical_axis),
            vector(s.image_up),
            fixed(yaw, 1),
            fixed(pitch, 1),
            fixed(roll, 1),
            fixed(q[0], 6),
            fixed(q[1], 6),
            fixed(q[2], 6),
            fixed(q[3], 6),
        );
    }
    if !sensors.is_empty() {
        out += "conventions: world frame, metres; the axis and up are unit vectors.\n  \
yaw, pitch, roll: R = Rz(yaw) Ry(pitch) Rx(roll) of the frame x = optical axis,\n  \
y = image left, z = image up (yaw counter-clockwise from +x seen from above,\n  \
pitch > 0 below the horizontal, roll > 0 raises the image's left side).\n  \
quaternion: world from the frame x = image right, y = image down, z = optical axis.\n";
    }
    out
}

/// `v` with `decimals` decimals, without the sign of a value that rounds
/// to zero (`-0.0000` is written `0.0000`).
pub fn fixed(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// Plain progress lines are written at most this often.
pub const PLAIN_PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// Progress for people on stderr: on a terminal one line redrawn in place
/// (a spinner); otherwise (stderr in a file or a pipe, a CI log) plain
/// lines, the first at once and then at most one every
/// `PLAIN_PROGRESS_EVERY`, so that a long run shows it is alive without
/// flooding the log.
pub struct ProgressLine {
    bar: indicatif::ProgressBar,
    plain: bool,
    started: std::time::Instant,
    last_plain: Option<std::time::Instant>,
}

impl ProgressLine {
    pub fn new() -> Self {
        use std::io::IsTerminal;
        let interactive = std::io::stderr().is_terminal();
        let bar = if interactive {
            let bar = indicatif::ProgressBar::new_spinner();
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
            );
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        } else {
            indicatif::ProgressBar::hidden()
        };
        ProgressLine {
            bar,
            plain: !interactive,
            started: std::time::Instant::now(),
            last_plain: None,
        }
    }

    /// Seconds since the line was created.
    pub fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Shows `message`: redrawn on a terminal, else printed when a plain
    /// line is due.
    pub fn update(&mut self, message: String) {
        if !self.plain {
            self.bar.set_message(message);
            return;
        }
        let due = self
            .last_plain
            .is_none_or(|t| t.elapsed() >= PLAIN_PROGRESS_EVERY);
        if due {
            self.say(&message);
        }
    }

    /// Prints `message` as a plain line now (not on a terminal, where the
    /// redrawn line shows it).
    pub fn say(&mut self, message: &str) {
        if self.plain {
            eprintln!("{message}");
            self.last_plain = Some(std::time::Instant::now());
        } else {
            self.bar.set_message(message.to_string());
        }
    }

    /// Clears the redrawn line.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }

    /// Whether progress goes out as plain lines.
    pub fn is_plain(&self) -> bool {
        self.plain
    }
}

impl Default for ProgressLine {
    fn default() -> Self {
        Self::new()
    }
}

/// The cost engine of `scenario`, with the grid and priors computed once:
/// on a terminal with the lowering's own progress bars (unless `bars` is
/// false), otherwise between two plain lines that say what is happening
/// and how long it took.
pub fn evaluator(scenario: &Scenario, bars: bool) -> Result<crate::prob::Evaluator, String> {
    use std::io::IsTerminal;
    let interactive = std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    if !interactive {
        eprintln!(
            "{}: computing the priors of {} cells of {} ...",
            scenario.name,
            crate::check::thousands(scenario.workcell.n_cells()),
            crate::units::show(scenario.workcell.cell_m, "cm")
        );
    }
    let evaluator =
        crate::prob::Evaluator::new(scenario, interactive && bars).map_err(|e| e.to_string())?;
    if !interactive {
        eprintln!(
            "{}: priors ready in {:.1} s",
            scenario.name,
            started.elapsed().as_secs_f64()
        );
    }
    Ok(evaluator)
}
