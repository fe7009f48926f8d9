//! Stage 2: sensors (intrinsics, presets, mounts, orientation) -> IR.

use super::presets::{Beams, PRESETS, Preset, preset};
use super::values::{cross, dot, normalise, written};
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span, Vec3};
use crate::syntax::ast::{self, Look, Mount, SensorKind, SensorStmt};
use std::f64::consts::PI;

/// Image sides above this are refused (no real sensor has them, and the
/// memory estimate would overflow long before).
pub const MAX_IMAGE_SIDE: u64 = 16384;
pub const MAX_SUBRAYS: u64 = 16;
/// Scan planes of one scanner at most.
pub const MAX_SCAN_PLANES: usize = 16;
/// The highest beam of a scanner (10 deg).
const MAX_BEAM_RAD: f64 = 10.0 * PI / 180.0;

/// A `scan` as written: each field `None` when not written.
#[derive(Debug, Clone, Default)]
struct ScanSpec {
    range_rad: Option<f64>,
    step_rad: Option<f64>,
    beam_rad: Option<f64>,
    planes_rad: Option<Vec<f64>>,
}

/// `beams` as written: `None` not written, `Some(None)` refused.
#[derive(Debug, Clone, Copy, Default)]
struct BeamSpec {
    length_m: Option<Option<f64>>,
    spacing_m: Option<Option<f64>>,
    thickness_m: Option<Option<f64>>,
}

/// A scanner's or a light curtain's beams, checked.
#[derive(Debug, Clone)]
struct Shaped {
    width_px: u32,
    height_px: u32,
    /// The angular range and beam height of a fan; 0 for parallel beams.
    fov_rad: (f64, f64),
    projection: ir::Projection,
}

/// The default start direction of a circle mount with this unit normal:
/// +-z -> +x, +-x -> +y, +-y -> +z, otherwise normal x (0, 0, 1) (or
/// normal x (1, 0, 0) when the normal is vertical).
pub fn default_start_dir(normal: Vec3) -> Vec3 {
    let axis = |v: Vec3| {
        normal
            .iter()
            .zip(v)
            .all(|(a, b)| (a.abs() - b).abs() < 1e-12)
    };
    if axis([0.0, 0.0, 1.0]) {
        [1.0, 0.0, 0.0]
    } else if axis([1.0, 0.0, 0.0]) {
        [0.0, 1.0, 0.0]
    } else if axis([0.0, 1.0, 0.0]) {
        [0.0, 0.0, 1.0]
    } else {
        normalise(cross(normal, [0.0, 0.0, 1.0]))
            .or_else(|| normalise(cross(normal, [1.0, 0.0, 0.0])))
            .unwrap_or([1.0, 0.0, 0.0])
    }
}

