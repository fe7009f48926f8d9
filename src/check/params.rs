//! Stage 2: placement parameters, affine expressions over them, and linear
//! constraints -> IR (`A s <= b` rows, `>=` negated, `==` kept).

use super::values::written;
use super::{Checker, ParamSpans, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, Affine, Dimension, Span};
use crate::syntax::ast::{self, Comparison, Term};
use crate::units::{dimension_name, suggested_unit};

impl Checker {
    /// Declares every parameter (before anything refers to them, so that
    /// order in the file does not matter).
    pub(super) fn declare_params(&mut self, items: &[&ast::Param]) {
        for p in items {
            if self.param_index.contains_key(&p.name.value) {
                continue; // reported as a duplicate
            }
            let errors_before = self.diagnostics.len();
            let Some(param) = self.param(p) else {
                // Its bounds are wrong (reported): its uses are not unknown.
                self.poisoned_params.insert(p.name.value.clone());
                continue;
            };
            self.param_index
                .insert(p.name.value.clone(), self.params.len());
            self.param_spans.push(ParamSpans {
                name: p.name.span,
                lower: p.range.lo.span,
                upper: p.range.hi.span,
                start: p.start.as_ref().map(|s| s.span),
                // A reported start was replaced by the lower bound.
                start_ok: self.diagnostics.len() == errors_before,
            });
            self.params.push(param);
            self.param_used.push(false);
        }
    }

    fn param(&mut self, p: &ast::Param) -> Option<ir::Param> {
        let what = format!("the bounds of `{}`", p.name.value);
        let (lo, lo_dim) = self.any_value(&p.range.lo, &what)?;
        let (hi, hi_dim) = self.any_value(&p.range.hi, &what)?;
        // The dimension is the bounds' dimension; a bare number beside a
        // length is a missing unit, not a pure number.
        let dimension = if lo_dim == Dimension::None {
            hi_dim
        } else {
            lo_dim
        };
        let lower = self.value(&p.range.lo, dimension, &what)?;
        let upper = self.value(&p.range.hi, dimension, &what)?;
        let _ = (lo, hi);
        if lower > upper {
            self.push(
                Diagnostic::error(
                    codes::RANGE_ORDER,
                    format!("the bounds of `{}` are empty", p.name.value),
                    p.range.hi.span,
                    format!("{} is below {}", written(&p.range.hi), written(&p.range.lo)),
                )
                .with_secondary(p.range.lo.span, "the lower bound")
                .with_help("write the lower bound first: `param NAME in LOW .. HIGH`"),
            );
            return None;
        }
        let start = match &p.start {
            None => lower,
            Some(q) => {
                let what = format!("the start value of `{}`", p.name.value);
                match self.value(q, dimension, &what) {
                    Some(s) if s < lower || s > upper => {
                        self.start_out_of_bounds(p, q, s, lower, upper);
                        lower
                    }
                    Some(s) => s,
                    // Reported; the parameter is still declared, so that its
                    // uses do not report it as unknown.
                    None => lower,
                }
            }
        };
        let display_unit = p
            .range
            .lo
            .unit
            .as_ref()
            .or(p.range.hi.unit.as_ref())
            .map_or(String::new(), |u| u.value.clone());
        Some(ir::Param {
            name: p.name.value.clone(),
            dimension,
            lower,
            upper,
            start,
            display_unit,
            span: Some(p.span),
        })
    }

    fn start_out_of_bounds(
        &mut self,
        p: &ast::Param,
        q: &ast::Quantity,
        s: f64,
        lower: f64,
        upper: f64,
    ) {
        let unit = p
            .range
            .lo
            .unit
            .as_ref()
            .map_or(String::new(), |u| u.value.clone());
        let by = if s < lower { lower - s } else { s - upper };
        let label = if s < lower {
            format!("{} below the lower bound", fmt_in(by, &unit))
        } else {
            format!("{} above the upper bound", fmt_in(by, &unit))
        };
        self.push(
            Diagnostic::error(
                codes::START_OUT_OF_BOUNDS,
                format!(
                    "the start value of `{}` lies outside its bounds",
                    p.name.value
                ),
                q.span,
                label,
            )
            .with_secondary(p.range.span, "the bounds")
            .with_help(format!(
                "choose a start from {} to {}",
                written(&p.range.lo),
                written(&p.range.hi)
            )),
        );
    }

