//! Tests of the collide stage: the image-plane check (tests [3] and [4] on
//! compact manipulator maps, fusion [5]) against a brute-force 3-D check on
//! small random scenes. Along every kept pixel's central ray, points are
//! sampled every 0.5 mm and tested with the lowering's point membership:
//! a robot point in the sensor's pseudo obstacle (the whole ray where a
//! presence sensor sees the human, else from the nearest surface's depth
//! to rho_max, walls included for presence sensors too) must make the
//! sensor flag the configuration, and a flag must come with such a point
//! once the robot is inflated by 4 mm (sampling cannot see a contact of
//! zero length). A robot point inside the human on a kept ray, whether the
//! sensor sees the human there or a wall hides them, must be flagged by
//! that sensor, and by the fusion when every sensor has one. The volume
//! classification of the sampled points agrees with the same definitions.

use cellc::collide::maps::{compact_map, flags};
use cellc::collide::raycast::ray_interval;
use cellc::collide::render::Seen;
use cellc::collide::testing::{cell_with_arm, sensor, snapshot, wall};
use cellc::collide::volume::{PSEUDO_OBSTACLE, classify_point};
use cellc::collide::{NEVER, Prepared, SensorView};
use cellc::ir::{SensorKind, Shape, Vec3};
use cellc::lower::robot::bodies_in_world;
use cellc::lower::shape::{contains, inflate};

/// A small deterministic generator (xorshift64*), so the scenes are the
/// same on every run.
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn point(&mut self, lo: Vec3, hi: Vec3) -> Vec3 {
        std::array::from_fn(|a| self.range(lo[a], hi[a]))
    }
}

fn random_q(rng: &mut Random, robot: &cellc::ir::Robot) -> Vec<f64> {
    robot
        .joints
        .iter()
        .map(|j| rng.range(j.range.0, j.range.1))
        .collect()
}

fn random_human(rng: &mut Random) -> Vec<Shape> {
    let n = 1 + (rng.next() * 3.0) as usize;
    (0..n)
        .map(|_| {
            let centre = rng.point([0.9, 0.9, 0.3], [2.1, 2.1, 1.5]);
            match (rng.next() * 3.0) as usize {
                0 => Shape::Sphere {
                    centre_m: centre,
                    radius_m: rng.range(0.08, 0.25),
                },
                1 => Shape::Box {
                    centre_m: centre,
                    half_extent_m: rng.point([0.05; 3], [0.25; 3]),
                    rotation: cellc::ir::IDENTITY,
                },
                _ => Shape::Capsule {
                    a_m: centre,
                    b_m: rng.point([0.9, 0.9, 0.3], [2.1, 2.1, 1.5]),
                    radius_m: rng.range(0.05, 0.2),
                },
            }
        })
        .collect()
}

/// The sampled points of one pixel ray inside `bodies` (the candidates are
/// the ray's intervals through them, widened by 1 cm), as depths.
fn sampled_depths_inside(view: &SensorView, dir: Vec3, bodies: &[Shape]) -> Vec<f64> {
    let origin = view.pose.position_m;
    let mut depths = Vec::new();
    for body in bodies {
        let Some(iv) = ray_interval(body, origin, dir) else {
            continue;
        };
        let (lo, hi) = ((iv.t_in - 0.01).max(0.0), iv.t_out + 0.01);
        let steps = ((hi - lo) / 0.0005).ceil() as usize;
        for i in 0..=steps {
            let t = lo + i as f64 * 0.0005;
            let p = [
                origin[0] + t * dir[0],
                origin[1] + t * dir[1],
                origin[2] + t * dir[2],
            ];
            if bodies.iter().any(|b| contains(b, p)) {
                depths.push(t);
            }
        }
    }
    depths
}

#[derive(Default)]
struct Tally {
    flagged: usize,
    clear: usize,
    real_contacts: usize,
}