impl Checker {
    pub(super) fn sensor(
        &mut self,
        s: &ast::Sensor,
        cell_m: f64,
        model: ir::Model,
    ) -> Option<ir::Sensor> {
        let kind = s.kind.value;
        let mut preset_slot: Option<(&ast::Spanned<String>, Span)> = None;
        let mut image: Option<(Option<(u32, u32)>, Span)> = None;
        let mut fov: Option<(Option<(f64, f64)>, Span)> = None;
        let mut range: Option<(Option<(f64, f64)>, Span)> = None;
        let mut resolution: Option<(Option<f64>, Span)> = None;
        let mut slice: Option<(Option<f64>, Span)> = None;
        let mut subrays: Option<(Option<u32>, Span)> = None;
        let mut mount: Option<(Option<ir::Mount>, Span)> = None;
        let mut look: Option<(Option<ir::Orientation>, Span)> = None;
        let mut scan: Option<(Option<ScanSpec>, Span)> = None;
        let mut beams: Option<(Option<BeamSpec>, Span)> = None;
        let mut response: Option<(Option<f64>, Span)> = None;
        let mut detects: Option<(Option<f64>, Span)> = None;
        let mut growth: Option<f64> = None;
        for stmt in &s.stmts {
            match stmt {
                SensorStmt::Preset(name, span) => {
                    self.once(&mut preset_slot, name, *span, "the preset")
                }
                SensorStmt::Image {
                    width,
                    height,
                    span,
                } => {
                    let w = self.count(width, MAX_IMAGE_SIDE, "the image width");
                    let h = self.count(height, MAX_IMAGE_SIDE, "the image height");
                    self.once(
                        &mut image,
                        w.zip(h).map(|(w, h)| (w as u32, h as u32)),
                        *span,
                        "the image size",
                    );
                }
                SensorStmt::Fov { h, v, span } => {
                    let fh = self.fov(h, "the horizontal field of view");
                    let fv = self.fov(v, "the vertical field of view");
                    self.once(&mut fov, fh.zip(fv), *span, "the field of view");
                }
                SensorStmt::Range(r, span) => {
                    let v = self.range(r, Dimension::Length, "the range", false);
                    let v = v.filter(|_| {
                        self.non_negative(&r.lo, Dimension::Length, "the minimum range")
                            .is_some()
                    });
                    self.once(&mut range, v, *span, "the range");
                }
                SensorStmt::Resolution(q, percent, span) => {
                    if kind == SensorKind::Presence {
                        self.not_applicable(
                            *span,
                            "a presence sensor has no depth resolution",
                            "use `slice 3 cm` to set the width of its depth slices",
                        );
                        continue;
                    }
                    let v = self.positive(q, Dimension::Length, "the depth resolution");
                    if let Some(p) = percent {
                        growth = self.percent(p, "the resolution's growth with depth");
                    }
                    self.once(&mut resolution, v, *span, "the depth resolution");
                }
                SensorStmt::Scan {
                    range,
                    step,
                    beam,
                    planes,
                    span,
                } => {
                    let v = self.scan(
                        range.as_ref(),
                        step.as_ref(),
                        beam.as_ref(),
                        planes.as_deref(),
                    );
                    self.once(&mut scan, v, *span, "the scan");
                }
                SensorStmt::Beams {
                    length,
                    spacing,
                    beam,
                    span,
                } => {
                    if kind == SensorKind::Depth {
                        self.not_applicable(
                            *span,
                            "a light curtain's beams only report that they are interrupted",
                            "declare the sensor `presence`",
                        );
                        continue;
                    }
                    let what = |w| format!("the curtain's {w}");
                    let v = BeamSpec {
                        length_m: length
                            .as_ref()
                            .map(|q| self.positive(q, Dimension::Length, &what("length"))),
                        spacing_m: spacing
                            .as_ref()
                            .map(|q| self.positive(q, Dimension::Length, &what("beam spacing"))),
                        thickness_m: beam
                            .as_ref()
                            .map(|q| self.positive(q, Dimension::Length, &what("beam thickness"))),
                    };
                    let ok = [v.length_m, v.spacing_m, v.thickness_m]
                        .iter()
                        .all(|f| !matches!(f, Some(None)));
                    self.once(&mut beams, ok.then_some(v), *span, "the beams");
                }
                SensorStmt::Response(q, span) => {
                    let v = self.positive(q, Dimension::Time, "the response time");
                    self.once(&mut response, v, *span, "the response time");
                }
                SensorStmt::Detects(q, span) => {
                    let v = self.positive(q, Dimension::Length, "the detection capability");
                    self.once(&mut detects, v, *span, "the detection capability");
                }
                SensorStmt::Slice(q, span) => {
                    if kind == SensorKind::Depth {
                        self.not_applicable(
                            *span,
                            "a depth sensor's slices are as wide as its resolution",
                            "write `resolution 2 cm` instead",
                        );
                        continue;
                    }
                    let v = self.positive(q, Dimension::Length, "the slice width");
                    self.once(&mut slice, v, *span, "the slice width");
                }
                SensorStmt::Subrays(n, span) => {
                    let v = self.count(n, MAX_SUBRAYS, "the number of sub-rays per pixel side");
                    self.once(&mut subrays, v.map(|v| v as u32), *span, "the sub-rays");
                }
                SensorStmt::Mount(m, span) => {
                    let v = self.mount(m);
                    self.once(&mut mount, v, *span, "the mount");
                }
                SensorStmt::Look(l, span) => {
                    let v = self.look(l);
                    self.once(&mut look, v, *span, "the orientation");
                }
            }
        }
        let mut preset_name = None;
        let mut from_preset = None;
        if let Some((name, _)) = preset_slot {
            match preset(&name.value) {
                Some(p) => {
                    preset_name = Some(p.name.to_string());
                    from_preset = Some(p);
                }
                None => {
                    let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
                    let help = super::did_you_mean(&name.value, names.iter().copied())
                        .unwrap_or_else(|| format!("the presets are {}", names.join(", ")));
                    self.push(
                        Diagnostic::error(
                            codes::UNKNOWN_NAME,
                            format!("no sensor preset `{}`", name.value),
                            name.span,
                            "unknown preset",
                        )
                        .with_help(help),
                    );
                    return None;
                }
            }
        }
        let name = &s.name.value;
        // A camera's figures serve a presence camera too, and a scanner's a
        // presence fan; a light curtain only reports interruptions.
        if let (Some(p), Some((preset_name, _))) = (from_preset, preset_slot)
            && matches!(p.beams, Beams::Parallel { .. })
            && kind == SensorKind::Depth
        {
            self.push(
                Diagnostic::error(
                    codes::NOT_APPLICABLE,
                    format!("preset `{}` is a {} sensor", p.name, p.kind),
                    preset_name.span,
                    format!("a {} sensor", p.kind),
                )
                .with_help(format!("declare `sensor {name}: {} {{ ... }}`", p.kind)),
            );
            return None;
        }
        let spacing_written = beams
            .as_ref()
            .and_then(|(spec, _)| spec.as_ref())
            .is_some_and(|spec| spec.spacing_m.is_some());
        let shaped = self.beams_projection(s, scan, beams, from_preset, image, fov)?;
        if shaped.is_none() {
            for (span, what) in [
                (response.as_ref().map(|(_, span)| *span), "a response time"),
                (
                    detects.as_ref().map(|(_, span)| *span),
                    "a detection capability",
                ),
            ] {
                if let Some(span) = span {
                    self.not_applicable(
                        span,
                        &format!("only scanners and light curtains take {what}"),
                        "ISO 13855's distances are checked for scanners (`scan`) and light curtains (`beams`); remove it from a camera",
                    );
                    return None;
                }
            }
        }
        let (width_px, height_px) = match (&shaped, image, from_preset) {
            (Some(b), _, _) => (b.width_px, b.height_px),
            (None, Some((v, _)), _) => v?,
            (None, None, Some(p)) => (p.width_px, p.height_px),
            (None, None, None) => {
                self.missing(
                    s.span,
                    &format!("the image size of `{name}`"),
                    "image 640 x 480 px",
                );
                return None;
            }
        };
        let (fov_h_rad, fov_v_rad) = match (&shaped, fov, from_preset) {
            (Some(b), _, _) => b.fov_rad,
            (None, Some((v, _)), _) => v?,
            (None, None, Some(p)) => (p.fov_h_deg.to_radians(), p.fov_v_deg.to_radians()),
            (None, None, None) => {
                self.missing(
                    s.span,
                    &format!("the field of view of `{name}`"),
                    "fov 57 deg x 43 deg",
                );
                return None;
            }
        };
        let curtain = matches!(
            shaped,
            Some(Shaped {
                projection: ir::Projection::Parallel { .. },
                ..
            })
        );
        // A light curtain's preset has no range: the receiver's distance is
        // the installation's.
        let preset_range = from_preset.filter(|p| p.range_m.1 > 0.0).map(|p| p.range_m);
        let range_m = match (range, preset_range) {
            (Some((v, _)), _) => Some(v?),
            (None, Some(r)) => Some(r),
            (None, None) if curtain => {
                self.missing(
                    s.span,
                    &format!(
                        "the distance from the emitter to the receiver of light curtain `{name}`"
                    ),
                    "range 0 m .. 2 m",
                );
                return None;
            }
            (None, None) if kind == SensorKind::Depth => {
                self.missing(
                    s.span,
                    &format!("the range of depth sensor `{name}`"),
                    "range 40 cm .. 450 cm",
                );
                return None;
            }
            (None, None) => None,
        };
        let resolution_m = match (kind, resolution) {
            (SensorKind::Depth, Some((v, span))) => {
                let v = v?;
                let (lo, hi) = range_m.unwrap_or((0.0, f64::INFINITY));
                if v > hi - lo {
                    let mut d = Diagnostic::error(
                        codes::RESOLUTION_TOO_LARGE,
                        "the depth resolution is larger than the whole range",
                        span,
                        "resolution",
                    )
                    .with_help("a depth slice must fit in the range: use a finer resolution or a longer range");
                    if let Some((_, range_span)) = range {
                        d = d.with_secondary(range_span, "the range");
                    }
                    self.push(d);
                    return None;
                }
                Some(v)
            }
            (SensorKind::Depth, None) => {
                let extra = if from_preset.is_some() {
                    " (presets do not give one: it varies with distance)"
                } else {
                    ""
                };
                self.missing(
                    s.span,
                    &format!("the depth resolution of `{name}`{extra}"),
                    "resolution 2 cm",
                );
                return None;
            }
            (SensorKind::Presence, _) => None,
        };
        let slice_declared = slice.is_some();
        let slice_m = match (kind, slice) {
            (SensorKind::Depth, _) => resolution_m.unwrap_or(cell_m),
            (SensorKind::Presence, Some((v, _))) => v?,
            (SensorKind::Presence, None) => ir::default_presence_slice_m(model, cell_m),
        };
        let subrays = match subrays {
            Some((v, _)) => v?,
            None => 1,
        };
        let Some((mount, mount_span)) = mount else {
            self.missing(
                s.span,
                &format!("the mount of `{name}`"),
                "mount circle centre (135 cm, 135 cm, 150 cm) radius 170 cm normal z at s",
            );
            return None;
        };
        let Some((orientation, look_span)) = look else {
            self.missing(
                s.span,
                &format!("the orientation of `{name}`"),
                "look at (135 cm, 135 cm, 90 cm)",
            );
            return None;
        };
        self.sensor_spans.insert(
            name.clone(),
            super::SensorSpans {
                mount: mount_span,
                look: look_span,
                // A preset's range is written where the preset is named.
                range: range
                    .map(|(_, span)| span)
                    .or(preset_slot.map(|(_, span)| span)),
            },
        );
        Some(ir::Sensor {
            name: name.clone(),
            kind: match kind {
                SensorKind::Depth => ir::SensorKind::Depth,
                SensorKind::Presence => ir::SensorKind::Presence,
            },
            projection: shaped.map_or(ir::Projection::Pinhole, |b| b.projection),
            width_px,
            height_px,
            fov_h_rad,
            fov_v_rad,
            range_m,
            resolution_m,
            slice_m,
            slice_growth: growth.unwrap_or(0.0),
            response_s: match response {
                Some((v, _)) => Some(v?),
                None => from_preset.and_then(|p| p.response_ms).map(|ms| ms * 1e-3),
            },
            detection_m: match detects {
                Some((v, _)) => Some(v?),
                // A curtain's detection capability is its resolution: a
                // spacing written over the preset's replaces it.
                None if spacing_written => None,
                None => from_preset.and_then(|p| p.detection_mm).map(|mm| mm * 1e-3),
            },
            slice_declared,
            subrays,
            mount: mount?,
            orientation: orientation?,
            preset: preset_name,
            span: Some(s.name.span),
        })
    }

