/**
 * @file dynogen_math.c
 * @brief External definitions of the exact power-of-two helpers.
 *
 * Hand-written. The functions are defined once, static inline, in dynogen_math.h
 * (how they work and their domains are documented there); this file gives them
 * external linkage for callers that link them rather than include them.
 */
#include "dynogen_math.h"

float64_t dynogen_pow2i_f64(float64_t k)
{
    return dynogen_pow2i_inline_f64(k);
}

float32_t dynogen_pow2i_f32(float32_t k)
{
    return dynogen_pow2i_inline_f32(k);
}

float64_t dynogen_pow2i_nonpos_f64(float64_t k)
{
    return dynogen_pow2i_nonpos_inline_f64(k);
}

float32_t dynogen_pow2i_nonpos_f32(float32_t k)
{
    return dynogen_pow2i_nonpos_inline_f32(k);
}
