//! Small dense factorisations in place, on buffers the caller keeps across Newton iterations (the
//! systems here have 3 to ≈ 100 unknowns: allocating and copying them per iteration cost more than
//! the factorisation itself at N = 10).

/// `aᵀb` with four partial sums: a single running sum is one long chain of dependent additions
/// (latency-bound, ≈ 4 cycles each), the bulk of a factorisation's time at these sizes.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// In-place Cholesky factorisation of the dense symmetric `k` (row-major, size d, only the lower
/// triangle read): L in the lower triangle. A pivot below `floor` fails (the matrix is positive
/// definite in theory; a failure means numerical trouble and the caller hands over to Clarabel).
pub fn cholesky(k: &mut [f64], d: usize, floor: f64) -> bool {
    for i in 0..d {
        // rows above i are final; row i is computed left to right from them
        let (above, rest) = k.split_at_mut(i * d);
        let row_i = &mut rest[..d];
        for (j, row_j) in above.chunks_exact(d).enumerate() {
            row_i[j] = (row_i[j] - dot(&row_i[..j], &row_j[..j])) / row_j[j];
        }
        // also catches NaN
        let v = row_i[i] - dot(&row_i[..i], &row_i[..i]);
        if v.is_nan() || v <= floor {
            return false;
        }
        row_i[i] = v.sqrt();
    }
    true
}

/// Solve `L Lᵀ u = b` in place with the factor of [`cholesky`].
pub fn cholesky_solve(l: &[f64], d: usize, b: &mut [f64]) {
    for i in 0..d {
        b[i] = (b[i] - dot(&l[i * d..i * d + i], &b[..i])) / l[i * d + i];
    }
    for i in (0..d).rev() {
        b[i] /= l[i * d + i];
        let ui = b[i];
        for (bj, lij) in b[..i].iter_mut().zip(&l[i * d..i * d + i]) {
            *bj -= lij * ui;
        }
    }
}

/// In-place LU factorisation with partial pivoting of the square `a` (column-major, order n): L
/// (unit diagonal) below, U on and above the diagonal, the row swaps in `swaps` (step i swapped
/// rows i and `swaps[i]`). Returns the smallest and largest |U_ii| (the caller judges
/// singularity relative to them). The elimination order is nalgebra's `LU::new` (pivot: the first
/// largest |a_ri|; multipliers by the pivot's reciprocal), so the results are the same bits.
pub fn lu_factor(a: &mut [f64], n: usize, swaps: &mut [usize]) -> (f64, f64) {
    let (mut pmin, mut pmax) = (f64::MAX, 0.0f64);
    for i in 0..n {
        let col = &a[i * n..(i + 1) * n];
        let mut piv = i;
        for r in i + 1..n {
            if col[r].abs() > col[piv].abs() {
                piv = r;
            }
        }
        swaps[i] = piv;
        let diag = col[piv];
        if diag != 0.0 {
            if piv != i {
                for c in 0..n {
                    a.swap(c * n + i, c * n + piv);
                }
            }
            let inv = 1.0 / diag;
            for r in i + 1..n {
                a[i * n + r] *= inv;
            }
            let (left, right) = a.split_at_mut((i + 1) * n);
            let l = &left[i * n + i + 1..i * n + n];
            for c in right.chunks_exact_mut(n) {
                let u = -c[i];
                // the KKT matrices are sparse (a zero block, rows with a few entries)
                if u != 0.0 {
                    for (x, lr) in c[i + 1..].iter_mut().zip(l) {
                        *x += u * lr;
                    }
                }
            }
        }
        pmin = pmin.min(diag.abs());
        pmax = pmax.max(diag.abs());
    }
    (pmin, pmax)
}

/// Solve `A x = b` in place with the factor of [`lu_factor`] (every pivot nonzero).
pub fn lu_solve(lu: &[f64], n: usize, swaps: &[usize], b: &mut [f64]) {
    for (i, &p) in swaps.iter().enumerate().take(n) {
        b.swap(i, p);
    }
    for i in 0..n {
        let coeff = -b[i];
        for (x, l) in b[i + 1..n].iter_mut().zip(&lu[i * n + i + 1..i * n + n]) {
            *x += coeff * l;
        }
    }
    for i in (0..n).rev() {
        let coeff = b[i] / lu[i * n + i];
        b[i] = coeff;
        for (x, u) in b[..i].iter_mut().zip(&lu[i * n..i * n + i]) {
            *x += -coeff * u;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn cholesky_solves_a_small_system() {
        // A = [[4, 2], [2, 3]], b = [2, 1] → u = [0.5, 0].
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        assert!(cholesky(&mut a, 2, 0.0));
        let mut b = vec![2.0, 1.0];
        cholesky_solve(&a, 2, &mut b);
        assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15, "{b:?}");
        let mut singular = vec![1.0, 1.0, 1.0, 1.0];
        assert!(!cholesky(&mut singular, 2, 1e-12));
    }

    /// The same bits as nalgebra's LU on an indefinite KKT-like matrix that needs row swaps (a
    /// zero block on the diagonal), and the pivots that reveal a singular one.
    #[test]
    fn lu_matches_nalgebra_bit_for_bit() {
        let seed = 0x1u64;
        println!("seed {seed}");
        let mut s = seed;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [1, 2, 5, 9, 17] {
            let mut m = DMatrix::from_fn(n, n, |_, _| u());
            // a structural zero block, as the KKT matrix's multiplier block
            for r in n - n / 2..n {
                for c in n - n / 2..n {
                    m[(r, c)] = 0.0;
                }
            }
            let b = DVector::from_fn(n, |_, _| u());
            let reference = m.clone().lu().solve(&b).expect("nonsingular");
            let mut a = m.as_slice().to_vec();
            let mut swaps = vec![0; n];
            let (pmin, pmax) = lu_factor(&mut a, n, &mut swaps);
            assert!(pmin > 0.0 && pmax >= pmin);
            let mut x = b.as_slice().to_vec();
            lu_solve(&a, n, &swaps, &mut x);
            for (got, want) in x.iter().zip(reference.iter()) {
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "n = {n}: {x:?} vs {reference}"
                );
            }
        }
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        let (pmin, pmax) = lu_factor(&mut singular, 2, &mut [0; 2]);
        assert!(pmin <= 1e-13 * pmax, "{pmin} {pmax}");
    }
}