#[test]
fn image_plane_check_agrees_with_a_brute_force_3d_check() {
    let mut rng = Random(0x9e37_79b9_7f4a_7c15);
    let mut tally = Tally::default();
    for scene in 0..10 {
        let mut scenario = cell_with_arm();
        for index in 0..2 {
            let angle = rng.range(0.0, std::f64::consts::TAU);
            let radius = rng.range(1.5, 2.1);
            let position = [
                1.5 + radius * angle.cos(),
                1.5 + radius * angle.sin(),
                rng.range(0.4, 2.2),
            ];
            let target = [
                1.5 + rng.range(-0.3, 0.3),
                1.5 + rng.range(-0.3, 0.3),
                rng.range(0.5, 1.2),
            ];
            let kind = if rng.next() < 0.5 {
                SensorKind::Depth
            } else {
                SensorKind::Presence
            };
            let mut s = sensor(&format!("s{index}"), kind, 40, 30, position, target);
            if kind == SensorKind::Presence && rng.next() < 0.5 {
                s.range_m = Some((0.3, 2.4));
            }
            scenario.sensors.push(s);
        }
        if scene % 2 == 0 {
            let corner = rng.point([0.6, 0.6, 0.0], [2.2, 2.2, 0.0]);
            scenario.obstacles.push(wall(
                "wall",
                corner,
                [corner[0] + 0.5, corner[1] + 0.05, 1.2],
            ));
        }
        let robot = scenario.robots[0].clone();
        let q_now = random_q(&mut rng, &robot);
        let human = random_human(&mut rng);
        let p = Prepared::new(&scenario, &snapshot(human.clone(), q_now)).unwrap();
        for _ in 0..8 {
            let q = random_q(&mut rng, &robot);
            let bodies = bodies_in_world(&robot, &q);
            let inflated: Vec<Shape> = bodies.iter().map(|b| inflate(b, 0.004)).collect();
            let mut every_sensor_sees_a_contact = true;
            let mut flagged_by = Vec::new();
            for (s, (view, obstacle)) in p.views.iter().zip(&p.obstacles).enumerate() {
                let flagged = flags(obstacle, compact_map(view, &bodies).as_ref());
                let (mut strict_hit, mut inflated_hit, mut sees_contact) = (false, false, false);
                // PO on a kept ray: from the code of its nearest surface on
                // (the whole ray where a presence sensor sees the human).
                let in_po = |pixel: usize, t: f64| {
                    view.in_window(t)
                        && obstacle.codes[pixel] != NEVER
                        && view.depth_code(t) >= obstacle.codes[pixel]
                };
                // Every surface hides what is behind it, from every sensor:
                // only empty rays and omitted pixels have no pseudo obstacle.
                for (pixel, seen) in obstacle.seen.iter().enumerate() {
                    let expected = match (seen, view.kind) {
                        (Seen::Nothing | Seen::Robot, _) => NEVER,
                        (Seen::Human, SensorKind::Presence) => 0,
                        _ => view.depth_code(obstacle.surface_m[pixel] as f64).max(1),
                    };
                    // (surface_m is stored as f32: at a bin edge its code
                    // may differ by one.)
                    assert!(
                        obstacle.codes[pixel] == expected
                            || (expected != NEVER
                                && expected != 0
                                && obstacle.codes[pixel].abs_diff(expected) <= 1),
                        "scene {scene}, sensor {s}, pixel {pixel}: {:?} code {} for {expected}",
                        seen,
                        obstacle.codes[pixel]
                    );
                }
                for v in 0..view.height_px {
                    for u in 0..view.width_px {
                        let pixel = (v * view.width_px + u) as usize;
                        if obstacle.seen[pixel] == Seen::Robot {
                            continue;
                        }
                        let dir = view.ray(u, v).unwrap();
                        let origin = view.pose.position_m;
                        for t in sampled_depths_inside(view, dir, &bodies) {
                            let x = [
                                origin[0] + t * dir[0],
                                origin[1] + t * dir[1],
                                origin[2] + t * dir[2],
                            ];
                            let po = in_po(pixel, t);
                            strict_hit |= po;
                            assert_eq!(
                                classify_point(view, obstacle, x) == PSEUDO_OBSTACLE,
                                po,
                                "scene {scene}, sensor {s}: the volume disagrees at t = {t}"
                            );
                            // A robot point inside the human on a kept ray,
                            // seen or hidden behind a wall.
                            if view.in_window(t) && human.iter().any(|h| contains(h, x)) {
                                sees_contact = true;
                            }
                        }
                        if flagged && !inflated_hit {
                            inflated_hit = sampled_depths_inside(view, dir, &inflated)
                                .into_iter()
                                .any(|t| in_po(pixel, t));
                        }
                    }
                }
                assert!(
                    !strict_hit || flagged,
                    "scene {scene}, sensor {s}: a robot point in PO, not flagged"
                );
                assert!(
                    !flagged || inflated_hit,
                    "scene {scene}, sensor {s}: flagged without a robot point in PO"
                );
                assert!(
                    !sees_contact || flagged,
                    "scene {scene}, sensor {s}: a contact on a kept ray, not flagged"
                );
                every_sensor_sees_a_contact &= sees_contact;
                tally.real_contacts += sees_contact as usize;
                if flagged {
                    flagged_by.push(s);
                    tally.flagged += 1;
                } else {
                    tally.clear += 1;
                }
            }
            let verdict = p.check_q(&q, false);
            assert_eq!(verdict.flagged_by, flagged_by);
            assert_eq!(verdict.free, flagged_by.len() < p.views.len());
            if every_sensor_sees_a_contact {
                assert!(!verdict.free);
            }
        }
    }
    eprintln!(
        "flagged {} clear {} seen contacts {}",
        tally.flagged, tally.clear, tally.real_contacts
    );
    // The random scenes must exercise both outcomes and real contacts.
    assert!(
        tally.flagged >= 10 && tally.clear >= 10 && tally.real_contacts >= 3,
        "flagged {} clear {} contacts {}",
        tally.flagged,
        tally.clear,
        tally.real_contacts
    );
}
