//! Native dense kernels: one `gemm` call per matrix product (AVX-512 where the CPU has it),
//! single-threaded, and column sums for biases. The trainer's written-out training steps (MVAE and
//! policies) and the native decoder's layers (`model::fast_decoder::GemmLayer`) use them.

/// `out[j] = Σ_i x[i, j]` (overwrites).
pub fn column_sums(out: &mut [f32], x: &[f32], n: usize) {
    out.fill(0.0);
    for row in x.chunks_exact(n) {
        out.iter_mut().zip(row).for_each(|(o, x)| *o += x);
    }
}

/// `c = a·b` with row-major operands of row strides `lda`, `ldb`, `ldc`; `a_t` / `b_t` read the
/// stored matrix transposed (`a` stored `[k, m]`, `b` stored `[n, k]`).
#[allow(clippy::too_many_arguments)]
pub fn matmul(
    m: usize,
    n: usize,
    k: usize,
    c: &mut [f32],
    ldc: usize,
    acc: bool,
    a: &[f32],
    lda: usize,
    a_t: bool,
    b: &[f32],
    ldb: usize,
    b_t: bool,
) {
    if m == 0 || n == 0 {
        return;
    }
    let need = |rows: usize, cols: usize, ld: usize| if rows == 0 { 0 } else { (rows - 1) * ld + cols };
    assert!(c.len() >= need(m, n, ldc) && ldc >= n, "matmul: output too small");
    let (ar, ac) = if a_t { (k, m) } else { (m, k) };
    let (br, bc) = if b_t { (n, k) } else { (k, n) };
    assert!(a.len() >= need(ar, ac, lda) && lda >= ac, "matmul: left operand too small");
    assert!(b.len() >= need(br, bc, ldb) && ldb >= bc, "matmul: right operand too small");
    // Element (i, j) of an operand sits at i·rs + j·cs.
    let (a_rs, a_cs) = if a_t { (1, lda as isize) } else { (lda as isize, 1) };
    let (b_rs, b_cs) = if b_t { (1, ldb as isize) } else { (ldb as isize, 1) };
    // SAFETY: the asserts above keep every element gemm reads or writes inside the slices.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            ldc as isize,
            acc,
            a.as_ptr(),
            a_cs,
            a_rs,
            b.as_ptr(),
            b_cs,
            b_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        )
    }
}
