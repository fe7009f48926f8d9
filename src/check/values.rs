//! Stage 2: quantities, tuples and directions of the AST -> SI values, with
//! the unit diagnostics (missing, wrong, unknown units; non-finite numbers).

use super::Checker;
use super::codes;
use crate::diag::Diagnostic;
use crate::ir::{Dimension, Vec3};
use crate::syntax::ast::{self, Quantity, Tuple};
use crate::units::{self, dimension_name, suggested_unit};

impl Checker {
    /// A quantity of the given dimension, in SI. Reports a missing, wrong
    /// or unknown unit, or a number that is not finite.
    pub fn value(&mut self, q: &Quantity, dimension: Dimension, what: &str) -> Option<f64> {
        let (si, found) = self.any_value(q, what)?;
        if found == dimension {
            return Some(si);
        }
        match (found, &q.unit) {
            (Dimension::None, _) => {
                let unit = suggested_unit(dimension);
                self.push(
                    Diagnostic::error(
                        codes::MISSING_UNIT,
                        format!("{what} needs a unit"),
                        q.span,
                        format!("{} expected", dimension_name(dimension)),
                    )
                    .with_help(format!(
                        "write it with a unit, for example `{} {unit}`",
                        short(&q.number_text)
                    )),
                );
            }
            (_, Some(unit)) => {
                let help = match dimension {
                    Dimension::None => format!(
                        "{what} is a pure number: write `{}` without a unit",
                        short(&q.number_text)
                    ),
                    _ => format!(
                        "use a unit of {}, for example `{}`",
                        dimension_name(dimension),
                        suggested_unit(dimension)
                    ),
                };
                self.push(
                    Diagnostic::error(
                        codes::WRONG_UNIT,
                        format!(
                            "{what} must be {}, but `{}` is {}",
                            dimension_name(dimension),
                            unit.value,
                            dimension_name(found)
                        ),
                        unit.span,
                        format!("{} expected", dimension_name(dimension)),
                    )
                    .with_help(help),
                );
            }
            (_, None) => {}
        }
        None
    }

    /// A quantity whose dimension is given by its unit (none for a bare
    /// number), in SI.
    pub fn any_value(&mut self, q: &Quantity, what: &str) -> Option<(f64, Dimension)> {
        if !q.number.is_finite() {
            self.push(
                Diagnostic::error(
                    codes::BAD_NUMBER,
                    format!("{what} `{}` is not a finite number", short(&q.number_text)),
                    q.span,
                    "too large",
                )
                .with_help("cellc reads 64-bit floating-point numbers; write a number below 1e300"),
            );
            return None;
        }
        if underflows(&q.number_text, q.number) {
            self.push(underflow(q, what));
            return None;
        }
        let Some(unit) = &q.unit else {
            return Some((q.number, Dimension::None));
        };
        let Some(known) = units::unit(&unit.value) else {
            let names: Vec<&str> = units::UNITS.iter().map(|u| u.name).collect();
            let mut diagnostic = Diagnostic::error(
                codes::UNKNOWN_UNIT,
                format!("`{}` is not a unit cellc knows", unit.value),
                unit.span,
                "unknown unit",
            );
            diagnostic = match super::closest(&unit.value, names.iter().copied()) {
                Some(close) => diagnostic.with_help(format!(
                    "did you mean `{close}`? Units are {}",
                    names.join(", ")
                )),
                None if unit.value.len() == 1 => diagnostic.with_help(format!(
                    "units are {}; to multiply a parameter write `{}*{}`",
                    names.join(", "),
                    short(&q.number_text),
                    unit.value
                )),
                None => diagnostic.with_help(format!("units are {}", names.join(", "))),
            };
            self.push(diagnostic);
            return None;
        };
        let si = q.number * known.to_si;
        if si == 0.0 && q.number != 0.0 {
            self.push(underflow(q, what));
            return None;
        }
        if !si.is_finite() {
            self.push(Diagnostic::error(
                codes::BAD_NUMBER,
                format!("{what} is not a finite number"),
                q.span,
                "too large",
            ));
            return None;
        }
        Some((si, known.dimension))
    }

