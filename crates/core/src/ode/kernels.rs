//! Small dense kernels of the exponential integrator and the split system: matrix products
//! and packed matrix–vector products whose every entry is summed in a fixed order (so a
//! result is the same bits whatever the size class that computes it), with the sizes of the
//! tether model unrolled at compile time so that a row of the result stays in registers.

/// c = a b for m×m row-major matrices (see [`mul_rows`]).
pub(crate) fn matmul(m: usize, a: &[f64], b: &[f64], c: &mut [f64]) {
    mul_rows(m, m, a, b, c);
}

/// c = a b for a `rows`×m matrix a and an m×m matrix b (row-major; c is `rows`×m): each row of
/// c is the sum of the rows of b weighted by a's row, from +0 in order, skipping zero weights.
/// Sizes m up to 12 run [`mul_rows_n`].
pub(crate) fn mul_rows(m: usize, rows: usize, a: &[f64], b: &[f64], c: &mut [f64]) {
    match m {
        0 => {}
        1 => mul_rows_n::<1>(rows, a, b, c),
        2 => mul_rows_n::<2>(rows, a, b, c),
        3 => mul_rows_n::<3>(rows, a, b, c),
        4 => mul_rows_n::<4>(rows, a, b, c),
        5 => mul_rows_n::<5>(rows, a, b, c),
        6 => mul_rows_n::<6>(rows, a, b, c),
        7 => mul_rows_n::<7>(rows, a, b, c),
        8 => mul_rows_n::<8>(rows, a, b, c),
        9 => mul_rows_n::<9>(rows, a, b, c),
        10 => mul_rows_n::<10>(rows, a, b, c),
        11 => mul_rows_n::<11>(rows, a, b, c),
        12 => mul_rows_n::<12>(rows, a, b, c),
        _ => {
            let (b, len) = (&b[..m * m], rows * m);
            for (c_row, a_row) in c[..len].chunks_exact_mut(m).zip(a[..len].chunks_exact(m)) {
                c_row.fill(0.0);
                for (&w, b_row) in a_row.iter().zip(b.chunks_exact(m)) {
                    if w != 0.0 {
                        for (r, &x) in c_row.iter_mut().zip(b_row) {
                            *r += w * x;
                        }
                    }
                }
            }
        }
    }
}

/// [`mul_rows`] for a size m known at compile time.
fn mul_rows_n<const M: usize>(rows: usize, a: &[f64], b: &[f64], c: &mut [f64]) {
    let b_rows = b[..M * M].as_chunks::<M>().0;
    let a_rows = a[..rows * M].as_chunks::<M>().0;
    for (c_row, a_row) in c[..rows * M].as_chunks_mut::<M>().0.iter_mut().zip(a_rows) {
        let mut s = [0.0; M];
        for (&w, b_row) in a_row.iter().zip(b_rows) {
            if w != 0.0 {
                for (r, &x) in s.iter_mut().zip(b_row) {
                    *r += w * x;
                }
            }
        }
        *c_row = s;
    }
}

/// Packs entries of the n-column row-major `src` for [`packed_matvec`]: column j of `dst`
/// holds src[r, cols[j]] for the rows r of `rows` in their order, then zeros up to `stride`.
pub(crate) fn pack_submatrix(
    n: usize,
    src: &[f64],
    rows: impl Iterator<Item = usize> + Clone,
    cols: &[usize],
    stride: usize,
    dst: &mut [f64],
) {
    for (col, &c) in dst[..stride * cols.len()]
        .chunks_exact_mut(stride)
        .zip(cols)
    {
        let mut filled = 0;
        for (v, r) in col.iter_mut().zip(rows.clone()) {
            *v = src[r * n + c];
            filled += 1;
        }
        col[filled..].fill(0.0);
    }
}

