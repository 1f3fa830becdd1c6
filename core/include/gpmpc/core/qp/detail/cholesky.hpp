// The QP's Cholesky factorisation with AVX2 and FMA, chosen at run time.
//
// The default build targets the x86-64 baseline (SSE2), where Eigen's
// blocked LLT multiplies and adds two lanes at a time. Every control step
// factorises H (n = 180 on the WAM), so on a processor that has AVX2 and
// FMA the solver uses this kernel instead: four lanes, fused multiply-add.
// It is compiled for AVX2 only inside its own functions (core/src/qp/
// cholesky.cpp, no Eigen there, so no inline Eigen code is built twice with
// different instruction sets) and called only where the processor reports
// both extensions. Elsewhere ActiveSetQp keeps Eigen's factorisation.
#pragma once

namespace gpmpc::core::qp_detail {

// Whether cholesky_lower_in_place() can run here (x86-64 with AVX2 and FMA).
bool vector_cholesky_available() noexcept;

// Factorises the symmetric positive definite matrix whose lower triangle is
// in a (n × n, column-major, leading dimension lda >= n) in place: a = L Lᵀ
// with L in the lower triangle. The strict upper triangle is neither read
// nor written. Returns n, or the first column whose pivot is not positive
// and finite (the columns before it are factorised, the rest undefined).
// Only where vector_cholesky_available(); allocation-free.
int cholesky_lower_in_place(double* a, int n, int lda) noexcept;

}  // namespace gpmpc::core::qp_detail
