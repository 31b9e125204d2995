#pragma once
// SIMD across elements, for the kernels that run four elements side by side.
//
// Lanes4: four doubles as one value (the GCC / clang vector extension); + - * / act lane by
// lane with each lane's IEEE result exactly the scalar one, so a batched kernel written in it
// computes every element as its scalar form would, operation for operation. GCC maps it onto one
// AVX2 register or two SSE2 ones, whichever the function is compiled for.
//
// CELLSPREAD_SIMD_CLONES, written before such a function: GCC on x86-64 then compiles it twice,
// for AVX2 and for the build's baseline (SSE2), and the loader picks one by the CPU it runs on
// (an ifunc, resolved once at start-up). The release build stays portable and still runs four
// doubles per instruction where the CPU can. AVX2 without FMA on purpose: no multiply-add
// contraction, so a result does not depend on which clone ran, bit for bit the same on every
// x86-64 CPU. Empty where the build already targets AVX2 (the avx2 preset), under clang (no
// clones of templates) and off x86-64.

namespace cellspread {

/// Aligned to its size explicitly: left to itself GCC gives a 32-byte vector type the largest
/// alignment of the baseline ISA (16 bytes under SSE2), while the AVX2 clone's aligned loads need 32.
using Lanes4 = double __attribute__((vector_size(4 * sizeof(double)), aligned(4 * sizeof(double))));
static_assert(alignof(Lanes4) == 4 * sizeof(double));

/// A dim-vector of four elements side by side, with the + and - the monomial transforms use
/// (fem/q1_modes.hpp: monomial_analysis, monomial_synthesis take any such value).
template <int dim>
struct LaneVector {
  Lanes4 component[dim];
};

template <int dim>
[[gnu::always_inline]] inline LaneVector<dim> operator+(const LaneVector<dim>& a, const LaneVector<dim>& b) {
  LaneVector<dim> sum;
  for (int c = 0; c < dim; ++c) sum.component[c] = a.component[c] + b.component[c];
  return sum;
}

template <int dim>
[[gnu::always_inline]] inline LaneVector<dim> operator-(const LaneVector<dim>& a, const LaneVector<dim>& b) {
  LaneVector<dim> difference;
  for (int c = 0; c < dim; ++c) difference.component[c] = a.component[c] - b.component[c];
  return difference;
}

}  // namespace cellspread

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__AVX2__)
#define CELLSPREAD_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CELLSPREAD_SIMD_CLONES
#endif