    /// A scan's values as written (`None` inside: not written).
    fn scan(
        &mut self,
        range: Option<&ast::Quantity>,
        step: Option<&ast::Quantity>,
        beam: Option<&ast::Quantity>,
        planes: Option<&[ast::Quantity]>,
    ) -> Option<ScanSpec> {
        let mut ok = true;
        let mut angle = |this: &mut Self, q: Option<&ast::Quantity>, what: &str| {
            let v = q.map(|q| this.positive(q, Dimension::Angle, what));
            ok &= !matches!(v, Some(None));
            v.flatten()
        };
        let range_rad = angle(self, range, "the scan's angular range");
        let step_rad = angle(self, step, "the scan's angular step");
        let beam_rad = angle(self, beam, "the beam height");
        if let Some((q, v)) = range.zip(range_rad)
            && v > crate::lower::pose::FULL_TURN_RAD
        {
            self.push(
                Diagnostic::error(
                    codes::FOV_RANGE,
                    "a scan's angular range is at most a full turn",
                    q.span,
                    format!("{} is more than 360 deg", written(q)),
                )
                .with_help(
                    "safety laser scanners sweep up to 275 deg; write at most `scan 360 deg`",
                ),
            );
            ok = false;
        }
        let planes_rad = match planes {
            None => None,
            Some(qs) => {
                let mut out = Vec::new();
                for q in qs {
                    let v = self.value(q, Dimension::Angle, "a scan plane's elevation");
                    match v {
                        Some(v) if v.abs() < 80f64.to_radians() => out.push(v),
                        Some(_) => {
                            self.push(
                                Diagnostic::error(
                                    codes::FOV_RANGE,
                                    "a scan plane's elevation must be within 80 deg of the optical axis",
                                    q.span,
                                    "too steep",
                                )
                                .with_help("tilt the scanner (`pan ... tilt ...`) and keep its planes near 0 deg"),
                            );
                            ok = false;
                        }
                        None => ok = false,
                    }
                }
                Some(out)
            }
        };
        ok.then_some(ScanSpec {
            range_rad,
            step_rad,
            beam_rad,
            planes_rad,
        })
    }

