//! Stage 5 (solve): checkpoints. The whole search state after an iteration
//! (cache, counters, history, the incumbent, mesh and trust radius of the
//! current start) as JSON, with a fingerprint of the problem and of the
//! options that shape the search, so that a checkpoint is never resumed on
//! another problem. Floats round-trip exactly (serde_json's
//! `float_roundtrip`), which is what makes a resumed run continue exactly as
//! the uninterrupted one.

use super::engine::State;
use super::{Options, Polling, Problem};
use serde::{Deserialize, Serialize};

pub(crate) const FORMAT: &str = "cellc-solve-checkpoint-3";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub format: String,
    /// FNV-1a of the problem and the search-shaping options, in hex.
    pub fingerprint: String,
    /// The objective's context when the checkpoint was written.
    pub context: Vec<super::ContextEntry>,
    pub(crate) state: State,
}

impl Checkpoint {
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    pub fn from_json(text: &str) -> Result<Self, String> {
        let checkpoint: Checkpoint =
            serde_json::from_str(text).map_err(|e| format!("not a cellc checkpoint: {e}"))?;
        if checkpoint.format != FORMAT {
            return Err(format!(
                "checkpoint format `{}`, expected `{FORMAT}`",
                checkpoint.format
            ));
        }
        Ok(checkpoint)
    }

    /// Whether this checkpoint can be resumed on `problem` with `options`
    /// (the check `resume` makes first, available before anything costly
    /// is prepared): the error names every difference.
    pub fn check_resumable(
        &self,
        problem: &Problem,
        options: &Options,
    ) -> Result<(), super::SolveError> {
        match mismatch(self, &fingerprint(problem, options), options) {
            Some(why) => Err(super::SolveError::CheckpointMismatch(why)),
            None => Ok(()),
        }
    }

    /// Iterations done when the checkpoint was written.
    pub fn iterations(&self) -> usize {
        self.state.iterations
    }

    /// Distinct evaluations done when the checkpoint was written.
    pub fn evaluations(&self) -> usize {
        self.state.evaluations
    }
}

/// Why a checkpoint cannot be resumed with these options and this problem:
/// every context entry that differs, with both values, or the problem and
/// search options when only they differ. `None` when it can.
pub(crate) fn mismatch(
    checkpoint: &Checkpoint,
    fingerprint: &str,
    options: &Options,
) -> Option<String> {
    let mut differences = Vec::new();
    for now in &options.context {
        match checkpoint.context.iter().find(|c| c.what == now.what) {
            Some(then) if then.value == now.value => {}
            Some(then) => differences.push(format!(
                "the {} changed ({} in the checkpoint, {} now)",
                now.what, then.value, now.value
            )),
            None => differences.push(format!(
                "the {} is not in the checkpoint ({} now)",
                now.what, now.value
            )),
        }
    }
    for then in &checkpoint.context {
        if !options.context.iter().any(|c| c.what == then.what) {
            differences.push(format!(
                "the {} is in the checkpoint ({}) but not given now",
                then.what, then.value
            ));
        }
    }
    if differences.is_empty() && checkpoint.fingerprint != fingerprint {
        differences.push(
            "the parameters' bounds, the start, the constraints or the search options (polling, starts, seed, initial mesh, model search, projection of the start, the global phase, coarse-to-fine) differ".to_string(),
        );
    }
    (!differences.is_empty()).then(|| differences.join("; "))
}

/// A digest of `text` (FNV-1a, 64 bits, in hex), for context entries too
/// large to store whole.
pub fn digest(text: &str) -> String {
    let mut hash = Fnv::default();
    hash.text(text);
    format!("{:016x}", hash.0)
}

/// The fingerprint of a problem and of the options a checkpoint must share
/// with the run that resumes it (the budget and the tolerance may change).
pub(crate) fn fingerprint(problem: &Problem, options: &Options) -> String {
    let mut hash = Fnv::default();
    hash.text(FORMAT);
    hash.number(problem.dim() as u64);
    for values in [&problem.lower, &problem.upper, &problem.start] {
        values.iter().for_each(|v| hash.float(*v));
    }
    for (tag, rows) in [
        (1, &problem.polytope.inequalities),
        (2, &problem.polytope.equalities),
    ] {
        hash.number(tag);
        hash.number(rows.len() as u64);
        for row in rows.iter() {
            row.coeffs.iter().for_each(|v| hash.float(*v));
            hash.float(row.rhs);
        }
    }
    hash.float(options.initial_mesh);
    match options.polling {
        Polling::Complete => hash.number(0),
        Polling::Opportunistic { batch } => {
            hash.number(1);
            hash.number(batch as u64)
        }
    }
    hash.number(options.model_search as u64);
    hash.number(options.starts as u64);
    hash.number(options.seed);
    hash.number(options.project_start as u64);
    match options.global {
        None => hash.number(0),
        Some(global) => {
            // Not the sample size: its default follows the budget, which
            // may change on resume; the sample itself is in the state.
            hash.number(1);
            hash.float(global.distinct);
            hash.float(global.basin_radius);
        }
    }
    match options.refine {
        None => hash.number(0),
        Some(refine) => {
            // Not the switch mesh: its default follows the tolerance, which
            // may change on resume; the state keeps the one in force.
            hash.number(1);
            hash.number(refine.finalists as u64);
        }
    }
    for entry in &options.context {
        hash.text(&entry.what);
        hash.text(&entry.value);
    }
    format!("{:016x}", hash.0)
}

struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn bytes(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn number(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn float(&mut self, v: f64) {
        self.number(v.to_bits());
    }
    fn text(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
}
