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

pub(crate) const FORMAT: &str = "cellc-solve-checkpoint-1";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub format: String,
    /// FNV-1a of the problem and the search-shaping options, in hex.
    pub fingerprint: String,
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

    /// Iterations done when the checkpoint was written.
    pub fn iterations(&self) -> usize {
        self.state.iterations
    }

    /// Distinct evaluations done when the checkpoint was written.
    pub fn evaluations(&self) -> usize {
        self.state.evaluations
    }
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