    /// A positive quantity (`> 0`).
    pub fn positive(&mut self, q: &Quantity, dimension: Dimension, what: &str) -> Option<f64> {
        let v = self.value(q, dimension, what)?;
        if v > 0.0 {
            return Some(v);
        }
        self.push(
            Diagnostic::error(
                codes::NON_POSITIVE,
                format!("{what} must be positive"),
                q.span,
                format!("{what} is {}", written(q)),
            )
            .with_help("write a value greater than zero"),
        );
        None
    }

    /// A non-negative quantity (`>= 0`).
    pub fn non_negative(&mut self, q: &Quantity, dimension: Dimension, what: &str) -> Option<f64> {
        let v = self.value(q, dimension, what)?;
        if v >= 0.0 {
            return Some(v);
        }
        self.push(
            Diagnostic::error(
                codes::NON_POSITIVE,
                format!("{what} must not be negative"),
                q.span,
                format!("{what} is {}", written(q)),
            )
            .with_help("write zero or a positive value"),
        );
        None
    }

    /// A probability in [0, 1].
    pub fn probability(&mut self, q: &Quantity, what: &str) -> Option<f64> {
        let v = self.value(q, Dimension::None, what)?;
        if (0.0..=1.0).contains(&v) {
            return Some(v);
        }
        self.push(
            Diagnostic::error(
                codes::PROBABILITY_RANGE,
                format!("{what} must lie in [0, 1]"),
                q.span,
                format!("{} is not a probability", short(&q.number_text)),
            )
            .with_help("a probability is a pure number from 0 to 1, for example `0.1`"),
        );
        None
    }

    /// A range `lo .. hi` of one dimension with `lo < hi` (or `lo <= hi`
    /// when `allow_equal`).
    pub fn range(
        &mut self,
        r: &ast::Range,
        dimension: Dimension,
        what: &str,
        allow_equal: bool,
    ) -> Option<(f64, f64)> {
        let lo = self.value(&r.lo, dimension, &format!("the lower end of {what}"));
        let hi = self.value(&r.hi, dimension, &format!("the upper end of {what}"));
        let (lo, hi) = (lo?, hi?);
        if lo < hi || (allow_equal && lo == hi) {
            return Some((lo, hi));
        }
        self.push(
            Diagnostic::error(
                codes::RANGE_ORDER,
                format!("{what} is empty: its minimum is not below its maximum"),
                r.hi.span,
                format!("{} is not above {}", written(&r.hi), written(&r.lo)),
            )
            .with_secondary(r.lo.span, "the minimum")
            .with_help("write the smaller value first: `min .. max`"),
        );
        None
    }

    /// A point: a tuple of three lengths.
    pub fn point(&mut self, t: &Tuple, what: &str) -> Option<Vec3> {
        let v = self.tuple(t, Dimension::Length, what, &[3])?;
        Some([v[0], v[1], v[2]])
    }

    /// A tuple of `allowed` lengths of one dimension.
    pub fn tuple(
        &mut self,
        t: &Tuple,
        dimension: Dimension,
        what: &str,
        allowed: &[usize],
    ) -> Option<Vec<f64>> {
        if !allowed.contains(&t.items.len()) {
            let counts: Vec<String> = allowed.iter().map(|n| n.to_string()).collect();
            self.push(
                Diagnostic::error(
                    codes::BAD_VECTOR,
                    format!(
                        "{what} needs {} coordinates, not {}",
                        counts.join(" or "),
                        t.items.len()
                    ),
                    t.span,
                    "wrong number of coordinates",
                )
                .with_help("write `(x, y, z)`"),
            );
            return None;
        }
        let values: Vec<Option<f64>> = t
            .items
            .iter()
            .map(|q| self.value(q, dimension, &format!("a coordinate of {what}")))
            .collect();
        values.into_iter().collect()
    }

