/**
 * @file dynogen_lanes.h
 * @brief Pairs of values for the host's SIL loop: two instances of a model stepped at once.
 *
 * The pair steps (`<prefix>_x2_step_<p>`, written by codegen/lanes.py) hold every value of
 * two instances of a model as one GCC/clang vector of two elements, lane 0 and lane 1.
 * + - * / and the comparisons of such vectors are the IEEE 754 operations of each lane,
 * rounded as the scalar ones (no contraction: -ffp-contract=off), so each lane computes
 * the bits of the scalar step. Conditions are masks (all ones or all zeros per lane) and
 * a select is a bitwise blend, which keeps -0.0 and NaN payloads as `c ? a : b` does.
 * The square root and 2^k run per lane through the scalar helpers of dynogen_math.h.
 *
 * Host only: this uses compiler vector extensions (GCC >= 4.8, clang), not MISRA C, and is
 * never part of a target build; the generated target C does not include it.
 */
#ifndef DYNOGEN_LANES_H
#define DYNOGEN_LANES_H

#include "dynogen_types.h"
#include "dynogen_math.h"

#if !defined(__GNUC__)
#error "dynogen_lanes.h needs the vector extensions of GCC or clang"
#endif

typedef float64_t dynogen_v2f64_t __attribute__((vector_size(16)));
typedef float32_t dynogen_v2f32_t __attribute__((vector_size(8)));
/* the masks are what a comparison of two pairs gives (signed integers of the lane width) */
typedef __typeof__((dynogen_v2f64_t){0.0, 0.0} < (dynogen_v2f64_t){0.0, 0.0}) dynogen_m2f64_t;
typedef __typeof__((dynogen_v2f32_t){0.0f, 0.0f} < (dynogen_v2f32_t){0.0f, 0.0f}) dynogen_m2f32_t;

/** @brief The pair (a, b). */
static inline dynogen_v2f64_t dynogen_pair_f64(float64_t a, float64_t b)
{
    const dynogen_v2f64_t v = {a, b};
    return v;
}

static inline dynogen_v2f32_t dynogen_pair_f32(float32_t a, float32_t b)
{
    const dynogen_v2f32_t v = {a, b};
    return v;
}

/** @brief The pair (a, a). */
static inline dynogen_v2f64_t dynogen_splat_f64(float64_t a)
{
    return dynogen_pair_f64(a, a);
}

static inline dynogen_v2f32_t dynogen_splat_f32(float32_t a)
{
    return dynogen_pair_f32(a, a);
}

/** @brief Per lane c ? a : b of reals, as a bitwise blend. */
static inline dynogen_v2f64_t dynogen_lsel_f64(dynogen_m2f64_t c, dynogen_v2f64_t a, dynogen_v2f64_t b)
{
    return (dynogen_v2f64_t)((c & (dynogen_m2f64_t)a) | (~c & (dynogen_m2f64_t)b));
}

static inline dynogen_v2f32_t dynogen_lsel_f32(dynogen_m2f32_t c, dynogen_v2f32_t a, dynogen_v2f32_t b)
{
    return (dynogen_v2f32_t)((c & (dynogen_m2f32_t)a) | (~c & (dynogen_m2f32_t)b));
}

/** @brief Per lane c ? a : b of conditions. */
static inline dynogen_m2f64_t dynogen_lselm_f64(dynogen_m2f64_t c, dynogen_m2f64_t a, dynogen_m2f64_t b)
{
    return (c & a) | (~c & b);
}

static inline dynogen_m2f32_t dynogen_lselm_f32(dynogen_m2f32_t c, dynogen_m2f32_t a, dynogen_m2f32_t b)
{
    return (c & a) | (~c & b);
}

/** @brief Per lane correctly rounded square root (dynogen_sqrt_inline_*). */
static inline dynogen_v2f64_t dynogen_lsqrt_f64(dynogen_v2f64_t x)
{
    return dynogen_pair_f64(dynogen_sqrt_inline_f64(x[0]), dynogen_sqrt_inline_f64(x[1]));
}

static inline dynogen_v2f32_t dynogen_lsqrt_f32(dynogen_v2f32_t x)
{
    return dynogen_pair_f32(dynogen_sqrt_inline_f32(x[0]), dynogen_sqrt_inline_f32(x[1]));
}

/* 2^k of one lane: the clamped helper (exact, the same value as the unclamped variant
 * in its domain); a NaN k, possible only in a lane whose result is not used, reads 2^0. */
static inline float64_t dynogen_lane_pow2i_f64(float64_t k)
{
    return dynogen_pow2i_inline_f64((k == k) ? k : 0.0);
}

static inline float32_t dynogen_lane_pow2i_f32(float32_t k)
{
    return dynogen_pow2i_inline_f32((k == k) ? k : 0.0f);
}

/** @brief Per lane exact 2^k. */
static inline dynogen_v2f64_t dynogen_lpow2i_f64(dynogen_v2f64_t k)
{
    return dynogen_pair_f64(dynogen_lane_pow2i_f64(k[0]), dynogen_lane_pow2i_f64(k[1]));
}

static inline dynogen_v2f32_t dynogen_lpow2i_f32(dynogen_v2f32_t k)
{
    return dynogen_pair_f32(dynogen_lane_pow2i_f32(k[0]), dynogen_lane_pow2i_f32(k[1]));
}

#endif /* DYNOGEN_LANES_H */