    /// The projection of a scanner or a light curtain, from its `scan` or
    /// `beams` and its preset; `Some(None)` for a pinhole camera, `None`
    /// after an error.
    fn beams_projection(
        &mut self,
        s: &ast::Sensor,
        scan: Option<(Option<ScanSpec>, Span)>,
        beams: Option<(Option<BeamSpec>, Span)>,
        from_preset: Option<&Preset>,
        image: Option<(Option<(u32, u32)>, Span)>,
        fov: Option<(Option<(f64, f64)>, Span)>,
    ) -> Option<Option<Shaped>> {
        let name = &s.name.value;
        let preset_beams = from_preset.map_or(Beams::Pinhole, |p| p.beams);
        let scanner = scan.is_some() || matches!(preset_beams, Beams::Fan { .. });
        let curtain = beams.is_some() || matches!(preset_beams, Beams::Parallel { .. });
        if !scanner && !curtain {
            return Some(None);
        }
        if scanner && curtain {
            let span = scan
                .map(|(_, span)| span)
                .or(beams.map(|(_, span)| span))
                .unwrap_or(s.name.span);
            self.push(
                Diagnostic::error(
                    codes::NOT_APPLICABLE,
                    format!("`{name}` is declared both a scanner and a light curtain"),
                    span,
                    "here",
                )
                .with_help("a scanner's fan is `scan`, a light curtain's beams are `beams`: keep one (and a preset of that kind)"),
            );
            return None;
        }
        for (span, what) in [
            (image.map(|(_, span)| span), "image size"),
            (fov.map(|(_, span)| span), "field of view"),
        ] {
            if let Some(span) = span {
                let help = if scanner {
                    "a scanner's beams are `scan RANGE step STEP beam HEIGHT`"
                } else {
                    "a light curtain's beams are `beams LENGTH spacing SPACING`"
                };
                self.not_applicable(
                    span,
                    &format!("a scanner or light curtain has no {what}"),
                    help,
                );
                return None;
            }
        }
        if scanner {
            let scan_span = scan.as_ref().map_or(s.name.span, |(_, span)| *span);
            let spec = match scan {
                Some((spec, _)) => spec?,
                None => ScanSpec::default(),
            };
            let (preset_range, preset_step, preset_beam) = match (from_preset, preset_beams) {
                (Some(p), Beams::Fan { step_deg }) => (
                    Some(p.fov_h_deg.to_radians()),
                    Some(step_deg.to_radians()),
                    Some(p.fov_v_deg.to_radians()),
                ),
                _ => (None, None, None),
            };
            let Some(range_rad) = spec.range_rad.or(preset_range) else {
                self.missing(
                    s.span,
                    &format!("the angular range of scanner `{name}`"),
                    "scan 275 deg step 0.5 deg",
                );
                return None;
            };
            let Some(step_rad) = spec.step_rad.or(preset_step) else {
                self.missing(
                    s.span,
                    &format!("the angular step of scanner `{name}`"),
                    "scan 275 deg step 0.5 deg",
                );
                return None;
            };
            let n = (range_rad / step_rad).round();
            if !(1.0..=MAX_IMAGE_SIDE as f64).contains(&n) {
                let span = scan_span;
                self.push(
                    Diagnostic::error(
                        codes::FOV_RANGE,
                        format!("the scan of `{name}` has {n} beams"),
                        span,
                        "range / step",
                    )
                    .with_help(format!("a scan has from 1 to {MAX_IMAGE_SIDE} beams: choose a step between the range / {MAX_IMAGE_SIDE} and the range")),
                );
                return None;
            }
            // A square angular pixel unless the beam height is given (a
            // step written over a preset's makes the beam follow it).
            let beam_rad = spec
                .beam_rad
                .or(if spec.step_rad.is_some() {
                    None
                } else {
                    preset_beam
                })
                .unwrap_or(range_rad / n);
            if beam_rad > MAX_BEAM_RAD {
                self.push(
                    Diagnostic::error(
                        codes::FOV_RANGE,
                        format!("the beam height of `{name}` is more than 10 deg"),
                        scan_span,
                        "beam",
                    )
                    .with_help("a scanner's beam is a fraction of a degree high; a wide view is a camera's (`image` and `fov`)"),
                );
                return None;
            }
            let elevations_rad = spec.planes_rad.unwrap_or_else(|| vec![0.0]);
            // Each point of the view belongs to one plane: the planes in
            // increasing elevation, at least a beam height apart.
            if elevations_rad
                .windows(2)
                .any(|w| w[1] - w[0] < beam_rad - 1e-12)
            {
                self.push(
                    Diagnostic::error(
                        codes::FOV_RANGE,
                        format!("the scan planes of `{name}` overlap or are not in increasing order"),
                        scan_span,
                        "planes",
                    )
                    .with_help(format!(
                        "write the planes from the lowest up, at least the beam height ({} deg) apart",
                        crate::check::format_number(beam_rad.to_degrees())
                    )),
                );
                return None;
            }
            if elevations_rad.len() > MAX_SCAN_PLANES {
                self.push(
                    Diagnostic::error(codes::FOV_RANGE, format!("`{name}` has more than {MAX_SCAN_PLANES} scan planes"), scan_span, "planes")
                        .with_help("multi-layer scanners have up to a few planes; a pinhole camera suits a dense image"),
                );
                return None;
            }
            return Some(Some(Shaped {
                width_px: n as u32,
                height_px: elevations_rad.len() as u32,
                fov_rad: (range_rad, beam_rad),
                projection: ir::Projection::Fan { elevations_rad },
            }));
        }
        let spec = match beams {
            Some((spec, _)) => spec?,
            None => BeamSpec::default(),
        };
        let (preset_spacing, preset_length) = match preset_beams {
            Beams::Parallel {
                spacing_mm,
                length_mm,
            } => (Some(spacing_mm * 1e-3), length_mm.map(|mm| mm * 1e-3)),
            _ => (None, None),
        };
        let Some(spacing_m) = spec.spacing_m.flatten().or(preset_spacing) else {
            self.missing(
                s.span,
                &format!("the beam spacing of light curtain `{name}`"),
                "beams 1200 mm spacing 30 mm",
            );
            return None;
        };
        let Some(length_m) = spec.length_m.flatten().or(preset_length) else {
            self.missing(
                s.span,
                &format!("the length of light curtain `{name}`"),
                "beams 1200 mm",
            );
            return None;
        };
        let n = (length_m / spacing_m).round();
        if !(1.0..=MAX_IMAGE_SIDE as f64).contains(&n) {
            self.push(
                Diagnostic::error(
                    codes::FOV_RANGE,
                    format!("light curtain `{name}` has {n} beams"),
                    beams.map_or(s.name.span, |(_, span)| span),
                    "length / spacing",
                )
                .with_help(format!("a curtain has from 1 to {MAX_IMAGE_SIDE} beams: its length at least one spacing")),
            );
            return None;
        }
        Some(Some(Shaped {
            width_px: n as u32,
            height_px: 1,
            fov_rad: (0.0, 0.0),
            projection: ir::Projection::Parallel {
                length_m,
                thickness_m: spec.thickness_m.flatten().unwrap_or(spacing_m),
            },
        }))
    }

