//! Nearest-neighbour hole filling of the deviation map via an exact Euclidean distance transform
//! (Felzenszwalb & Huttenlocher 2012) that also tracks the nearest measured pixel.

use rayon::prelude::*;

/// Result counts of [`fill_holes`], over the unmeasured pixels below the material top.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FillCounts {
    pub filled: usize,
    pub unfilled: usize,
}

/// No measured pixel in the column.
const NONE: u32 = u32::MAX;

/// Gives each unmeasured pixel in rows `first_row..` the value of its nearest measured pixel
/// (Euclidean, in pixels) when that is at most `max_px` away; farther ones keep NaN. Rows above
/// `first_row` are unprinted air and stay as they are.
///
/// `values` is row-major, `width` wide; only its measured pixels are read.
pub fn fill_holes(
    values: &mut [f32],
    measured: &[u8],
    width: usize,
    height: usize,
    first_row: usize,
    max_px: f64,
) -> FillCounts {
    if width == 0 || first_row >= height {
        return FillCounts::default();
    }
    let nearest_row = column_nearest(measured, width, height);
    let max_sq = max_px * max_px;
    // Fills are gathered first and written afterwards: sources are read from other rows.
    let shared: &[f32] = values;
    let fills: Vec<(Vec<(u32, f32)>, FillCounts)> = (first_row..height)
        .into_par_iter()
        .map_init(
            || Envelope::with_capacity(width),
            |env, y| {
                let mut fills = Vec::new();
                let mask = &measured[y * width..(y + 1) * width];
                if mask.iter().all(|&m| m != 0) {
                    return (fills, FillCounts::default());
                }
                let col = &nearest_row[y * width..(y + 1) * width];
                // Squared vertical distance to the nearest measured pixel of each column.
                env.build(col.iter().map(|&r| if r == NONE { f64::INFINITY } else { (r as f64 - y as f64).powi(2) }));
                let mut counts = FillCounts::default();
                for (x, &m) in mask.iter().enumerate() {
                    if m != 0 {
                        continue;
                    }
                    match env.nearest(x) {
                        Some((sx, d2)) if d2 <= max_sq => {
                            fills.push(((y * width + x) as u32, shared[col[sx] as usize * width + sx]));
                            counts.filled += 1;
                        }
                        _ => counts.unfilled += 1,
                    }
                }
                (fills, counts)
            },
        )
        .collect();
    let mut total = FillCounts::default();
    for (row, counts) in fills {
        for (i, value) in row {
            if let Some(v) = values.get_mut(i as usize) {
                *v = value;
            }
        }
        total.filled += counts.filled;
        total.unfilled += counts.unfilled;
    }
    total
}

/// For every pixel, the row of the nearest measured pixel in its column (or NONE): a downward
/// and an upward sweep over whole rows, which keeps memory access sequential.
fn column_nearest(measured: &[u8], width: usize, height: usize) -> Vec<u32> {
    let mut above = vec![NONE; width * height];
    let mut last = vec![NONE; width];
    for y in 0..height {
        let row = &measured[y * width..(y + 1) * width];
        for ((l, &m), a) in last.iter_mut().zip(row).zip(&mut above[y * width..(y + 1) * width]) {
            if m != 0 {
                *l = y as u32;
            }
            *a = *l;
        }
    }
    last.fill(NONE);
    for y in (0..height).rev() {
        let row = &measured[y * width..(y + 1) * width];
        for ((l, &m), a) in last.iter_mut().zip(row).zip(&mut above[y * width..(y + 1) * width]) {
            if m != 0 {
                *l = y as u32;
            }
            // Take the nearer of the measured pixels above and below (ties go up).
            let below = *l;
            if below != NONE && (*a == NONE || (below - y as u32) < (y as u32 - *a)) {
                *a = below;
            }
        }
    }
    above
}

/// Lower envelope of the parabolas `(x - q)^2 + f(q)` over the columns q with finite f.
struct Envelope {
    f: Vec<f64>,
    sites: Vec<usize>,
    /// `bounds[k]..bounds[k + 1]` is where `sites[k]` is the lowest parabola.
    bounds: Vec<f64>,
    cursor: usize,
}

impl Envelope {
    fn with_capacity(n: usize) -> Self {
        Self { f: Vec::with_capacity(n), sites: Vec::with_capacity(n), bounds: Vec::with_capacity(n + 1), cursor: 0 }
    }

    fn build(&mut self, f: impl Iterator<Item = f64>) {
        self.f.clear();
        self.f.extend(f);
        self.sites.clear();
        self.bounds.clear();
        self.cursor = 0;
        for q in 0..self.f.len() {
            let fq = self.f[q];
            if !fq.is_finite() {
                continue;
            }
            loop {
                let Some(&p) = self.sites.last() else {
                    self.sites.push(q);
                    self.bounds.push(f64::NEG_INFINITY);
                    break;
                };
                let (qf, pf) = (q as f64, p as f64);
                let s = ((fq + qf * qf) - (self.f[p] + pf * pf)) / (2.0 * (qf - pf));
                if self.bounds.last().is_some_and(|&b| s <= b) {
                    self.sites.pop();
                    self.bounds.pop();
                } else {
                    self.sites.push(q);
                    self.bounds.push(s);
                    break;
                }
            }
        }
    }

    /// Nearest site of column `x` and its squared distance; `x` must not decrease between calls.
    fn nearest(&mut self, x: usize) -> Option<(usize, f64)> {
        let xf = x as f64;
        while self.bounds.get(self.cursor + 1).is_some_and(|&b| b < xf) {
            self.cursor += 1;
        }
        let &q = self.sites.get(self.cursor)?;
        Some((q, (xf - q as f64).powi(2) + self.f[q]))
    }
}
