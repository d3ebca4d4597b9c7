//! Filament polygons: labels and detections alike as closed rings in face coordinates.

use crate::document::{FilamentRecord, ScanFilaments};
use crate::eval::error::EvalError;
use serde::{Deserialize, Serialize};

/// One filament as a closed ring of [u, v] vertices (metres, the closing edge implied). Labels
/// drawn in CVAT are general polygons, so evaluation works on rings rather than on the
/// lower/upper polylines of [`FilamentRecord`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilamentPolygon {
    /// 1-based, bottom first, as in `filaments.json`.
    pub index: u32,
    pub ring: Vec<[f64; 2]>,
}

/// The filaments of one scan, labelled or detected, and the face extent if known.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PolygonSet {
    /// Face extent (u, v) in metres; `None` for labels made without the face.
    pub size: Option<[f64; 2]>,
    pub polygons: Vec<FilamentPolygon>,
}

impl From<&FilamentRecord> for FilamentPolygon {
    /// Walks the lower edge left to right, then the upper edge back.
    fn from(r: &FilamentRecord) -> Self {
        Self { index: r.index, ring: r.lower.iter().chain(r.upper.iter().rev()).copied().collect() }
    }
}

impl From<&ScanFilaments> for PolygonSet {
    fn from(s: &ScanFilaments) -> Self {
        Self { size: s.face.size, polygons: s.filaments.iter().map(FilamentPolygon::from).collect() }
    }
}

impl FilamentPolygon {
    /// Edges (a, b) of the ring, the closing edge included.
    pub fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        let n = self.ring.len();
        (0..n).map(move |i| (self.ring[i], self.ring[(i + 1) % n]))
    }

    /// Mean vertex height: orders labels that carry no index.
    pub fn mean_v(&self) -> f64 {
        if self.ring.is_empty() {
            return 0.0;
        }
        self.ring.iter().map(|p| p[1]).sum::<f64>() / self.ring.len() as f64
    }

    /// [u_min, v_min, u_max, v_max], or `None` for an empty ring.
    pub fn bbox(&self) -> Option<[f64; 4]> {
        let first = self.ring.first()?;
        let init = [first[0], first[1], first[0], first[1]];
        Some(self.ring.iter().fold(init, |b, p| [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]))
    }

    /// A ring that encloses nothing or holds NaN would make every measure meaningless.
    pub fn validate(&self) -> Result<(), EvalError> {
        if self.ring.len() < 3 {
            return Err(EvalError::TooFewVertices { index: self.index, count: self.ring.len() });
        }
        match self.ring.iter().find(|p| !(p[0].is_finite() && p[1].is_finite())) {
            Some(p) => Err(EvalError::NonFiniteVertex { index: self.index, vertex: *p }),
            None => Ok(()),
        }
    }

    /// Splits the ring at its leftmost and rightmost vertices into a lower and an upper chain,
    /// both left to right, so labels drawn as polygons can be written as `filaments.json`.
    /// Exact for rings built from a record; for rings whose chains are not monotone in u the
    /// chains are returned as drawn.
    pub fn to_record(&self) -> FilamentRecord {
        let key = |i: &usize| (self.ring[*i][0], self.ring[*i][1]);
        let n = self.ring.len();
        let left = (0..n).min_by(|a, b| key(a).partial_cmp(&key(b)).unwrap_or(std::cmp::Ordering::Equal));
        let right = (0..n).max_by(|a, b| {
            let (ka, kb) = ((key(a).0, -key(a).1), (key(b).0, -key(b).1));
            ka.partial_cmp(&kb).unwrap_or(std::cmp::Ordering::Equal)
        });
        let (Some(left), Some(right)) = (left, right) else {
            return FilamentRecord::geometry(self.index, Vec::new(), Vec::new());
        };
        let walk = |from: usize, to: usize| {
            let len = (to + n - from) % n + 1;
            (0..len).map(|k| self.ring[(from + k) % n]).collect::<Vec<_>>()
        };
        let forward = trim_vertical_ends(walk(left, right));
        let mut back = walk(right, left);
        back.reverse();
        let back = trim_vertical_ends(back);
        let mean = |c: &[[f64; 2]]| c.iter().map(|p| p[1]).sum::<f64>() / c.len().max(1) as f64;
        let (lower, upper) = if mean(&forward) <= mean(&back) { (forward, back) } else { (back, forward) };
        FilamentRecord::geometry(self.index, lower, upper)
    }
}

/// Drops chain ends that only run up or down the ring's left or right side, so that a chain
/// describes the filament edge as a function of u.
fn trim_vertical_ends(mut chain: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    while chain.len() > 2 && chain[0][0] == chain[1][0] {
        chain.remove(0);
    }
    while chain.len() > 2 && chain[chain.len() - 1][0] == chain[chain.len() - 2][0] {
        chain.pop();
    }
    chain
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn record() -> FilamentRecord {
        FilamentRecord::geometry(
            2,
            vec![[0.0, 0.1], [0.2, 0.11], [0.4, 0.1]],
            vec![[0.0, 0.16], [0.2, 0.17], [0.4, 0.16]],
        )
    }

    #[test]
    fn ring_is_lower_then_upper_reversed() {
        let p = FilamentPolygon::from(&record());
        assert_eq!(p.ring, vec![[0.0, 0.1], [0.2, 0.11], [0.4, 0.1], [0.4, 0.16], [0.2, 0.17], [0.0, 0.16]]);
        assert_eq!(p.bbox(), Some([0.0, 0.1, 0.4, 0.17]));
        assert!((p.mean_v() - 0.8 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn record_round_trips_through_ring() {
        let r = record();
        let back = FilamentPolygon::from(&r).to_record();
        assert_eq!(back.lower, r.lower);
        assert_eq!(back.upper, r.upper);
        // Starting the ring elsewhere does not change the split.
        let mut p = FilamentPolygon::from(&r);
        p.ring.rotate_left(4);
        let again = p.to_record();
        assert_eq!(again.lower, r.lower);
        assert_eq!(again.upper, r.upper);
    }

    #[test]
    fn validate_rejects_short_and_non_finite_rings() {
        let short = FilamentPolygon { index: 4, ring: vec![[0.0, 0.0], [1.0, 0.0]] };
        assert_eq!(short.validate(), Err(EvalError::TooFewVertices { index: 4, count: 2 }));
        let nan = FilamentPolygon { index: 5, ring: vec![[0.0, 0.0], [1.0, f64::NAN], [1.0, 1.0]] };
        assert!(matches!(nan.validate(), Err(EvalError::NonFiniteVertex { index: 5, .. })));
        assert_eq!(FilamentPolygon::from(&record()).validate(), Ok(()));
    }
}