    /// A percentage written `0.1 %`, as a fraction.
    fn percent(&mut self, text: &ast::Spanned<String>, what: &str) -> Option<f64> {
        match text.value.parse::<f64>() {
            Ok(v) if v.is_finite() && (0.0..100.0).contains(&v) => Some(v / 100.0),
            _ => {
                self.push(
                    Diagnostic::error(
                        codes::BAD_NUMBER,
                        format!("{what} must be a percentage from 0 to 100"),
                        text.span,
                        "percent",
                    )
                    .with_help(
                        "write the datasheet's figure, for example `resolution 11 mm + 0.1 %`",
                    ),
                );
                None
            }
        }
    }

    fn not_applicable(&mut self, span: Span, message: &str, help: &str) {
        self.push(
            Diagnostic::error(
                codes::NOT_APPLICABLE,
                message,
                span,
                "not for this kind of sensor",
            )
            .with_help(help),
        );
    }

    fn fov(&mut self, q: &ast::Quantity, what: &str) -> Option<f64> {
        let v = self.positive(q, Dimension::Angle, what)?;
        if v < PI - 1e-12 {
            return Some(v);
        }
        self.push(
            Diagnostic::error(codes::FOV_RANGE, format!("{what} must be below 180 degrees"), q.span, format!("{} is too wide for a pinhole camera", written(q)))
                .with_help("a pinhole model covers less than a half space; use several sensors for wider views"),
        );
        None
    }

