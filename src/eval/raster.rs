//! Polygon rasterization onto the evaluation grid: even-odd scanline fill at cell centres into
//! run lists, and each polygon's top edge per grid column.

use crate::eval::error::EvalError;
use crate::eval::polygon::FilamentPolygon;
use serde::Serialize;

/// Most cells per grid side: 100 m at 1 mm, far beyond any wall, small enough that per-column
/// vectors stay cheap.
pub const MAX_GRID_SIDE: u64 = 100_000;

/// Square cells over the face. Column i has its centre at `u = origin[0] + (i + 0.5) * cell`,
/// row j at `v = origin[1] + (j + 0.5) * cell` (row 0 at the bottom, unlike the deviation map:
/// nothing here is an image).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Grid {
    pub origin: [f64; 2],
    pub cell: f64,
    pub cols: usize,
    pub rows: usize,
}

/// Cells [start, end) of one grid row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    pub row: u32,
    pub start: u32,
    pub end: u32,
}

/// The cells inside one polygon as disjoint runs sorted by (row, start): a filament 2 m long
/// and 60 mm thick is about 60 runs instead of 120 000 cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunMask {
    pub runs: Vec<Run>,
}

impl Grid {
    /// The face [0, w] x [0, h] when its size is known, else the union bounding box of the
    /// polygons snapped outwards to whole cells (so cell centres sit at the same places either way).
    pub fn over<'a>(
        size: Option<[f64; 2]>,
        polygons: impl IntoIterator<Item = &'a FilamentPolygon>,
        cell: f64,
    ) -> Result<Self, EvalError> {
        if !(cell.is_finite() && cell > 0.0) {
            return Err(EvalError::BadParameter { name: "cell_size", value: cell, reason: "must be positive" });
        }
        let [u0, v0, u1, v1] = match size {
            Some([w, h]) if w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0 => [0.0, 0.0, w, h],
            Some([w, h]) => {
                let value = if w.is_finite() && w > 0.0 { h } else { w };
                return Err(EvalError::BadParameter { name: "face.size", value, reason: "must be positive" });
            }
            None => {
                let boxes = polygons.into_iter().filter_map(FilamentPolygon::bbox);
                let union = boxes.reduce(|a, b| [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]);
                match union {
                    Some(b) => [(b[0] / cell).floor() * cell, (b[1] / cell).floor() * cell, b[2], b[3]],
                    None => return Ok(Self { origin: [0.0, 0.0], cell, cols: 0, rows: 0 }),
                }
            }
        };
        // A size that is a whole number of cells up to rounding must not gain an empty column.
        let count = |extent: f64| ((extent / cell) - 1e-9).ceil().max(0.0);
        let (cols, rows) = (count(u1 - u0), count(v1 - v0));
        if !(cols <= MAX_GRID_SIDE as f64 && rows <= MAX_GRID_SIDE as f64) {
            return Err(EvalError::GridTooLarge {
                cols: cols.min(u64::MAX as f64) as u64,
                rows: rows.min(u64::MAX as f64) as u64,
                cell_size_mm: cell * 1e3,
                limit: MAX_GRID_SIDE,
            });
        }
        Ok(Self { origin: [u0, v0], cell, cols: cols as usize, rows: rows as usize })
    }

    pub fn col_centre(&self, i: usize) -> f64 {
        self.origin[0] + (i as f64 + 0.5) * self.cell
    }

    pub fn row_centre(&self, j: usize) -> f64 {
        self.origin[1] + (j as f64 + 0.5) * self.cell
    }

    /// First column whose centre is at or right of u (may lie outside the grid). Computing it
    /// once per vertex keeps the crossing count of every row even, whatever the rounding.
    fn col_at_or_after(&self, u: f64) -> i64 {
        ((u - self.origin[0]) / self.cell - 0.5).ceil() as i64
    }

    fn row_at_or_above(&self, v: f64) -> i64 {
        ((v - self.origin[1]) / self.cell - 0.5).ceil() as i64
    }
}

