/**
 * @file dynogen_sil_selects.h
 * @brief The real selects of the generated scalar steps as branches, for the host's SIL loop.
 *
 * `dynogen sil` compiles the generated C with `-include dynogen_sil_selects.h`: these
 * definitions replace dynogen_math.h's `dynogen_sel_f64` / `dynogen_sel_f32` (the same
 * value, c ? a : b, a or b unchanged, -0.0 and NaN payloads included), written so the
 * compiler keeps a branch instead of turning the select into a blend. A blend makes
 * every select a data dependence: chains of them (the tables' lookups, the clamps of
 * the VCU and the tyres) then lie on the loop's critical path. A branch the predictor
 * gets right costs nothing on that path; in the bench loop the conditions change
 * rarely (about 11 % faster measured with clang -O3 -march=native,
 * benchmarks/sil_bench.py). The empty volatile asm is what keeps the branch: a
 * compiler does not if-convert a block with a side effect it cannot see through.
 *
 * Host only (a GCC/clang extension); never part of a target build or the MISRA gate.
 */
#ifndef DYNOGEN_SIL_SELECTS_H
#define DYNOGEN_SIL_SELECTS_H

#include "dynogen_types.h"

#if !defined(__GNUC__)
#error "dynogen_sil_selects.h needs GCC or clang"
#endif

#define DYNOGEN_REAL_SELECTS_DEFINED 1

static inline float64_t dynogen_sel_f64(bool c, float64_t a, float64_t b)
{
    if (c) {
        __asm__ volatile("");
        return a;
    }
    return b;
}

static inline float32_t dynogen_sel_f32(bool c, float32_t a, float32_t b)
{
    if (c) {
        __asm__ volatile("");
        return a;
    }
    return b;
}

#endif /* DYNOGEN_SIL_SELECTS_H */