    fn mount(&mut self, m: &Mount) -> Option<ir::Mount> {
        match m {
            Mount::Circle {
                centre,
                radius,
                normal,
                start,
                span_angles,
                at,
            } => {
                let c = match centre {
                    ast::Centre::Fixed(t) => self
                        .point(t, "the circle centre")
                        .map(|p| p.map(ir::Affine::constant)),
                    ast::Centre::Moving(coords) => {
                        let names = ["x", "y", "z"];
                        let v: Option<Vec<ir::Affine>> = coords
                            .iter()
                            .zip(names)
                            .map(|(e, n)| {
                                self.affine(
                                    e,
                                    Dimension::Length,
                                    &format!("the circle centre's {n}"),
                                )
                            })
                            .collect::<Vec<_>>()
                            .into_iter()
                            .collect();
                        v.and_then(|v| <[ir::Affine; 3]>::try_from(v).ok())
                    }
                };
                let r = self.positive(radius, Dimension::Length, "the circle radius");
                let n = self.direction(normal, "the circle normal");
                let st = start
                    .as_ref()
                    .map(|d| self.direction(d, "the start direction"));
                let angles = span_angles.as_ref().map(|(from, to)| {
                    let a = self.value(from, Dimension::Angle, "the start angle");
                    let b = self.value(to, Dimension::Angle, "the end angle");
                    (a.zip(b), from, to)
                });
                let at = self.affine(at, Dimension::None, "the position on the circle");
                let (c, r, n, at) = (c?, r?, n?, at?);
                let start_dir = match (st, start) {
                    (Some(d), Some(start_ast)) => {
                        let d = d?;
                        // Keep the component in the circle's plane.
                        let k = dot(d, n);
                        match normalise([d[0] - k * n[0], d[1] - k * n[1], d[2] - k * n[2]]) {
                            Some(u) => u,
                            None => {
                                self.push(
                                    Diagnostic::error(
                                        codes::BAD_VECTOR,
                                        "the start direction is parallel to the normal",
                                        start_ast.span(),
                                        "parallel",
                                    )
                                    .with_secondary(normal.span(), "the normal")
                                    .with_help(
                                        "the start direction must lie in the circle's plane",
                                    ),
                                );
                                return None;
                            }
                        }
                    }
                    _ => default_start_dir(n),
                };
                let (from_rad, to_rad) = match angles {
                    Some((v, from, to)) => {
                        let (a, b) = v?;
                        if a == b {
                            self.push(
                                Diagnostic::error(codes::RANGE_ORDER, "the arc has no length: it starts where it ends", to.span, "same angle")
                                    .with_secondary(from.span, "start")
                                    .with_help("give two different angles, for example `from 0 deg to 180 deg`"),
                            );
                            return None;
                        }
                        (a, b)
                    }
                    None => (0.0, 2.0 * PI),
                };
                Some(ir::Mount::Circle {
                    centre: c,
                    radius_m: r,
                    normal: n,
                    start_dir,
                    from_rad,
                    to_rad,
                    at,
                })
            }
            Mount::Point(coords) => {
                let names = ["x", "y", "z"];
                let v: Vec<Option<ir::Affine>> = coords
                    .iter()
                    .zip(names)
                    .map(|(e, n)| self.affine(e, Dimension::Length, &format!("the {n} coordinate")))
                    .collect();
                let v: Vec<ir::Affine> = v.into_iter().collect::<Option<_>>()?;
                let [x, y, z]: [ir::Affine; 3] = v.try_into().ok()?;
                Some(ir::Mount::Point { coords: [x, y, z] })
            }
            Mount::Rectangle { origin, u, v, a, b } => {
                let o = self.point(origin, "the rectangle origin");
                let du = self.direction(u, "the first direction");
                let dv = self.direction(v, "the second direction");
                let ea = self.affine(a, Dimension::Length, "the first coordinate");
                let eb = self.affine(b, Dimension::Length, "the second coordinate");
                let (o, du, dv, ea, eb) = (o?, du?, dv?, ea?, eb?);
                if normalise(cross(du, dv)).is_none() {
                    self.push(
                        Diagnostic::error(codes::BAD_VECTOR, "the rectangle's two directions are parallel", v.span(), "parallel")
                            .with_secondary(u.span(), "the first direction")
                            .with_help("give two directions that span the wall's plane, for example `along y and z`"),
                    );
                    return None;
                }
                Some(ir::Mount::Rectangle {
                    origin_m: o,
                    u: du,
                    v: dv,
                    a: ea,
                    b: eb,
                })
            }
        }
    }