    /// Resolves a parameter name, marking it used; reports undeclared ones.
    fn lookup_param(&mut self, name: &ast::Spanned<String>) -> Option<usize> {
        if let Some(&i) = self.param_index.get(&name.value) {
            self.param_used[i] = true;
            return Some(i);
        }
        if self.poisoned_params.contains(&name.value) {
            return None;
        }
        let names: Vec<&str> = self.params.iter().map(|p| p.name.as_str()).collect();
        let help = super::did_you_mean(&name.value, names.iter().copied()).unwrap_or_else(|| {
            format!(
                "declare it: `param {} in LOW .. HIGH start VALUE`",
                name.value
            )
        });
        self.push(
            Diagnostic::error(
                codes::UNKNOWN_PARAM,
                format!("no parameter `{}` is declared", name.value),
                name.span,
                "not declared",
            )
            .with_help(help),
        );
        None
    }

    /// An affine expression whose every term has `dimension`.
    pub(super) fn affine(
        &mut self,
        e: &ast::Expr,
        dimension: Dimension,
        what: &str,
    ) -> Option<Affine> {
        let mut out = Affine::default();
        let mut ok = true;
        for (sign, term) in &e.terms {
            match self.term(term, Some(dimension), what, false) {
                Some(TermValue::Constant(c)) => out.constant += sign * c,
                Some(TermValue::Param(i, c)) => add_term(&mut out, i, sign * c),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    /// One term; `dimension` `None` means "any" (the first parameter
    /// decides). In a constraint a bare `0` fits every dimension.
    fn term(
        &mut self,
        term: &Term,
        dimension: Option<Dimension>,
        what: &str,
        zero_fits: bool,
    ) -> Option<TermValue> {
        match term {
            Term::Constant(q) => {
                if zero_fits && q.unit.is_none() && q.number == 0.0 {
                    return Some(TermValue::Constant(0.0));
                }
                match dimension {
                    Some(d) => self.value(q, d, what).map(TermValue::Constant),
                    None => self.any_value(q, what).map(|(v, _)| TermValue::Constant(v)),
                }
            }
            Term::Param(name) | Term::Scaled { name, .. } => {
                let coef = match term {
                    Term::Scaled { coef, .. } => {
                        if !coef.number.is_finite() {
                            return self
                                .value(coef, Dimension::None, "a coefficient")
                                .map(TermValue::Constant);
                        }
                        coef.number
                    }
                    _ => 1.0,
                };
                let i = self.lookup_param(name)?;
                let found = self.params[i].dimension;
                if let Some(d) = dimension
                    && d != found
                {
                    self.push(
                        Diagnostic::error(
                            codes::WRONG_UNIT,
                            format!(
                                "{what} must be {}, but `{}` is {}",
                                dimension_name(d),
                                name.value,
                                dimension_name(found)
                            ),
                            name.span,
                            format!("{} expected", dimension_name(d)),
                        )
                        .with_secondary(self.param_spans[i].name, "declared here")
                        .with_help(format!(
                            "declare `{}` with bounds in {}",
                            name.value,
                            unit_hint(d)
                        )),
                    );
                    return None;
                }
                Some(TermValue::Param(i, coef))
            }
        }
    }

    pub(super) fn constraint(&mut self, c: &ast::Constraint) -> Option<ir::Constraint> {
        // The constraint's dimension is that of its first parameter.
        let mut dimension = None;
        for (_, term) in c.lhs.terms.iter().chain(&c.rhs.terms) {
            if let Term::Param(n) | Term::Scaled { name: n, .. } = term
                && let Some(&i) = self.param_index.get(&n.value)
            {
                dimension = Some(self.params[i].dimension);
                break;
            }
        }
        let any_param = c
            .lhs
            .terms
            .iter()
            .chain(&c.rhs.terms)
            .any(|(_, t)| !matches!(t, Term::Constant(_)));
        if !any_param {
            self.push(
                Diagnostic::error(
                    codes::CONSTANT_CONSTRAINT,
                    "this constraint mentions no parameter",
                    c.span,
                    "always true or always false",
                )
                .with_help(
                    "a constraint limits parameters, for example `constraint s_d - s_p <= 0.9`",
                ),
            );
            return None;
        }
        let n = self.params.len();
        let mut coeffs = vec![0.0; n];
        let mut constant = 0.0; // of lhs - rhs
        let mut ok = true;
        let what = "every term of this constraint";
        for (side, expr) in [(1.0, &c.lhs), (-1.0, &c.rhs)] {
            for (sign, term) in &expr.terms {
                match self.term(term, dimension, what, true) {
                    Some(TermValue::Constant(v)) => constant += side * sign * v,
                    Some(TermValue::Param(i, coef)) => coeffs[i] += side * sign * coef,
                    None => ok = false,
                }
            }
        }
        if !ok {
            return None;
        }
        let (coeffs, rhs, kind) = match c.cmp {
            Comparison::LessEq => (coeffs, -constant, ir::ConstraintKind::LessEq),
            Comparison::GreaterEq => (
                coeffs.iter().map(|a| -a).collect(),
                constant,
                ir::ConstraintKind::LessEq,
            ),
            Comparison::Equal => (coeffs, -constant, ir::ConstraintKind::Equal),
        };
        if coeffs.iter().all(|&a| a == 0.0) {
            self.push(
                Diagnostic::error(
                    codes::CONSTANT_CONSTRAINT,
                    "the parameters of this constraint cancel out",
                    c.span,
                    "no parameter is left",
                )
                .with_help("check the signs and coefficients"),
            );
            return None;
        }
        Some(ir::Constraint {
            coeffs,
            rhs,
            kind,
            text: c.text.clone(),
            span: Some(c.span),
        })
    }

    pub(super) fn report_unused_params(&mut self) {
        if self.had_parse_errors {
            // The use may sit in an item that did not parse.
            return;
        }
        for i in 0..self.params.len() {
            if !self.param_used[i] {
                let name = self.params[i].name.clone();
                self.push(
                    Diagnostic::warning(
                        codes::UNUSED_PARAM,
                        format!("parameter `{name}` is never used"),
                        self.param_spans[i].name,
                        "declared here",
                    )
                    .with_help("use it in a sensor mount or orientation, or remove it"),
                );
            }
        }
    }

    /// The span of a polytope row (a constraint, or a parameter bound).
    pub(super) fn row_span(
        &self,
        scenario: &ir::Scenario,
        origin: crate::polytope::RowOrigin,
    ) -> (Span, String) {
        use crate::polytope::RowOrigin;
        match origin {
            RowOrigin::Constraint(i) => {
                let c = &scenario.constraints[i];
                (c.span.unwrap_or_default(), format!("`{}`", c.text))
            }
            RowOrigin::Lower(i) => (
                self.param_spans[i].lower,
                format!("the lower bound of `{}`", self.params[i].name),
            ),
            RowOrigin::Upper(i) => (
                self.param_spans[i].upper,
                format!("the upper bound of `{}`", self.params[i].name),
            ),
        }
    }
}

enum TermValue {
    Constant(f64),
    Param(usize, f64),
}

fn add_term(affine: &mut Affine, index: usize, coef: f64) {
    match affine.terms.iter_mut().find(|t| t.0 == index) {
        Some(t) => t.1 += coef,
        None => affine.terms.push((index, coef)),
    }
}

fn unit_hint(d: Dimension) -> String {
    match d {
        Dimension::None => "pure numbers (no unit)".to_string(),
        _ => format!(
            "{} (for example `{}`)",
            dimension_name(d),
            suggested_unit(d)
        ),
    }
}

/// `value` (SI) in `unit`, formatted compactly.
pub(super) fn fmt_in(value: f64, unit: &str) -> String {
    let v = crate::units::from_si(value, unit);
    let text = format!("{:.4}", v);
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if unit.is_empty() {
        text.to_string()
    } else {
        format!("{text} {unit}")
    }
}
