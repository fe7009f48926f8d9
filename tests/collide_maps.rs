//! Tests of the collide stage's compact manipulator maps and their cache:
//! the run-length form decodes to the full-image M_DM codes (runs split
//! where codes span more than 255), a precomputed map set checks exactly
//! like maps computed on the spot, the results do not depend on the thread
//! count, and the on-disk cache round-trips, while a corrupt or foreign file
//! is never trusted.

use cellc::collide::cache::{Origin, cache_key, cache_path, load_or_build, read, write};
use cellc::collide::maps::{CompactMap, MapSet, UNIFORM, compact_map, flags};
use cellc::collide::render::manipulator_map;
use cellc::collide::testing::{deg, three_sensor_scene};
use cellc::collide::{Prepared, SensorView};
use cellc::ir::SensorKind;
use cellc::lower::robot::bodies_in_world;

/// The full image of codes a compact map stands for (`None` off the robot).
fn decode(view: &SensorView, map: &CompactMap) -> Vec<Option<u16>> {
    let mut image = vec![None; view.n_pixels()];
    for run in &map.runs {
        for i in 0..run.len as usize {
            let pixel = run.v as usize * view.width_px as usize + run.u_start as usize + i;
            assert!(image[pixel].is_none(), "runs overlap");
            let code = if run.deltas_at == UNIFORM {
                run.base
            } else {
                run.base + map.deltas[run.deltas_at as usize + i] as u16
            };
            image[pixel] = Some(code);
        }
    }
    image
}

fn small_scene() -> (cellc::ir::Scenario, Prepared) {
    let (scenario, snapshot) = three_sensor_scene();
    let scenario = scenario.with_image_size(96, 72);
    let prepared = Prepared::new(&scenario, &snapshot).unwrap();
    (scenario, prepared)
}

#[test]
fn compact_maps_decode_to_the_full_manipulator_maps() {
    let (scenario, p) = small_scene();
    let robot = &scenario.robots[0];
    let mut fine = p.views[0].clone();
    // A 1 mm resolution makes the codes along one row span more than 255.
    fine.resolution_m = 0.001;
    let mut views = p.views.clone();
    views.push(fine);
    let mut split_seen = false;
    for q in [
        deg([0.0, 0.0, 0.0]),
        deg([40.0, -60.0, 90.0]),
        deg([-120.0, 30.0, -45.0]),
    ] {
        let shapes = bodies_in_world(robot, &q);
        for view in &views {
            let full = manipulator_map(view, &shapes);
            let compact = compact_map(view, &shapes);
            let decoded = decode(view, &compact);
            for (pixel, code) in decoded.iter().enumerate() {
                let expected = full.hit(pixel).then(|| {
                    // The full map holds f32 depths; recompute the code from
                    // the exact ray to compare like with like.
                    let (u, v) = (pixel as u32 % view.width_px, pixel as u32 / view.width_px);
                    let dir = view.ray(u, v).unwrap();
                    let depth = shapes
                        .iter()
                        .filter_map(|s| {
                            cellc::collide::raycast::ray_interval(s, view.pose.position_m, dir)
                        })
                        .filter_map(|i| i.forward())
                        .filter(|i| i.t_out >= view.range_min_m && i.t_in < view.range_max_m)
                        .map(|i| i.t_out.min(view.range_max_m))
                        .fold(f64::NEG_INFINITY, f64::max);
                    view.depth_code(depth)
                });
                // Depth pixels with code 0 (nearer than rho_min) are left out.
                let expected = expected.filter(|&c| view.kind == SensorKind::Presence || c > 0);
                assert_eq!(*code, expected, "{} pixel {pixel}", view.name);
            }
            let bbox = compact.bbox;
            for (pixel, code) in decoded.iter().enumerate() {
                if code.is_some() {
                    assert!(
                        bbox.contains(pixel as u32 % view.width_px, pixel as u32 / view.width_px)
                    );
                }
            }
            for pair in compact.runs.windows(2) {
                if pair[0].v == pair[1].v && pair[0].u_start + pair[0].len == pair[1].u_start {
                    split_seen = true;
                }
            }
        }
    }
    assert!(split_seen, "the 1 mm view must split a run");
}