impl RunMask {
    pub fn area(&self) -> u64 {
        self.runs.iter().map(|r| u64::from(r.end - r.start)).sum()
    }

    /// Cells in both masks, by a merge of the two sorted run lists.
    pub fn intersection(&self, other: &RunMask) -> u64 {
        let (a, b) = (&self.runs, &other.runs);
        let (mut i, mut j, mut cells) = (0, 0, 0u64);
        while i < a.len() && j < b.len() {
            let (ra, rb) = (a[i], b[j]);
            if ra.row != rb.row {
                if ra.row < rb.row {
                    i += 1;
                } else {
                    j += 1;
                }
                continue;
            }
            cells += u64::from(ra.end.min(rb.end).saturating_sub(ra.start.max(rb.start)));
            if ra.end < rb.end {
                i += 1;
            } else {
                j += 1;
            }
        }
        cells
    }
}

/// Cells whose centre lies inside the polygon by the even-odd rule; parts outside the grid are
/// dropped. Each edge contributes one crossing per row centre in [min v, max v), so shared
/// edges of neighbouring filaments give each cell to exactly one of them.
pub fn rasterize(polygon: &FilamentPolygon, grid: &Grid) -> RunMask {
    let mut crossings: Vec<(u32, f64)> = Vec::new();
    for (a, b) in polygon.edges() {
        let (ja, jb) = (grid.row_at_or_above(a[1]), grid.row_at_or_above(b[1]));
        let lo = ja.min(jb).max(0);
        let hi = ja.max(jb).min(grid.rows as i64);
        for j in lo..hi {
            let v = grid.row_centre(j as usize);
            let t = ((v - a[1]) / (b[1] - a[1])).clamp(0.0, 1.0);
            crossings.push((j as u32, a[0] + t * (b[0] - a[0])));
        }
    }
    crossings.sort_by(|p, q| p.0.cmp(&q.0).then(p.1.total_cmp(&q.1)));

    let mut runs: Vec<Run> = Vec::new();
    for pair in crossings.chunks_exact(2) {
        let (row, x0, x1) = (pair[0].0, pair[0].1, pair[1].1);
        let start = grid.col_at_or_after(x0).clamp(0, grid.cols as i64) as u32;
        let end = grid.col_at_or_after(x1).clamp(0, grid.cols as i64) as u32;
        if start >= end {
            continue;
        }
        match runs.last_mut() {
            Some(last) if last.row == row && last.end >= start => last.end = last.end.max(end),
            _ => runs.push(Run { row, start, end }),
        }
    }
    RunMask { runs }
}

