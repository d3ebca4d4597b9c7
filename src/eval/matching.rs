//! One-to-one assignment of labels to detections maximising the total IoU (Hungarian method).
//!
//! Greedy matching by highest IoU is what the paper describes, but it can give a split
//! filament's larger half to the wrong label and then miss the neighbour; the optimal
//! assignment costs O(n^3) with n ~ 30, i.e. nothing.

/// For each row of `weights` (rows x cols, all finite), the column assigned to it, maximising
/// the sum of assigned weights; every row gets a column when rows <= cols, else every column
/// gets a row. Ties are broken deterministically by the input order.
pub fn max_weight_assignment(weights: &[Vec<f64>]) -> Vec<Option<usize>> {
    let rows = weights.len();
    let cols = weights.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 {
        return vec![None; rows];
    }
    if rows <= cols {
        return min_cost_rows_to_cols(rows, cols, |i, j| -weights[i][j]);
    }
    let by_col = min_cost_rows_to_cols(cols, rows, |j, i| -weights[i][j]);
    let mut by_row = vec![None; rows];
    for (j, i) in by_col.iter().enumerate() {
        if let Some(i) = i {
            by_row[*i] = Some(j);
        }
    }
    by_row
}

/// Shortest augmenting paths with row and column potentials (Kuhn-Munkres as in the classic
/// e-maxx formulation), n <= m. Index 0 of the potential and `owner` arrays is a virtual
/// column that starts each augmentation.
fn min_cost_rows_to_cols(n: usize, m: usize, cost: impl Fn(usize, usize) -> f64) -> Vec<Option<usize>> {
    let mut row_pot = vec![0.0; n + 1];
    let mut col_pot = vec![0.0; m + 1];
    let mut owner = vec![0usize; m + 1]; // owner[j]: 1-based row holding column j, 0 = free
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        owner[0] = i;
        let mut j0 = 0;
        let mut min_slack = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = owner[j0];
            let (mut delta, mut j1) = (f64::INFINITY, 0);
            for j in 1..=m {
                if used[j] {
                    continue;
                }
                let slack = cost(i0 - 1, j - 1) - row_pot[i0] - col_pot[j];
                if slack < min_slack[j] {
                    min_slack[j] = slack;
                    way[j] = j0;
                }
                if min_slack[j] < delta {
                    delta = min_slack[j];
                    j1 = j;
                }
            }
            if j1 == 0 {
                // Only reachable with non-finite costs: give up on this row rather than loop.
                break;
            }
            for j in 0..=m {
                if used[j] {
                    row_pot[owner[j]] += delta;
                    col_pot[j] -= delta;
                } else {
                    min_slack[j] -= delta;
                }
            }
            j0 = j1;
            if owner[j0] == 0 {
                break;
            }
        }
        if owner[j0] != 0 {
            continue;
        }
        while j0 != 0 {
            let j1 = way[j0];
            owner[j0] = owner[j1];
            j0 = j1;
        }
    }
    let mut assignment = vec![None; n];
    for j in 1..=m {
        if owner[j] != 0 {
            assignment[owner[j] - 1] = Some(j - 1);
        }
    }
    assignment
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Best total over all injective maps of the smaller side into the larger, by recursion.
    fn brute_force_best(weights: &[Vec<f64>], row: usize, used: &mut Vec<bool>) -> f64 {
        if row == weights.len() {
            return 0.0;
        }
        let free_rows = weights.len() - row;
        let free_cols = used.iter().filter(|u| !**u).count();
        // A row may stay unassigned only when there are more rows than columns.
        let mut best = if free_rows > free_cols { brute_force_best(weights, row + 1, used) } else { f64::NEG_INFINITY };
        for j in 0..used.len() {
            if !used[j] {
                used[j] = true;
                best = best.max(weights[row][j] + brute_force_best(weights, row + 1, used));
                used[j] = false;
            }
        }
        best
    }

    #[test]
    fn prefers_the_total_over_the_single_best_pair() {
        // Greedy takes (0,0)=0.6 and then (1,1)=0.1: 0.7. Optimal: (0,1)+(1,0) = 0.5+0.55.
        let w = vec![vec![0.6, 0.5], vec![0.55, 0.1]];
        assert_eq!(max_weight_assignment(&w), vec![Some(1), Some(0)]);
    }

    #[test]
    fn empty_and_rectangular_inputs() {
        assert_eq!(max_weight_assignment(&[]), Vec::<Option<usize>>::new());
        assert_eq!(max_weight_assignment(&[vec![], vec![]]), vec![None, None]);
        let tall = vec![vec![0.1], vec![0.9], vec![0.3]];
        assert_eq!(max_weight_assignment(&tall), vec![None, Some(0), None]);
    }

    fn matrix() -> impl Strategy<Value = Vec<Vec<f64>>> {
        (1usize..6, 1usize..6).prop_flat_map(|(r, c)| prop::collection::vec(prop::collection::vec(0.0f64..1.0, c), r))
    }

    proptest! {
        #[test]
        fn hungarian_matches_brute_force(w in matrix()) {
            let a = max_weight_assignment(&w);
            let cols = w[0].len();
            let mut seen = vec![false; cols];
            let mut total = 0.0;
            for (i, j) in a.iter().enumerate() {
                if let Some(j) = *j {
                    prop_assert!(!seen[j], "column {} assigned twice", j);
                    seen[j] = true;
                    total += w[i][j];
                }
            }
            prop_assert_eq!(a.iter().flatten().count(), w.len().min(cols));
            let best = brute_force_best(&w, 0, &mut vec![false; cols]);
            prop_assert!((total - best).abs() < 1e-9, "hungarian {} vs brute force {}", total, best);
        }
    }
}
