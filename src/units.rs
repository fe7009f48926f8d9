//! Units of the `.cell` language: lengths (mm, cm, m), angles (deg, rad)
//! and times (ms, s),
//! converted to SI. Shared by the checker and by command-line overrides such
//! as `--cell-size 6cm`.

use crate::ir::Dimension;

/// A unit the language knows, with its dimension and its factor to SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub dimension: Dimension,
    pub to_si: f64,
}

pub const UNITS: &[Unit] = &[
    Unit {
        name: "mm",
        dimension: Dimension::Length,
        to_si: 1e-3,
    },
    Unit {
        name: "cm",
        dimension: Dimension::Length,
        to_si: 1e-2,
    },
    Unit {
        name: "m",
        dimension: Dimension::Length,
        to_si: 1.0,
    },
    Unit {
        name: "deg",
        dimension: Dimension::Angle,
        to_si: std::f64::consts::PI / 180.0,
    },
    Unit {
        name: "rad",
        dimension: Dimension::Angle,
        to_si: 1.0,
    },
    Unit {
        name: "ms",
        dimension: Dimension::Time,
        to_si: 1e-3,
    },
    Unit {
        name: "s",
        dimension: Dimension::Time,
        to_si: 1.0,
    },
];

/// Looks a unit up by its name.
pub fn unit(name: &str) -> Option<Unit> {
    UNITS.iter().copied().find(|u| u.name == name)
}

/// The unit suggested when a bare number stands where a quantity of this
/// dimension is expected.
pub fn suggested_unit(dimension: Dimension) -> &'static str {
    match dimension {
        Dimension::Length => "cm",
        Dimension::Angle => "deg",
        Dimension::Time => "ms",
        Dimension::None => "",
    }
}

/// Parses a quantity written on a command line, such as `6cm`, `6 cm`,
/// `0.06m` or `45deg`, into SI. A bare number is accepted only for
/// dimensionless quantities.
pub fn parse_quantity(text: &str, dimension: Dimension) -> Result<f64, String> {
    let text = text.trim();
    let split = number_len(text);
    let (number, unit_name) = (text[..split].trim(), text[split..].trim());
    let value: f64 = number
        .parse()
        .map_err(|_| format!("`{text}` is not a number followed by a unit"))?;
    if !value.is_finite() {
        return Err(format!("`{text}` is not a finite number"));
    }
    let mantissa = number.split(['e', 'E']).next().unwrap_or("");
    let underflow = |v: f64| v == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c));
    if underflow(value) || underflow(value * unit(unit_name).map_or(1.0, |u| u.to_si)) {
        return Err(format!(
            "`{text}` is too small for 64-bit floating point: it would read as 0"
        ));
    }
    if unit_name.is_empty() {
        return if dimension == Dimension::None {
            Ok(value)
        } else {
            Err(format!(
                "`{text}` needs a unit, for example `{value}{}`",
                suggested_unit(dimension)
            ))
        };
    }
    match unit(unit_name) {
        Some(u) if u.dimension == dimension => Ok(value * u.to_si),
        Some(u) => Err(format!(
            "`{text}`: the unit `{}` is {}, but {} is expected",
            u.name,
            dimension_name(u.dimension),
            dimension_name(dimension)
        )),
        None => Err(format!(
            "`{unit_name}` is not a unit cellc knows (mm, cm, m, deg, rad)"
        )),
    }
}

/// The length of the number at the start of `text`: a sign, digits, a
/// decimal point, and an exponent when `e` is followed by digits (so `1e-3`
/// is a number, `1em` is 1 and the unit `em`).
fn number_len(text: &str) -> usize {
    let b = text.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = usize::from(matches!(b.first(), Some(b'+' | b'-')));
    i = digits(i);
    if b.get(i) == Some(&b'.') {
        i = digits(i + 1);
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        if b.get(j).is_some_and(u8::is_ascii_digit) {
            i = digits(j);
        }
    }
    i
}

