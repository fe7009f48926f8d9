//! The `cellc presets` command: the catalogue of sensor presets, with where
//! each figure was published and which are nominal.

use crate::check::PRESETS;
use std::process::ExitCode;

/// List the sensor presets (`preset NAME` in a sensor block).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON (one array of presets) instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> ExitCode {
    let text = if args.json {
        serde_json::to_string_pretty(PRESETS).unwrap_or_default() + "\n"
    } else {
        table()
    };
    // A closed pipe (`cellc presets | head`) is not an error of ours.
    let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
    ExitCode::SUCCESS
}

/// The catalogue for people: a line of figures per preset, then its
/// source and notes.
pub fn table() -> String {
    let mut out = String::from(
        "Sensor presets (`preset NAME` in a sensor block; the block's own fields override them).\n\
         Presets give no depth resolution: write `resolution` for a depth sensor. A light\n\
         curtain's length (`beams`) and emitter-receiver distance (`range`) are the\n\
         installation's.\n\n",
    );
    for p in PRESETS {
        out.push_str(&format!(
            "{:<26} {:<8} {}\n    {}\n    source: {}\n    notes: {}\n",
            p.name,
            p.kind,
            p.figures(),
            p.description,
            p.source,
            p.notes
        ));
    }
    out
}
