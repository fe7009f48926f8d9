//! The `cellc collide` command: the on-line collision check of a snapshot
//! (docs/collide.md) for the configurations asked, with text or JSON
//! output, PNG images of the maps and the pseudo-obstacle volume as VTK.

// `!(x > 0.0)` is deliberate throughout: a NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::check::AtRole;
use crate::cli::common::{ScenarioArgs, named_at};
use crate::collide::cache::{Origin, load_or_build};
use crate::collide::maps::{MapSet, compact_maps_at};
use crate::collide::report::{Checked, Report};
use crate::collide::request::{around, grid_configs, parse_q};
use crate::collide::snapshot::Snapshot;
use crate::collide::{Prepared, images, render, volume};
use crate::ir::Scenario;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Check robot configurations against what the sensors see in a snapshot.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The snapshot JSON file (see docs/collide.md).
    #[arg(long, value_name = "SNAP")]
    pub snapshot: PathBuf,
    /// A configuration to check, `q1=30deg,q2=-10deg,...`; joints not named
    /// keep their q_now value. May be repeated.
    #[arg(long, value_name = "JOINT=VALUE,...")]
    pub q: Vec<String>,
    /// Check q_now and its neighbours q_now + k * STEP (k = -1, 0, 1 per
    /// joint) inside the joint ranges; an angle steps the revolute joints, a
    /// length the prismatic ones.
    #[arg(long, value_name = "STEP")]
    pub around_current: Option<String>,
    /// Check every configuration of the precomputed grid (the robot's
    /// sampling, or `--grid`), with cached manipulator maps.
    #[arg(long)]
    pub all: bool,
    /// The grid of `--all`, configurations per joint (`12x6x9`), at the
    /// centres of equal sub-ranges.
    #[arg(long, value_name = "N1xN2x...")]
    pub grid: Option<String>,
    /// Scan every sensor instead of stopping at the first clear one, so the
    /// report lists every sensor that flags a configuration.
    #[arg(long)]
    pub every_sensor: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write PNG images of the maps into this directory.
    #[arg(long, value_name = "DIR")]
    pub images: Option<PathBuf>,
    /// Write the pseudo-obstacle volume as a VTK legacy file.
    #[arg(long, value_name = "FILE")]
    pub vtk: Option<PathBuf>,
    /// Where precomputed manipulator maps are cached.
    #[arg(long, value_name = "DIR", default_value = "target/cellc-cache")]
    pub cache: PathBuf,
    /// Do not read or write the map cache.
    #[arg(long)]
    pub no_cache: bool,
}

/// At most this many configurations get images.
const MAX_IMAGED: usize = 16;

pub fn run(args: Args) -> ExitCode {
    match run_inner(&args) {
        Ok(text) => {
            let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
            ExitCode::SUCCESS
        }
        Err(problems) => {
            for p in problems {
                eprintln!("error: {p}");
            }
            ExitCode::from(1)
        }
    }
}

fn one(e: impl Into<String>) -> Vec<String> {
    vec![e.into()]
}

/// The snapshot must describe the scenario it is checked against.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

fn run_inner(args: &Args) -> Result<String, Vec<String>> {
    let overrides = args.scenario.overrides(AtRole::Partial);
    let scenario = crate::cli::common::load_scenario(&args.scenario.file, &overrides)
        .map_err(|e| one(e.to_string()))?;
    run_checked(args, scenario)
}

/// The command on an already checked scenario (the file named by
/// `args.scenario.file` is not read again): returns the text to print, or
/// every problem found. Used by `run` and by the tests.
pub fn run_on(args: &Args, scenario: Scenario) -> Result<String, Vec<String>> {
    // The overrides go through the file's checks, as `run` applies them.
    let overrides = args.scenario.overrides(AtRole::Partial);
    let checked = crate::check::check_overrides(scenario, &overrides);
    let scenario = crate::cli::common::report(checked, &args.scenario.file.display().to_string())
        .map_err(|e| one(e.to_string()))?;
    run_checked(args, scenario)
}