    fn look(&mut self, l: &Look) -> Option<ir::Orientation> {
        let up = |this: &mut Self, up: &Option<ast::Direction>| match up {
            Some(d) => this.direction(d, "the up direction"),
            None => Some([0.0, 0.0, 1.0]),
        };
        match l {
            Look::At { target, up: u } => {
                let t = self.point(target, "the target");
                let u = up(self, u);
                Some(ir::Orientation::LookAt {
                    target_m: t?,
                    up: u?,
                })
            }
            Look::AtMoving { target, up: u } => {
                let coords: Vec<Option<ir::Affine>> = target
                    .iter()
                    .map(|e| self.affine(e, Dimension::Length, "a coordinate of the target"))
                    .collect();
                let u = up(self, u);
                let [Some(x), Some(y), Some(z)] =
                    [coords[0].clone(), coords[1].clone(), coords[2].clone()]
                else {
                    return None;
                };
                Some(ir::Orientation::LookAtMoving {
                    target: [x, y, z],
                    up: u?,
                })
            }
            Look::Along { dir, up: u } => {
                let d = self.direction(dir, "the optical axis");
                let u = up(self, u);
                Some(ir::Orientation::Direction { dir: d?, up: u? })
            }
            Look::PanTilt { pan, tilt, roll } => {
                let p = self.affine(pan, Dimension::Angle, "the pan angle");
                let t = self.affine(tilt, Dimension::Angle, "the tilt angle");
                let r = match roll {
                    Some(roll) => self.affine(roll, Dimension::Angle, "the roll angle"),
                    None => Some(ir::Affine::constant(0.0)),
                };
                Some(ir::Orientation::PanTilt {
                    pan: p?,
                    tilt: t?,
                    roll: r?,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_start_directions() {
        assert_eq!(default_start_dir([0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]);
        assert_eq!(default_start_dir([0.0, 0.0, -1.0]), [1.0, 0.0, 0.0]);
        assert_eq!(default_start_dir([-1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]);
        assert_eq!(default_start_dir([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        let n = normalise([1.0, 1.0, 0.0]).unwrap();
        let u = default_start_dir(n);
        assert!(dot(u, n).abs() < 1e-12);
        assert!((dot(u, u) - 1.0).abs() < 1e-12);
    }
}
