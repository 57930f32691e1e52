//! Column-major kernels for the small dense products of the MPC step (8×8 state matrices, a
//! handful of input columns). For these sizes plain loops that the compiler vectorises beat a
//! general gemm, whose packing costs more than the arithmetic (measured in `benches/mpc.rs`).

/// `c = beta·c + a·b`: `a` is m×k (leading dimension m), `b` is k×p (leading dimension k),
/// `c` is m×p with leading dimension `ldc`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn gemm_nn(
    m: usize,
    k: usize,
    p: usize,
    a: &[f64],
    b: &[f64],
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    for j in 0..p {
        let cj = &mut c[j * ldc..j * ldc + m];
        if beta == 0.0 {
            cj.fill(0.0);
        } else if beta != 1.0 {
            cj.iter_mut().for_each(|x| *x *= beta);
        }
        let bj = &b[j * k..(j + 1) * k];
        for (l, &blj) in bj.iter().enumerate() {
            let al = &a[l * m..(l + 1) * m];
            for (ci, ai) in cj.iter_mut().zip(al) {
                *ci += ai * blj;
            }
        }
    }
}

/// Upper triangle of `c += aᵀ·b` (p×p, leading dimension `ldc`), `a` and `b` both k×p with
/// leading dimension k. The caller mirrors the lower triangle once at the end.
#[inline]
pub(crate) fn gemm_tn_upper_acc(
    k: usize,
    p: usize,
    a: &[f64],
    b: &[f64],
    c: &mut [f64],
    ldc: usize,
) {
    for j in 0..p {
        let bj = &b[j * k..(j + 1) * k];
        for i in 0..=j {
            let ai = &a[i * k..(i + 1) * k];
            let mut s = 0.0;
            for (x, y) in ai.iter().zip(bj) {
                s += x * y;
            }
            c[i + j * ldc] += s;
        }
    }
}

/// `y += aᵀ·x`: `a` is k×p (leading dimension k), `x` has k entries, `y` has p.
#[inline]
pub(crate) fn gemv_t_acc(k: usize, p: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    for (j, yj) in y.iter_mut().enumerate().take(p) {
        let aj = &a[j * k..(j + 1) * k];
        let mut s = 0.0;
        for (u, v) in aj.iter().zip(x) {
            s += u * v;
        }
        *yj += s;
    }
}

/// `y = a·x`: `a` is m×k (leading dimension m).
#[inline]
pub(crate) fn gemv_n(m: usize, k: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    y[..m].fill(0.0);
    for (l, &xl) in x.iter().enumerate().take(k) {
        let al = &a[l * m..(l + 1) * m];
        for (yi, ai) in y.iter_mut().zip(al) {
            *yi += ai * xl;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn m(r: usize, c: usize, seed: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |i, j| ((i * 7 + j * 3) as f64 * seed).sin())
    }

    #[test]
    fn kernels_match_nalgebra() {
        let a = m(8, 8, 0.37);
        let b = m(8, 5, 0.91);
        let mut c = m(8, 5, 0.11);
        let want = &c * 0.5 + &a * &b;
        gemm_nn(
            8,
            8,
            5,
            a.as_slice(),
            b.as_slice(),
            0.5,
            c.as_mut_slice(),
            8,
        );
        assert!((c - want).amax() < 1e-13);

        // Into the top-left 5×5 of a 9×9 buffer.
        let x = m(8, 5, 0.53);
        let y = m(8, 5, 0.29);
        let mut h = DMatrix::<f64>::zeros(9, 9);
        gemm_tn_upper_acc(8, 5, x.as_slice(), y.as_slice(), h.as_mut_slice(), 9);
        let full = x.transpose() * &y;
        for j in 0..5 {
            for i in 0..9 {
                let w = if i <= j { full[(i, j)] } else { 0.0 };
                assert!((h[(i, j)] - w).abs() < 1e-13);
            }
        }

        let v = DVector::from_fn(8, |i, _| i as f64 - 3.0);
        let mut out = vec![1.0; 5];
        gemv_t_acc(8, 5, x.as_slice(), v.as_slice(), &mut out);
        let w = x.transpose() * &v;
        for i in 0..5 {
            assert!((out[i] - 1.0 - w[i]).abs() < 1e-13);
        }
        let mut o2 = vec![9.0; 8];
        gemv_n(8, 8, a.as_slice(), v.as_slice(), &mut o2);
        let w2 = &a * &v;
        for i in 0..8 {
            assert!((o2[i] - w2[i]).abs() < 1e-13);
        }
    }
}
