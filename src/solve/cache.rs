//! Stage 5 (solve): the cache of evaluated points, so that no placement is
//! evaluated twice. Points are kept in insertion order (the model step reads
//! them, the checkpoint stores them); a hash map from quantised coordinates
//! answers lookups. Two points closer than 1e-12 in scaled units are the
//! same placement.

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

const QUANTUM: f64 = 1e-12;

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub(crate) struct Cache {
    /// Reduced scaled coordinates of each evaluated point.
    pub points: Vec<Vec<f64>>,
    /// Its value; `None` when the objective failed.
    pub values: Vec<Option<f64>>,
    #[serde(skip)]
    index: HashMap<Vec<i64>, usize>,
}

impl Cache {
    pub fn key(y: &[f64]) -> Vec<i64> {
        y.iter().map(|v| (v / QUANTUM).round() as i64).collect()
    }

    pub fn lookup(&self, key: &[i64]) -> Option<usize> {
        self.index.get(key).copied()
    }

    pub fn insert(&mut self, y: Vec<f64>, value: Option<f64>) -> usize {
        let key = Self::key(&y);
        let position = self.points.len();
        self.points.push(y);
        self.values.push(value);
        self.index.insert(key, position);
        position
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Rebuilds the lookup map after deserialisation.
    pub fn rebuild_index(&mut self) {
        self.index = self
            .points
            .iter()
            .enumerate()
            .map(|(i, y)| (Self::key(y), i))
            .collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearby_points_share_a_key_and_the_index_survives_serde() {
        let mut cache = Cache::default();
        cache.insert(vec![0.25, 0.5], Some(1.0));
        cache.insert(vec![0.5, 0.5], None);
        assert_eq!(cache.lookup(&Cache::key(&[0.25 + 1e-15, 0.5])), Some(0));
        assert_eq!(cache.lookup(&Cache::key(&[0.25 + 1e-9, 0.5])), None);
        let mut back: Cache =
            serde_json::from_str(&serde_json::to_string(&cache).unwrap()).unwrap();
        assert_eq!(back.lookup(&Cache::key(&[0.5, 0.5])), None);
        back.rebuild_index();
        assert_eq!(back.lookup(&Cache::key(&[0.5, 0.5])), Some(1));
        assert_eq!(back.len(), 2);
    }
}