pub fn dimension_name(dimension: Dimension) -> &'static str {
    match dimension {
        Dimension::None => "a pure number",
        Dimension::Length => "a length",
        Dimension::Angle => "an angle",
        Dimension::Time => "a time",
    }
}

/// The SI unit of a dimension: `m`, `rad`, `s`, or `""` for a pure number.
pub fn si_symbol(dimension: Dimension) -> &'static str {
    match dimension {
        Dimension::None => "",
        Dimension::Length => "m",
        Dimension::Angle => "rad",
        Dimension::Time => "s",
    }
}

/// Converts an SI value back to a display unit (`""` = none).
pub fn from_si(value: f64, unit_name: &str) -> f64 {
    unit(unit_name).map_or(value, |u| value / u.to_si)
}

/// An SI value for people: converted to `unit_name` and written with it
/// (`8 cm`, `0.25`, `1.5e-6 cm`): up to 4 decimals, or 4 significant
/// digits in scientific notation when that would hide the value.
pub fn show(value_si: f64, unit_name: &str) -> String {
    let v = from_si(value_si, unit_name);
    let text = if v == 0.0 || (1e-3..1e7).contains(&v.abs()) {
        let fixed = format!("{v:.4}");
        fixed
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.3e}")
    };
    if unit_name.is_empty() {
        text
    } else {
        format!("{text} {unit_name}")
    }
}

/// A point or vector for messages: `(1.5, -0.25, 0)`, three decimals at
/// most, trailing zeros and a negative zero dropped.
pub fn show_point(p: [f64; 3]) -> String {
    let each: Vec<String> = p
        .iter()
        .map(|&x| {
            let text = format!("{x:.3}");
            let text = text.trim_end_matches('0').trim_end_matches('.');
            if text == "-0" {
                "0".to_string()
            } else {
                text.to_string()
            }
        })
        .collect();
    format!("({})", each.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lengths_and_angles() {
        assert!((parse_quantity("6cm", Dimension::Length).unwrap() - 0.06).abs() < 1e-15);
        assert!((parse_quantity("6 cm", Dimension::Length).unwrap() - 0.06).abs() < 1e-15);
        assert!(
            (parse_quantity("180deg", Dimension::Angle).unwrap() - std::f64::consts::PI).abs()
                < 1e-15
        );
        assert_eq!(parse_quantity("0.5", Dimension::None).unwrap(), 0.5);
        assert_eq!(parse_quantity("1e-3", Dimension::None).unwrap(), 1e-3);
        assert!((parse_quantity("-2.5E1 cm", Dimension::Length).unwrap() + 0.25).abs() < 1e-15);
        assert!(parse_quantity("1em", Dimension::Length).is_err());
    }

    #[test]
    fn shows_values_in_their_unit() {
        assert_eq!(show(0.08, "cm"), "8 cm");
        assert_eq!(show(0.25, ""), "0.25");
        assert_eq!(show(1.5e-8, "cm"), "1.500e-6 cm");
        assert_eq!(show(std::f64::consts::PI / 2.0, "deg"), "90 deg");
        assert_eq!(show(0.0, "m"), "0 m");
    }

    #[test]
    fn rejects_missing_or_wrong_units() {
        assert!(
            parse_quantity("6", Dimension::Length)
                .unwrap_err()
                .contains("needs a unit")
        );
        assert!(
            parse_quantity("6deg", Dimension::Length)
                .unwrap_err()
                .contains("an angle")
        );
        assert!(parse_quantity("6 furlong", Dimension::Length).is_err());
        assert!(parse_quantity("cm", Dimension::Length).is_err());
        assert!(
            parse_quantity("1e-400", Dimension::None)
                .unwrap_err()
                .contains("would read as 0")
        );
        assert!(parse_quantity("1e-322mm", Dimension::Length).is_err());
        assert_eq!(parse_quantity("0.0e-5", Dimension::None).unwrap(), 0.0);
    }
}
