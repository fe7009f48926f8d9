//! On-line collision check: PNG images of the maps, so that a person can see
//! why a configuration was flagged (the paper's Figs. 4 to 7): the obstacle
//! map, a manipulator map, and their overlap.
//!
//! Depth images are grey, near = bright, `rho_max` (empty) = black. In the
//! overlap image the obstacle map is the grey background, omitted pixels
//! (the robot at q_now) are dark blue, robot pixels at q are green and the
//! pixels that flag the configuration are red.

use super::SensorView;
use super::maps::CompactMap;
use super::render::{ManipulatorMap, ObstacleMap, Seen};
use crate::ir::SensorKind;
use std::path::Path;

/// Writes an 8-bit RGB PNG.
pub fn write_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    writer
        .write_image_data(rgb)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The grey level of a depth in the window: near bright, far dark.
fn grey(view: &SensorView, depth_m: f64, far_m: f64) -> u8 {
    let near = view.range_min_m;
    let far = if far_m.is_finite() {
        far_m
    } else {
        near + 10.0
    };
    let x = ((depth_m - near) / (far - near)).clamp(0.0, 1.0);
    (235.0 - 200.0 * x) as u8
}

/// The obstacle map as an image: where the pseudo obstacle starts in grey
/// (O_DM; for a presence sensor the static obstacles that hide the rest of
/// the ray), black where empty, O_PM (the human seen by a presence sensor)
/// white; omitted pixels dark blue.
pub fn obstacle_rgb(view: &SensorView, obstacle: &ObstacleMap) -> Vec<u8> {
    let far = obstacle
        .surface_m
        .iter()
        .filter(|d| d.is_finite())
        .fold(view.range_min_m, |a, &d| a.max(d as f64));
    let mut rgb = Vec::with_capacity(obstacle.seen.len() * 3);
    for (pixel, seen) in obstacle.seen.iter().enumerate() {
        let c = match (seen, view.kind) {
            (Seen::Robot, _) => [20, 20, 110],
            (Seen::Nothing, _) => [0, 0, 0],
            (_, SensorKind::Presence) if obstacle.codes[pixel] == 0 => [255, 255, 255],
            _ => {
                let g = grey(view, view.code_depth_m(obstacle.codes[pixel]), far);
                [g, g, g]
            }
        };
        rgb.extend_from_slice(&c);
    }
    rgb
}

/// M_DM in grey (M_PM white for presence sensors), black where the ray misses.
pub fn manipulator_rgb(view: &SensorView, map: &ManipulatorMap) -> Vec<u8> {
    let far = map
        .depth_m
        .iter()
        .fold(view.range_min_m, |a, &d| a.max(d as f64));
    let mut rgb = Vec::with_capacity(map.depth_m.len() * 3);
    for &d in &map.depth_m {
        let g = if d <= 0.0 {
            0
        } else if view.kind == SensorKind::Presence {
            255
        } else {
            grey(view, d as f64, far)
        };
        rgb.extend_from_slice(&[g, g, g]);
    }
    rgb
}

/// The overlap of the obstacle map and a configuration's compact map.
pub fn overlap_rgb(view: &SensorView, obstacle: &ObstacleMap, map: &CompactMap) -> Vec<u8> {
    let mut rgb: Vec<u8> = obstacle_rgb(view, obstacle)
        .chunks(3)
        .flat_map(|c| {
            let g = (c[0] as u16 + c[1] as u16 + c[2] as u16) / 6;
            if c == [20, 20, 110] {
                [20, 20, 110]
            } else {
                [g as u8, g as u8, g as u8]
            }
        })
        .collect();
    let width = view.width_px as usize;
    for run in &map.runs {
        for i in 0..run.len as usize {
            let pixel = run.v as usize * width + run.u_start as usize + i;
            let code = if run.deltas_at == super::maps::UNIFORM {
                run.base
            } else {
                run.base.saturating_add(
                    map.deltas
                        .get(run.deltas_at as usize + i)
                        .copied()
                        .unwrap_or(0) as u16,
                )
            };
            let colour = if code >= obstacle.codes[pixel] {
                [230, 30, 30]
            } else {
                [40, 190, 60]
            };
            rgb[pixel * 3..pixel * 3 + 3].copy_from_slice(&colour);
        }
    }
    rgb
}
