//! Fixed-pattern sparse assembly. The problem builder emits the same sequence of `(row, col)`
//! entries every step (values may be zero: structural zeros are kept, which Clarabel needs for
//! `update_A`/`update_P`). The pattern maps each entry to its slot in CSC order once, so each
//! step's values are scattered without sorting or allocating.

use clarabel::algebra::CscMatrix;

/// Row/column pattern of a matrix assembled from triplets, with the triplet → CSC slot map.
#[derive(Debug, Clone)]
pub struct Pattern {
    rows: usize,
    cols: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// `slot[i]` = index in `nzval` of the i-th emitted triplet (repeated entries share a slot).
    slot: Vec<usize>,
}

impl Pattern {
    /// Build from the emitted `(row, col)` sequence.
    pub fn new(rows: usize, cols: usize, entries: &[(usize, usize)]) -> Self {
        let mut order: Vec<usize> = (0..entries.len()).collect();
        order.sort_by_key(|&i| (entries[i].1, entries[i].0));
        let mut colptr = vec![0usize; cols + 1];
        let mut rowval = Vec::with_capacity(entries.len());
        let mut slot = vec![0usize; entries.len()];
        let mut last: Option<(usize, usize)> = None;
        for &i in &order {
            let (r, c) = entries[i];
            if last != Some((r, c)) {
                rowval.push(r);
                colptr[c + 1] += 1;
                last = Some((r, c));
            }
            slot[i] = rowval.len() - 1;
        }
        for c in 0..cols {
            colptr[c + 1] += colptr[c];
        }
        Self {
            rows,
            cols,
            colptr,
            rowval,
            slot,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.rowval.len()
    }

    /// Scatter triplet values (same order as the pattern's entries) into CSC `nzval` order.
    pub fn scatter(&self, values: &[f64], nzval: &mut [f64]) {
        nzval.iter_mut().for_each(|v| *v = 0.0);
        for (&s, &v) in self.slot.iter().zip(values) {
            nzval[s] += v;
        }
    }

    /// The matrix with the given triplet values.
    pub fn matrix(&self, values: &[f64]) -> CscMatrix<f64> {
        let mut nzval = vec![0.0; self.nnz()];
        self.scatter(values, &mut nzval);
        CscMatrix::new(
            self.rows,
            self.cols,
            self.colptr.clone(),
            self.rowval.clone(),
            nzval,
        )
    }
}

/// Triplet sink used by the builder: records `(row, col)` and values in emission order.
#[derive(Debug, Default, Clone)]
pub struct Triplets {
    pub entries: Vec<(usize, usize)>,
    pub values: Vec<f64>,
}

impl Triplets {
    pub fn clear(&mut self) {
        self.entries.clear();
        self.values.clear();
    }

    /// Add `value` at `(row, col)`. Zero values are kept (structural zeros).
    pub fn push(&mut self, row: usize, col: usize, value: f64) {
        self.entries.push((row, col));
        self.values.push(value);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scatter_sums_repeats_and_keeps_zeros() {
        let entries = [(1, 1), (0, 0), (1, 1), (0, 1)];
        let p = Pattern::new(2, 2, &entries);
        assert_eq!(p.nnz(), 3);
        let m = p.matrix(&[2.0, 1.0, 3.0, 0.0]);
        assert_eq!(m.colptr, vec![0, 1, 3]);
        assert_eq!(m.rowval, vec![0, 0, 1]);
        assert_eq!(m.nzval, vec![1.0, 0.0, 5.0]);
    }
}