/// The command on a scenario with the overrides of `args` applied.
fn run_checked(args: &Args, scenario: Scenario) -> Result<String, Vec<String>> {
    let (snapshot, mut problems) = Snapshot::load(&args.snapshot)?;
    if let Some(named) = snapshot.scenario_path(&args.snapshot)
        && !same_file(&named, &args.scenario.file)
    {
        return Err(one(format!(
            "the snapshot names the scenario {}, but {} was given; check the snapshot against the scenario it was taken in",
            named.display(),
            args.scenario.file.display()
        )));
    }
    let base_dir = args.snapshot.parent().unwrap_or(Path::new(""));
    // The problems of the text and of its resolution, reported together.
    let mut resolved = match snapshot.resolve(&scenario, base_dir) {
        Ok(resolved) if problems.is_empty() => resolved,
        Ok(_) => return Err(problems),
        Err(more) => {
            let file = args.snapshot.display();
            problems.extend(more.into_iter().map(|p| format!("{file}: {p}")));
            return Err(problems);
        }
    };
    if !args.scenario.at.is_empty() {
        // `--at` overrides the snapshot's placement, parameter by parameter
        // (the checked scenario holds its values as the start values); the
        // placement must still satisfy the constraints.
        for i in named_at(&scenario, &args.scenario.at) {
            resolved.s[i] = scenario.params[i].start;
        }
        let violations = crate::collide::snapshot::placement_violations(&scenario, &resolved.s);
        if !violations.is_empty() {
            return Err(violations
                .into_iter()
                .map(|v| format!("the placement with --at: {v}"))
                .collect());
        }
    }
    let robot = scenario
        .robots
        .get(resolved.robot)
        .ok_or_else(|| one("the scenario declares no robot"))?;
    let prepared = Prepared::new(&scenario, &resolved).map_err(one)?;
    let early_exit = !args.every_sensor;

    let mut explicit: Vec<(String, Vec<f64>)> = Vec::new();
    for text in &args.q {
        explicit.push((
            format!("--q {text}"),
            parse_q(robot, &resolved.q_now, text)?,
        ));
    }
    if let Some(step) = &args.around_current {
        for q in around(robot, &resolved.q_now, step)? {
            explicit.push(("around q_now".into(), q));
        }
    }
    if explicit.is_empty() && !args.all {
        explicit.push(("q_now".into(), resolved.q_now.clone()));
    }
    let started = std::time::Instant::now();
    let mut checked: Vec<Checked> = explicit
        .into_iter()
        .map(|(label, q)| {
            let verdict = prepared.check_q(&q, early_exit);
            Checked { label, q, verdict }
        })
        .collect();
    let mut maps_note = None;
    if args.all {
        let configs = grid_configs(robot, args.grid.as_deref())?;
        let dir = (!args.no_cache).then_some(args.cache.as_path());
        let cached = dir.is_some_and(|d| {
            let key = crate::collide::cache::cache_key(&prepared.model, &prepared.views, &configs);
            crate::collide::cache::cache_path(d, &key).exists()
        });
        if !cached && configs.len() > 100 {
            eprintln!(
                "computing the manipulator maps of {} configurations for {} sensors{}",
                configs.len(),
                prepared.views.len(),
                if dir.is_some() {
                    " (cached for the next run)"
                } else {
                    ""
                }
            );
        }
        let built = std::time::Instant::now();
        let (set, origin, warning) = load_or_build(&prepared.model, &prepared.views, configs, dir);
        let build_s = built.elapsed().as_secs_f64();
        if let Some(w) = warning {
            eprintln!("warning: {w}");
        }
        let checked_at = std::time::Instant::now();
        let verdicts = set.check_all(&prepared.obstacles, early_exit);
        let check_s = checked_at.elapsed().as_secs_f64();
        maps_note = Some(maps_summary(&set, origin, build_s, check_s));
        checked.extend(
            set.configs
                .iter()
                .zip(verdicts)
                .map(|(q, verdict)| Checked {
                    label: "grid".into(),
                    q: q.clone(),
                    verdict,
                }),
        );
    }
    let elapsed_s = started.elapsed().as_secs_f64();
    if let Some(dir) = &args.images {
        write_images(dir, &prepared, &checked)?;
    }
    if let Some(path) = &args.vtk {
        let grid = crate::lower::Grid::from_workcell(&scenario.workcell);
        let volume = volume::pseudo_obstacle_volume(&grid, &prepared.views, &prepared.obstacles);
        let file =
            std::fs::File::create(path).map_err(|e| one(format!("{}: {e}", path.display())))?;
        let mut out = std::io::BufWriter::new(file);
        volume::write_vtk(&mut out, &grid, &prepared.views, &volume)
            .and_then(|_| std::io::Write::flush(&mut out))
            .map_err(|e| one(format!("{}: {e}", path.display())))?;
    }
    for w in &resolved.warnings {
        eprintln!("warning: {w}");
    }
    let report = Report {
        scenario: &scenario,
        robot,
        prepared: &prepared,
        s: &resolved.s,
        checked: &checked,
        maps_note,
        elapsed_s,
    };
    Ok(if args.json {
        report.json()
    } else {
        report.text()
    })
}

fn maps_summary(set: &MapSet, origin: Origin, build_s: f64, check_s: f64) -> serde_json::Value {
    serde_json::json!({
        "origin": origin,
        "configurations": set.n_configs(),
        "size_bytes": set.size_bytes(),
        "runs": set.runs.len(),
        "load_or_build_s": build_s,
        "check_s": check_s,
    })
}

fn write_images(dir: &Path, prepared: &Prepared, checked: &[Checked]) -> Result<(), Vec<String>> {
    std::fs::create_dir_all(dir).map_err(|e| one(format!("{}: {e}", dir.display())))?;
    let file_name = |name: &str| -> String {
        name.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    for (view, obstacle) in prepared.views.iter().zip(&prepared.obstacles) {
        let path = dir.join(format!("{}-obstacle.png", file_name(&view.name)));
        images::write_rgb(
            &path,
            view.width_px,
            view.height_px,
            &images::obstacle_rgb(view, obstacle),
        )
        .map_err(one)?;
    }
    // Every configuration when there are few, else the first flagged ones.
    let chosen: Vec<(usize, &Checked)> = if checked.len() <= MAX_IMAGED {
        checked.iter().enumerate().collect()
    } else {
        checked
            .iter()
            .enumerate()
            .filter(|(_, c)| !c.verdict.free)
            .take(MAX_IMAGED)
            .collect()
    };
    for (index, c) in chosen {
        let (shapes, fastened) = prepared.model.bodies_at(&c.q);
        let compact = compact_maps_at(&prepared.model, &prepared.views, &c.q);
        for (s, (view, obstacle)) in prepared.views.iter().zip(&prepared.obstacles).enumerate() {
            let stem = format!("{}-q{index}", file_name(&view.name));
            let bodies = render::BodyRays::new(view, &shapes, &fastened, &prepared.model.mounts);
            let m = render::manipulator_map_of(view, &bodies);
            images::write_rgb(
                &dir.join(format!("{stem}-manipulator.png")),
                view.width_px,
                view.height_px,
                &images::manipulator_rgb(view, &m),
            )
            .map_err(one)?;
            images::write_rgb(
                &dir.join(format!("{stem}-overlap.png")),
                view.width_px,
                view.height_px,
                &images::overlap_rgb(view, obstacle, &compact[s]),
            )
            .map_err(one)?;
        }
    }
    Ok(())
}
