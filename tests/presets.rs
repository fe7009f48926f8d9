//! The sensor presets: every one checks as a sensor, docs/language.md
//! tabulates every one with its figures, and `cellc presets` lists them.

use cellc::check::{PRESETS, check_source};

#[test]
fn every_preset_checks_and_sets_its_figures() {
    for p in PRESETS {
        let text = format!(
            "workcell {{ extent x 0 m .. 3 m, y 0 m .. 3 m, z 0 m .. 3 m\n cell 10 cm }}\n\
             sensor cam: depth {{\n preset {}\n resolution 2 cm\n mount point (1.5 m, 1.5 m, 2.9 m)\n look at (1.5 m, 1.5 m, 0 m) up y\n}}\n",
            p.name
        );
        let checked = check_source("preset.cell", &text);
        let errors: Vec<String> = checked
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(|d| d.message.clone())
            .collect();
        assert!(errors.is_empty(), "{}: {errors:?}", p.name);
        let s = &checked.scenario.unwrap().sensors[0];
        assert_eq!(
            (s.width_px, s.height_px),
            (p.width_px, p.height_px),
            "{}",
            p.name
        );
        assert!(
            (s.fov_h_rad.to_degrees() - p.fov_h_deg).abs() < 1e-9,
            "{}",
            p.name
        );
        assert!(
            (s.fov_v_rad.to_degrees() - p.fov_v_deg).abs() < 1e-9,
            "{}",
            p.name
        );
        assert_eq!(s.range_m, Some(p.range_m), "{}", p.name);
        assert!(!p.source.is_empty() && !p.notes.is_empty(), "{}", p.name);
    }
}

#[test]
fn docs_tabulate_every_preset_with_its_figures() {
    let docs = std::fs::read_to_string("docs/language.md").unwrap();
    let show = |x: f64| {
        let text = format!("{x}");
        text.strip_suffix(".0").map(str::to_string).unwrap_or(text)
    };
    for p in PRESETS {
        let row = docs
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", p.name)))
            .unwrap_or_else(|| panic!("docs/language.md has no row for `{}`", p.name));
        for figure in [
            format!("{} x {}", p.width_px, p.height_px),
            format!("{} x {} deg", show(p.fov_h_deg), show(p.fov_v_deg)),
            format!("{} .. {} m", show(p.range_m.0), show(p.range_m.1)),
        ] {
            assert!(row.contains(&figure), "`{}`: {figure} not in {row}", p.name);
        }
    }
}

#[test]
fn the_presets_command_lists_every_preset() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(["presets", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let list: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, PRESETS.iter().map(|p| p.name).collect::<Vec<_>>());
    assert!(list[0]["source"].as_str().unwrap().contains("Microsoft"));
    let table = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
        .arg("presets")
        .output()
        .unwrap();
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(
        text.contains("femto_bolt_wfov") && text.contains("source: Orbbec"),
        "{text}"
    );
}
