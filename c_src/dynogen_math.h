/**
 * @file dynogen_math.h
 * @brief Exact, portable helpers used by the generated controller instead of libm.
 *
 * Hand-written. The generated C expands exp() from + - * / and these two exact
 * functions, so it computes the same bits with every C library and on every target.
 * Their Python twins in the reference model (dynogen.ops) are math.floor and
 * math.ldexp(1.0, k), which give the same results on the documented domains.
 */
#ifndef DYNOGEN_MATH_H
#define DYNOGEN_MATH_H

#include "dynogen_types.h"

/**
 * @brief Largest integer value not greater than x (floor), binary64.
 * @param[in] x  argument; domain |x| < 2^31 (the conversion to int32_t must be defined)
 * @return floor(x); floor(-0.0) is +0.0, as Python's math.floor gives
 */
float64_t dynogen_floor_f64(float64_t x);

/**
 * @brief Largest integer value not greater than x (floor), binary32.
 * @param[in] x  argument; domain |x| < 2^31
 * @return floor(x); floor(-0.0f) is +0.0f
 */
float32_t dynogen_floor_f32(float32_t x);

/**
 * @brief Exact power of two 2^k, binary64.
 * @param[in] k  integer value; domain -1022 <= k <= 1023 (2^k a normal number)
 * @return 2^k, exact; k is clamped to [-1024, 1023] (2^-1024 below the domain)
 */
float64_t dynogen_pow2i_f64(float64_t k);

/**
 * @brief Exact power of two 2^k, binary32.
 * @param[in] k  integer value; domain -126 <= k <= 127 (2^k a normal number)
 * @return 2^k, exact; k is clamped to [-128, 127] (2^-128 below the domain)
 */
float32_t dynogen_pow2i_f32(float32_t k);

#endif /* DYNOGEN_MATH_H */
