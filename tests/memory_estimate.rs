//! The memory estimate that `cellc check` refuses grids by
//! (`check::lowering_bytes`) against the peak resident memory measured when
//! `cellc eval`, `cellc solve` and `cellc lower` run: never below it (an
//! estimate that is too low lets a scenario through that then cannot be
//! allocated), and not absurdly above it. Linux only (the peak comes from
//! `getrusage`).

#![cfg(all(target_os = "linux", target_env = "gnu"))]

use std::path::Path;
use std::process::Command;

/// The largest peak resident memory, bytes, of the children waited for so
/// far (`getrusage(RUSAGE_CHILDREN)`).
fn children_peak_bytes() -> f64 {
    // SAFETY: `usage` is a plain struct that getrusage fills in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    assert_eq!(ok, 0);
    usage.ru_maxrss as f64 * 1024.0
}

/// For each cell size, the commands that lower the quickstart (its arm and
/// camera, the whole cell): the estimate, one figure for every command,
/// must hold the largest of their peaks.
#[test]
fn the_estimate_bounds_the_measured_peaks() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/quickstart.cell");
    let scenario = cellc::check::check_file(&file).scenario.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    // In increasing order of memory, so that after each size the largest
    // peak so far is that size's.
    for cell in ["2cm", "1.2cm"] {
        for command in [&["eval"][..], &["lower", "--out", out], &["solve"]] {
            let status = Command::new(env!("CARGO_BIN_EXE_cellc"))
                .args(&command[..1])
                .arg(&file)
                .args(&command[1..])
                .args(["--cell-size", cell])
                .output()
                .unwrap();
            assert!(status.status.success(), "{command:?} {cell}");
        }
        let peak = children_peak_bytes();
        let cell_m: f64 = cell.trim_end_matches("cm").parse::<f64>().unwrap() / 100.0;
        let estimate = cellc::check::lowering_bytes(&scenario, cell_m);
        let mib = |b: f64| b / 1048576.0;
        assert!(
            estimate >= peak,
            "{cell}: estimate {:.0} MiB below the measured peak {:.0} MiB",
            mib(estimate),
            mib(peak)
        );
        assert!(
            estimate <= 2.0 * peak,
            "{cell}: estimate {:.0} MiB far above the measured peak {:.0} MiB",
            mib(estimate),
            mib(peak)
        );
    }
}