#[test]
fn a_precomputed_set_checks_like_maps_computed_on_the_spot_for_any_thread_count() {
    let (scenario, p) = small_scene();
    let robot = &scenario.robots[0];
    let configs = cellc::lower::robot::sample_configurations(robot);
    assert_eq!(configs.len(), 72);
    let set = MapSet::build(&p.model, &p.views, configs.clone());
    let mut flagged = 0;
    for (c, q) in configs.iter().enumerate() {
        let direct = p.check_q(q, true);
        assert_eq!(set.check(c, &p.obstacles, true), direct);
        for s in 0..p.views.len() {
            let on_the_spot = compact_map(&p.views[s], &bodies_in_world(robot, q));
            assert_eq!(
                flags(&p.obstacles[s], set.get(c, s)),
                flags(&p.obstacles[s], on_the_spot.as_ref())
            );
        }
        flagged += (!direct.free) as usize;
    }
    assert!(
        flagged > 0 && flagged < configs.len(),
        "{flagged} of {} flagged",
        configs.len()
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (set_one, verdicts_one) = one.install(|| {
        let set = MapSet::build(&p.model, &p.views, configs.clone());
        let verdicts = set.check_all(&p.obstacles, true);
        (set, verdicts)
    });
    assert_eq!(set_one, set);
    let maps_one: Vec<_> = one.install(|| {
        p.views
            .iter()
            .map(|v| cellc::collide::render::obstacle_map(v, &p.scene))
            .collect()
    });
    assert_eq!(maps_one, p.obstacles);
    assert_eq!(verdicts_one, set.check_all(&p.obstacles, true));
}

#[test]
fn the_cache_round_trips_and_rejects_foreign_or_corrupt_files() {
    let (scenario, p) = small_scene();
    let robot = &scenario.robots[0];
    let configs: Vec<Vec<f64>> = cellc::lower::robot::sample_configurations(robot)
        .into_iter()
        .take(12)
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let (built, origin, warning) =
        load_or_build(&p.model, &p.views, configs.clone(), Some(dir.path()));
    assert_eq!((origin, warning), (Origin::Computed, None));
    let (loaded, origin, _) = load_or_build(&p.model, &p.views, configs.clone(), Some(dir.path()));
    assert_eq!(origin, Origin::Cache);
    assert_eq!(loaded, built);
    // Another placement is another key, hence another file.
    let mut moved = p.views.clone();
    moved[0].pose.position_m[0] += 0.01;
    let key = cache_key(&p.model, &p.views, &configs);
    assert_ne!(
        cache_path(dir.path(), &key),
        cache_path(dir.path(), &cache_key(&p.model, &moved, &configs))
    );
    // A file whose stored key differs is not read, even under the right name.
    let path = cache_path(dir.path(), &key);
    write(&path, &cache_key(&p.model, &moved, &configs), &built).unwrap();
    assert!(read(&path, &key, configs.clone(), &p.views).is_none());
    // Truncated or flipped bytes are rejected without a panic.
    write(&path, &key, &built).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for cut in [0, 7, 20, bytes.len() / 2, bytes.len() - 1] {
        std::fs::write(&path, &bytes[..cut]).unwrap();
        assert!(read(&path, &key, configs.clone(), &p.views).is_none());
    }
    let mut flipped = bytes.clone();
    let at = 8 + 8 + key.len() + 8 + 8 + 16; // the first entry's runs_start
    flipped[at + 7] = 0xff;
    std::fs::write(&path, &flipped).unwrap();
    assert!(read(&path, &key, configs.clone(), &p.views).is_none());
    // And a recomputation replaces it.
    let (again, origin, _) = load_or_build(&p.model, &p.views, configs, Some(dir.path()));
    assert_eq!((origin, again), (Origin::Computed, built));
}