/// The polygon's highest crossing v at each column centre (`None` where the column misses it):
/// for a filament, its upper edge, i.e. the interlayer boundary above it.
pub fn column_tops(polygon: &FilamentPolygon, grid: &Grid) -> Vec<Option<f64>> {
    let mut tops: Vec<Option<f64>> = vec![None; grid.cols];
    for (a, b) in polygon.edges() {
        let (ia, ib) = (grid.col_at_or_after(a[0]), grid.col_at_or_after(b[0]));
        let lo = ia.min(ib).max(0);
        let hi = ia.max(ib).min(grid.cols as i64);
        for i in lo..hi {
            let u = grid.col_centre(i as usize);
            let t = ((u - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
            let v = a[1] + t * (b[1] - a[1]);
            let top = &mut tops[i as usize];
            *top = Some(top.map_or(v, |old| old.max(v)));
        }
    }
    tops
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Naive even-odd test of one point: count edges crossed by a ray to the right.
    fn inside(polygon: &FilamentPolygon, u: f64, v: f64) -> bool {
        polygon.edges().fold(false, |acc, (a, b)| {
            if (a[1] > v) != (b[1] > v) {
                let x = a[0] + (v - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if u < x {
                    return !acc;
                }
            }
            acc
        })
    }

    fn mask_contains(mask: &RunMask, i: usize, j: usize) -> bool {
        mask.runs.iter().any(|r| r.row as usize == j && (r.start as usize..r.end as usize).contains(&i))
    }

    fn grid(cols: usize, rows: usize) -> Grid {
        Grid { origin: [0.0, 0.0], cell: 0.01, cols, rows }
    }

    #[test]
    fn rectangle_covers_the_cells_whose_centres_it_contains() {
        let rect = FilamentPolygon { index: 1, ring: vec![[0.02, 0.03], [0.1, 0.03], [0.1, 0.06], [0.02, 0.06]] };
        let mask = rasterize(&rect, &grid(20, 20));
        assert_eq!(mask.area(), 8 * 3);
        assert_eq!(mask.runs.first(), Some(&Run { row: 3, start: 2, end: 10 }));
        let tops = column_tops(&rect, &grid(20, 20));
        assert_eq!(tops[1], None);
        assert!((tops[5].unwrap() - 0.06).abs() < 1e-12);
    }

    #[test]
    fn grid_from_size_or_bounding_box() {
        let p = FilamentPolygon { index: 1, ring: vec![[0.0123, 0.5], [0.4301, 0.5], [0.4301, 0.56]] };
        let g = Grid::over(Some([0.43, 1.685]), [&p], 0.001).unwrap();
        assert_eq!((g.cols, g.rows, g.origin), (430, 1685, [0.0, 0.0]));
        let g = Grid::over(None, [&p], 0.001).unwrap();
        assert_eq!((g.cols, g.rows), (419, 60));
        assert!((g.origin[0] - 0.012).abs() < 1e-12 && (g.origin[1] - 0.5).abs() < 1e-12);
        assert!(matches!(Grid::over(None, [&p], 1e-9), Err(EvalError::GridTooLarge { .. })));
        assert!(matches!(Grid::over(None, [&p], 0.0), Err(EvalError::BadParameter { name: "cell_size", .. })));
        assert!(
            matches!(Grid::over(Some([0.4, -1.0]), [&p], 0.001), Err(EvalError::BadParameter { value, .. }) if value == -1.0)
        );
    }

    #[test]
    fn neighbours_sharing_an_edge_do_not_overlap() {
        let lower = FilamentPolygon { index: 1, ring: vec![[0.0, 0.0], [0.2, 0.0], [0.2, 0.0537], [0.0, 0.0412]] };
        let upper = FilamentPolygon { index: 2, ring: vec![[0.0, 0.0412], [0.2, 0.0537], [0.2, 0.1], [0.0, 0.1]] };
        let g = grid(20, 10);
        let (a, b) = (rasterize(&lower, &g), rasterize(&upper, &g));
        assert_eq!(a.intersection(&b), 0);
        assert_eq!(a.area() + b.area(), 200);
    }

    fn ring_strategy() -> impl Strategy<Value = Vec<[f64; 2]>> {
        prop::collection::vec((-0.02f64..0.25, -0.02f64..0.25), 3..9)
            .prop_map(|pts| pts.into_iter().map(|(u, v)| [u, v]).collect())
    }

    proptest! {
        #[test]
        fn rasterize_matches_reference_implementation(ring in ring_strategy(), other in ring_strategy()) {
            let (p, q) = (FilamentPolygon { index: 1, ring }, FilamentPolygon { index: 2, ring: other });
            let g = grid(21, 19);
            let (mp, mq) = (rasterize(&p, &g), rasterize(&q, &g));
            let mut both = 0;
            for j in 0..g.rows {
                for i in 0..g.cols {
                    let (u, v) = (g.col_centre(i), g.row_centre(j));
                    let (ip, iq) = (inside(&p, u, v), inside(&q, u, v));
                    prop_assert_eq!(mask_contains(&mp, i, j), ip, "cell {} {}", i, j);
                    both += u64::from(ip && iq);
                }
            }
            prop_assert_eq!(mp.intersection(&mq), both);
            prop_assert!(mp.runs.windows(2).all(|w| (w[0].row, w[0].end) < (w[1].row, w[1].start)));
        }
    }
}