/// acc[..stride] = Σⱼ cols[j] · w[index[j]] for a column-major matrix whose columns hold
/// `stride` rows, each row summed in column order from −0 (as `Iterator::sum` does). Strides
/// that are multiples of 4 up to 24 keep the sums in registers ([`column_sums`]).
#[inline]
pub(crate) fn packed_matvec(
    stride: usize,
    cols: &[f64],
    index: &[usize],
    w: &[f64],
    acc: &mut [f64],
) {
    match stride {
        4 => column_sums::<4>(cols, index, w, acc),
        8 => column_sums::<8>(cols, index, w, acc),
        12 => column_sums::<12>(cols, index, w, acc),
        16 => column_sums::<16>(cols, index, w, acc),
        20 => column_sums::<20>(cols, index, w, acc),
        24 => column_sums::<24>(cols, index, w, acc),
        _ => {
            let s = &mut acc[..stride];
            s.fill(-0.0);
            for (col, &j) in cols.chunks_exact(stride.max(1)).zip(index) {
                let g = w[j];
                for (a, &c) in s.iter_mut().zip(col) {
                    *a += c * g;
                }
            }
        }
    }
}

/// [`packed_matvec`] for a stride known at compile time.
fn column_sums<const R: usize>(cols: &[f64], index: &[usize], w: &[f64], acc: &mut [f64]) {
    let mut s = [-0.0; R];
    for (col, &j) in cols.as_chunks::<R>().0.iter().zip(index) {
        let g = w[j];
        for (a, &c) in s.iter_mut().zip(col) {
            *a += c * g;
        }
    }
    acc[..R].copy_from_slice(&s);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic values in (−1, 1) with some exact zeros (a splitmix64 stream).
    fn values(seed: u64, len: usize) -> Vec<f64> {
        let mut x = seed;
        (0..len)
            .map(|i| {
                x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = x;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                z ^= z >> 31;
                if i % 7 == 3 {
                    0.0
                } else {
                    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
                }
            })
            .collect()
    }

    #[test]
    fn products_equal_the_textbook_loops_bit_for_bit() {
        // Every size class (the unrolled ones and the general loop beyond 12) must give the
        // bits of the plain triple loop that sums in the same order: results must not depend
        // on which code path a block size takes.
        for m in 1..=15 {
            for rows in [0, 1, m, m + 3] {
                let (a, b) = (values(m as u64, rows * m), values(100 + m as u64, m * m));
                let mut c = vec![f64::NAN; rows * m];
                mul_rows(m, rows, &a, &b, &mut c);
                for i in 0..rows {
                    for j in 0..m {
                        let mut s = 0.0;
                        for k in 0..m {
                            if a[i * m + k] != 0.0 {
                                s += a[i * m + k] * b[k * m + j];
                            }
                        }
                        assert_eq!(c[i * m + j].to_bits(), s.to_bits(), "m {m} rows {rows}");
                    }
                }
            }
        }
    }

    #[test]
    fn packing_takes_the_chosen_rows_of_the_chosen_columns_and_pads_with_zeros() {
        // src[r, c] = 10 r + c, so every packed entry names where it came from.
        let n = 5;
        let src: Vec<f64> = (0..n * n).map(|k| (10 * (k / n) + k % n) as f64).collect();
        let mut dst = vec![f64::NAN; 8];
        pack_submatrix(n, &src, [3, 0, 4].into_iter(), &[1, 2], 4, &mut dst);
        assert_eq!(dst, [31.0, 1.0, 41.0, 0.0, 32.0, 2.0, 42.0, 0.0]);
    }

    #[test]
    fn packed_products_equal_the_row_sums_bit_for_bit() {
        // The packed product against each row's `Iterator::sum` over the indexed columns, for
        // every unrolled stride and two that take the general loop.
        for stride in [4, 8, 12, 16, 20, 24, 28, 6] {
            for ncols in [0, 1, 5, 9] {
                let cols = values(stride as u64, stride * ncols);
                let w = values(7, 12);
                let index: Vec<usize> = (0..ncols).map(|j| (5 * j + 2) % 12).collect();
                let mut acc = vec![f64::NAN; stride];
                packed_matvec(stride, &cols, &index, &w, &mut acc);
                for (i, a) in acc.iter().enumerate() {
                    let s: f64 = (0..ncols).map(|j| cols[j * stride + i] * w[index[j]]).sum();
                    assert_eq!(
                        a.to_bits(),
                        s.to_bits(),
                        "stride {stride} cols {ncols} row {i}"
                    );
                }
            }
        }
    }
}