    /// A direction as a unit vector. Vectors are pure numbers: `(0, 0, 1)`.
    pub fn direction(&mut self, d: &ast::Direction, what: &str) -> Option<Vec3> {
        match d {
            ast::Direction::Axis { negative, axis, .. } => {
                let mut v = [0.0; 3];
                v[axis_index(*axis)] = if *negative { -1.0 } else { 1.0 };
                Some(v)
            }
            ast::Direction::Vector(t) => {
                let v = self.tuple(t, Dimension::None, what, &[3])?;
                let v = [v[0], v[1], v[2]];
                match normalise(v) {
                    Some(u) => Some(u),
                    None => {
                        self.push(
                            Diagnostic::error(
                                codes::BAD_VECTOR,
                                format!("{what} has no direction"),
                                t.span,
                                "zero or not finite",
                            )
                            .with_help(
                                "give a non-zero vector, for example `(0, 0, 1)` or the axis `z`",
                            ),
                        );
                        None
                    }
                }
            }
        }
    }

    /// A whole number in `1..=max`.
    pub fn count(&mut self, n: &ast::Spanned<String>, max: u64, what: &str) -> Option<u64> {
        match n.value.parse::<u64>() {
            Ok(v) if (1..=max).contains(&v) => Some(v),
            Ok(0) => {
                self.push(
                    Diagnostic::error(
                        codes::NON_POSITIVE,
                        format!("{what} must be at least 1"),
                        n.span,
                        "zero",
                    )
                    .with_help("write a whole number of at least 1"),
                );
                None
            }
            _ => {
                self.push(
                    Diagnostic::error(
                        codes::BAD_NUMBER,
                        format!("{what} must be a whole number from 1 to {max}"),
                        n.span,
                        "out of range",
                    )
                    .with_help(format!("write a whole number from 1 to {max}")),
                );
                None
            }
        }
    }
}

/// True when `text` names a non-zero number that 64-bit floating point
/// reads as zero (`1e-400`): its digits before the exponent are not all 0.
fn underflows(text: &str, value: f64) -> bool {
    let mantissa = text.split(['e', 'E']).next().unwrap_or("");
    value == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c))
}

fn underflow(q: &Quantity, what: &str) -> Diagnostic {
    Diagnostic::error(
        codes::BAD_NUMBER,
        format!(
            "{what} `{}` is too small for 64-bit floating point: it would read as 0",
            written(q)
        ),
        q.span,
        "underflows to zero",
    )
    .with_help("cellc reads 64-bit floating-point numbers, which stop near 1e-308; write a larger value or a larger unit")
}

/// The quantity as the user wrote it, for labels.
pub fn written(q: &Quantity) -> String {
    match &q.unit {
        Some(u) => format!("{} {}", short(&q.number_text), u.value),
        None => short(&q.number_text),
    }
}

/// A number's text for a message: at most 24 characters.
pub fn short(text: &str) -> String {
    if text.chars().count() <= 24 {
        text.to_string()
    } else {
        format!("{}...", text.chars().take(21).collect::<String>())
    }
}

pub fn axis_index(axis: ast::Axis) -> usize {
    match axis {
        ast::Axis::X => 0,
        ast::Axis::Y => 1,
        ast::Axis::Z => 2,
    }
}

/// The unit vector of `v`, or `None` for a zero or non-finite vector.
pub fn normalise(v: Vec3) -> Option<Vec3> {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (n.is_finite() && n > 1e-12).then(|| [v[0] / n, v[1] / n, v[2] / n])
}

pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Rotation matrices about the principal axes and their composition in the
/// order written (each about the rotated frame's own axis: `R1 * R2 * ...`).
pub fn rotation_matrix(rotations: &[(ast::Axis, f64)]) -> crate::ir::Mat3 {
    let mut m = crate::ir::IDENTITY;
    for &(axis, angle) in rotations {
        let (s, c) = angle.sin_cos();
        let r = match axis {
            ast::Axis::X => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
            ast::Axis::Y => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
            ast::Axis::Z => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
        };
        let mut out = [[0.0; 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = (0..3).map(|k| m[i][k] * r[k][j]).sum();
            }
        }
        m = out;
    }
    m
}
