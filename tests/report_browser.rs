//! The HTML report in a real browser (headless Chromium, Debian's
//! `chromium`, which `.ci/run` installs): it loads from `file://` without
//! errors, the WebGL2 viewer reports a drawn frame with the layers'
//! objects, the top and side views differ on screen, and the mounting
//! sheet shows the numbers `cellc solve --json` gives. Skipped, with a
//! message, where no Chromium is installed.

use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            let out = Command::new("which").arg(name).output().ok()?;
            out.status
                .success()
                .then(|| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
        })
}

fn browser(chromium: &Path, args: &[&str]) -> (String, String) {
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--virtual-time-budget=5000",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .args(args)
        .output()
        .unwrap();
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn cellc(args: &[&str]) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn attribute(dom: &str, name: &str) -> Option<String> {
    let body = &dom[dom.find("<body")?..];
    let tag = &body[..body.find('>')?];
    let at = tag.find(&format!("{name}=\""))? + name.len() + 2;
    Some(tag[at..at + tag[at..].find('"')?].to_string())
}

#[test]
fn the_report_loads_draws_and_shows_the_solved_mounting() {
    let Some(chromium) = chromium() else {
        eprintln!("skipped: no Chromium here (`apt-get install chromium`)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let result = dir.path().join("result.json");
    let page = dir.path().join("report.html");
    let scenario = "scenarios/table-two-operators.cell";
    let solved = cellc(&["solve", scenario, "--cell-size", "10cm", "--json"]);
    std::fs::write(&result, &solved).unwrap();
    cellc(&[
        "report",
        scenario,
        "--cell-size",
        "10cm",
        "--result",
        result.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]);
    let url = format!("file://{}", page.display());
    let (dom, log) = browser(&chromium, &["--dump-dom", &format!("{url}#home")]);
    assert!(!log.contains("Uncaught"), "console: {log}");
    assert_eq!(attribute(&dom, "data-error"), None, "{log}");
    let frames: usize = attribute(&dom, "data-frames").unwrap().parse().unwrap();
    let objects: usize = attribute(&dom, "data-objects").unwrap().parse().unwrap();
    assert!(
        frames >= 1 && objects > 100,
        "{frames} frames, {objects} objects"
    );
    // The top and side views on screen.
    let shot = |view: &str| {
        let file = dir.path().join(format!("{view}.png"));
        browser(
            &chromium,
            &[
                "--window-size=1000,700",
                &format!("--screenshot={}", file.display()),
                &format!("{url}#{view}"),
            ],
        );
        std::fs::read(&file).unwrap()
    };
    let (top, side) = (shot("top"), shot("side"));
    assert!(
        top.len() > 10_000 && side.len() > 10_000,
        "blank screenshots?"
    );
    assert_ne!(top, side, "the top and side views look the same");
    // The mounting sheet's positions are the solve's.
    let solved: serde_json::Value = serde_json::from_slice(&solved).unwrap();
    for sensor in solved["sensors"].as_array().unwrap() {
        let name = sensor["name"].as_str().unwrap();
        let p = &sensor["position_m"];
        let text = format!("<td>{name}</td>");
        let row = &dom[dom
            .find(&text)
            .unwrap_or_else(|| panic!("no row for {name}"))..];
        let row = &row[..row.find("</tr>").unwrap()];
        let expected = format!(
            "({:.4}, {:.4}, {:.4})",
            p[0].as_f64().unwrap(),
            p[1].as_f64().unwrap(),
            p[2].as_f64().unwrap()
        );
        assert!(row.contains(&expected), "{name}: {expected} not in {row}");
    }
}
