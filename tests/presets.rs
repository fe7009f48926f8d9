//! The sensor presets: every one checks as a sensor, docs/language.md
//! tabulates every one with its figures, and `cellc presets` lists them.

use cellc::check::{Beams, PRESETS, check_source};
use cellc::ir::Projection;

#[test]
fn every_preset_checks_and_sets_its_figures() {
    for p in PRESETS {
        let body = match p.beams {
            Beams::Pinhole => {
                "resolution 2 cm\n mount point (1.5 m, 1.5 m, 2.9 m)\n look at (1.5 m, 1.5 m, 0 m) up y"
            }
            Beams::Fan { .. } => {
                "resolution 2 cm\n mount point (1.5 m, 1.5 m, 0.3 m)\n pan 0 deg tilt 0 deg"
            }
            Beams::Parallel {
                length_mm: None, ..
            } => {
                "beams 1200 mm\n range 0 m .. 2 m\n mount point (0.5 m, 1.5 m, 0.1 m)\n look along +x up +z"
            }
            Beams::Parallel { .. } => {
                "range 0 m .. 2 m\n mount point (0.5 m, 1.5 m, 0.1 m)\n look along +x up +z"
            }
        };
        let text = format!(
            "workcell {{ extent x 0 m .. 3 m, y 0 m .. 3 m, z 0 m .. 3 m\n cell 10 cm }}\n\
             sensor cam: {} {{\n preset {}\n {body}\n}}\n",
            p.kind, p.name
        );
        let checked = check_source("preset.cell", &text);
        let errors = checked.error_lines();
        assert!(errors.is_empty(), "{}: {errors:?}", p.name);
        let s = &checked.scenario.unwrap().sensors[0];
        assert!(!p.source.is_empty() && !p.notes.is_empty(), "{}", p.name);
        match p.beams {
            Beams::Parallel {
                spacing_mm,
                length_mm,
            } => {
                let length = length_mm.unwrap_or(1200.0);
                assert_eq!(
                    s.width_px,
                    (length / spacing_mm).round() as u32,
                    "{}",
                    p.name
                );
                assert_eq!(
                    s.projection,
                    Projection::Parallel {
                        length_m: length * 1e-3,
                        thickness_m: spacing_mm * 1e-3
                    },
                    "{}",
                    p.name
                );
                assert_eq!(s.range_m, Some((0.0, 2.0)), "{}", p.name);
                assert_eq!(
                    s.detection_m,
                    p.detection_mm.map(|mm| mm * 1e-3),
                    "{}",
                    p.name
                );
                continue;
            }
            Beams::Fan { step_deg } => {
                assert_eq!(
                    s.projection,
                    Projection::Fan {
                        elevations_rad: vec![0.0]
                    },
                    "{}",
                    p.name
                );
                assert_eq!(
                    s.width_px,
                    (p.fov_h_deg / step_deg).round() as u32,
                    "{}",
                    p.name
                );
                assert_eq!(
                    s.response_s,
                    p.response_ms.map(|ms| ms * 1e-3),
                    "{}",
                    p.name
                );
            }
            Beams::Pinhole => assert_eq!(s.projection, Projection::Pinhole),
        }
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
    }
}

#[test]
fn docs_tabulate_every_preset_with_its_figures() {
    let docs = std::fs::read_to_string("docs/language.md").unwrap();
    for p in PRESETS {
        let row = docs
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", p.name)))
            .unwrap_or_else(|| panic!("docs/language.md has no row for `{}`", p.name));
        let figures = p.figures();
        assert!(
            row.contains(&figures),
            "`{}`: {figures} not in {row}",
            p.name
        );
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
