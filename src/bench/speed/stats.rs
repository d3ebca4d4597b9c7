//! Medians and ranges of repeated timings.

use std::time::Duration;

/// Median and range of a set of samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spread {
    pub median: Duration,
    pub min: Duration,
    pub max: Duration,
}

impl Spread {
    /// `None` for no samples; an even count takes the mean of the two middle samples.
    pub fn of(samples: &[Duration]) -> Option<Self> {
        let mut sorted = samples.to_vec();
        sorted.sort();
        let (min, max) = (*sorted.first()?, *sorted.last()?);
        let mid = sorted.len() / 2;
        let median = if sorted.len() % 2 == 1 { sorted[mid] } else { (sorted[mid - 1] + sorted[mid]) / 2 };
        Some(Self { median, min, max })
    }

    /// "712 (688-745)" in milliseconds; one decimal below 10 ms.
    pub fn format_ms(&self) -> String {
        let f = |d: Duration| {
            let ms = d.as_secs_f64() * 1e3;
            if self.max.as_secs_f64() < 0.01 {
                format!("{ms:.1}")
            } else {
                format!("{ms:.0}")
            }
        };
        format!("{} ({}-{})", f(self.median), f(self.min), f(self.max))
    }
}

/// Median of plain numbers (NaN-free); an even count takes the mean of the two middle ones.
pub fn median_f64(samples: &[f64]) -> Option<f64> {
    let mut sorted = samples.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    match sorted.len() {
        0 => None,
        n if n % 2 == 1 => Some(sorted[mid]),
        _ => Some((sorted[mid - 1] + sorted[mid]) / 2.0),
    }
}
