/**
 * @file dynogen_math.h
 * @brief Exact, portable helpers used by the generated controller instead of libm.
 *
 * Hand-written. The generated C expands exp() from + - * / and two exact functions,
 * floor and 2^k, so it computes the same bits with every C library and on every target.
 * Their Python twins in the reference model (dynogen.ops) are math.floor and
 * math.ldexp(1.0, k), which give the same results on the documented domains:
 *  - floor truncates with a conversion to int32_t (defined for |x| < 2^31) and steps
 *    down by one where truncation rounded a negative value up;
 *  - 2^k is one product of two entries of constant power-of-two tables, indexed by
 *    the high and low bits of k + bias: 2^(k - b) * 2^b. A product of two powers of
 *    two whose result is representable is exact.
 * No libm, no type punning.
 *
 * Each function is defined here once, `static inline` (the `_inline_` names): the
 * generated step calls these, so the compiler expands them in place and the step makes
 * no calls that clobber registers. dynogen_math.c gives the same functions external
 * linkage under the plain names (dynogen_floor_f64, ...) for callers that link them.
 * The `_pow2i_nonpos_` variants (inline only) omit the range clamp: the emitter calls
 * them only where it proves from the graph that k is a non-NaN value in [-b, 0].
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

/** @brief dynogen_floor_f64(), expanded in place by the compiler (same domain and result). */
static inline float64_t dynogen_floor_inline_f64(float64_t x)
{
    const int32_t truncated = (int32_t)x;            /* toward zero; |x| < 2^31 */
    const float64_t t = (float64_t)truncated;        /* exact: |truncated| < 2^53 */
    const float64_t below = t - 1.0;
    const float64_t result = (t > x) ? below : t;
    return result;
}

/** @brief dynogen_floor_f32(), expanded in place by the compiler (same domain and result). */
static inline float32_t dynogen_floor_inline_f32(float32_t x)
{
    const int32_t truncated = (int32_t)x;            /* toward zero; |x| < 2^31 */
    /* exact: a float32 of magnitude >= 2^24 is an integer, so truncated == x there */
    const float32_t t = (float32_t)truncated;
    const float32_t below = t - 1.0f;
    const float32_t result = (t > x) ? below : t;
    return result;
}

/**
 * @brief 2^k by two exact table lookups: 2^(k - b) * 2^b.
 * @param[in] k  integer value; domain -1024 <= k <= 1023 (k + 1024 indexes the tables), not NaN
 * @return 2^k, exact
 */
static inline float64_t dynogen_pow2i_lookup_f64(float64_t k)
{
    /* 2^(64 i - 1024), i = 0..31 (2^-1024 is subnormal, and exactly representable) */
    static const float64_t high[32] = {
        5.562684646268003e-309, 1.0261342003245941e-289, 1.8928834978668395e-270,
        3.491753744649773e-251, 6.441148769597133e-232, 1.188182228934475e-212,
        2.191809349008403e-193, 4.043174611952195e-174, 7.458340731200207e-155,
        1.3758210268297398e-135, 2.5379418373156492e-116, 4.6816763546921983e-97,
        8.636168555094445e-78, 1.5930919111324523e-58, 2.938735877055719e-39,
        5.421010862427522e-20, 1.0, 1.8446744073709552e+19,
        3.402823669209385e+38, 6.277101735386681e+57, 1.157920892373162e+77,
        2.13598703592091e+96, 3.940200619639448e+115, 7.268387242956069e+134,
        1.3407807929942597e+154, 2.4733040147310453e+173, 4.562440617622195e+192,
        8.416217442477398e+211, 1.552518092300709e+231, 2.863890391847496e+250,
        5.282945311356653e+269, 9.7453140114e+288
    };
    /* 2^i, i = 0..63 */
    static const float64_t low[64] = {
        1.0, 2.0, 4.0, 8.0,
        16.0, 32.0, 64.0, 128.0,
        256.0, 512.0, 1024.0, 2048.0,
        4096.0, 8192.0, 16384.0, 32768.0,
        65536.0, 131072.0, 262144.0, 524288.0,
        1048576.0, 2097152.0, 4194304.0, 8388608.0,
        16777216.0, 33554432.0, 67108864.0, 134217728.0,
        268435456.0, 536870912.0, 1073741824.0, 2147483648.0,
        4294967296.0, 8589934592.0, 17179869184.0, 34359738368.0,
        68719476736.0, 137438953472.0, 274877906944.0, 549755813888.0,
        1099511627776.0, 2199023255552.0, 4398046511104.0, 8796093022208.0,
        17592186044416.0, 35184372088832.0, 70368744177664.0, 140737488355328.0,
        281474976710656.0, 562949953421312.0, 1125899906842624.0, 2251799813685248.0,
        4503599627370496.0, 9007199254740992.0, 1.8014398509481984e+16, 3.602879701896397e+16,
        7.205759403792794e+16, 1.4411518807585587e+17, 2.8823037615171174e+17, 5.764607523034235e+17,
        1.152921504606847e+18, 2.305843009213694e+18, 4.611686018427388e+18, 9.223372036854776e+18
    };
    const float64_t biased = k + 1024.0;
    const uint32_t j = (uint32_t)biased;               /* exact: an integer in the table range */
    const float64_t result = high[j >> 6u] * low[j & 63u];   /* 2^(k - b) * 2^b, exact */
    return result;
}

/** @brief dynogen_pow2i_f64(), expanded in place by the compiler (same domain and result). */
static inline float64_t dynogen_pow2i_inline_f64(float64_t k)
{
    const float64_t above = (k < -1024.0) ? -1024.0 : k;
    const float64_t clamped = (above > 1023.0) ? 1023.0 : above;
    const float64_t result = dynogen_pow2i_lookup_f64(clamped);
    return result;
}

/**
 * @brief 2^k without the range clamp of dynogen_pow2i_inline_f64() (same lookup, same result).
 * @param[in] k  integer value; domain -1024 <= k <= 0 (k + 1024 indexes the tables), not NaN
 * @return 2^k, exact (2^k for k < -1022 is subnormal, and exactly representable)
 */
static inline float64_t dynogen_pow2i_nonpos_inline_f64(float64_t k)
{
    const float64_t result = dynogen_pow2i_lookup_f64(k);
    return result;
}

/**
 * @brief 2^k by two exact table lookups: 2^(k - b) * 2^b.
 * @param[in] k  integer value; domain -128 <= k <= 127 (k + 128 indexes the tables), not NaN
 * @return 2^k, exact
 */
static inline float32_t dynogen_pow2i_lookup_f32(float32_t k)
{
    /* 2^(16 i - 128), i = 0..15 (2^-128 is subnormal, and exactly representable) */
    static const float32_t high[16] = {
        2.938736e-39f, 1.92593e-34f, 1.2621775e-29f, 8.271806e-25f,
        5.421011e-20f, 3.5527137e-15f, 2.3283064e-10f, 1.5258789e-05f,
        1.0f, 65536.0f, 4.2949673e+09f, 2.8147498e+14f,
        1.8446744e+19f, 1.2089258e+24f, 7.9228163e+28f, 5.192297e+33f
    };
    /* 2^i, i = 0..15 */
    static const float32_t low[16] = {
        1.0f, 2.0f, 4.0f, 8.0f, 16.0f, 32.0f, 64.0f, 128.0f,
        256.0f, 512.0f, 1024.0f, 2048.0f, 4096.0f, 8192.0f, 16384.0f, 32768.0f
    };
    const float32_t biased = k + 128.0f;
    const uint32_t j = (uint32_t)biased;               /* exact: an integer in the table range */
    const float32_t result = high[j >> 4u] * low[j & 15u];   /* 2^(k - b) * 2^b, exact */
    return result;
}

/** @brief dynogen_pow2i_f32(), expanded in place by the compiler (same domain and result). */
static inline float32_t dynogen_pow2i_inline_f32(float32_t k)
{
    const float32_t above = (k < -128.0f) ? -128.0f : k;
    const float32_t clamped = (above > 127.0f) ? 127.0f : above;
    const float32_t result = dynogen_pow2i_lookup_f32(clamped);
    return result;
}

/**
 * @brief 2^k without the range clamp of dynogen_pow2i_inline_f32() (same lookup, same result).
 * @param[in] k  integer value; domain -128 <= k <= 0 (k + 128 indexes the tables), not NaN
 * @return 2^k, exact (2^k for k < -126 is subnormal, and exactly representable)
 */
static inline float32_t dynogen_pow2i_nonpos_inline_f32(float32_t k)
{
    const float32_t result = dynogen_pow2i_lookup_f32(k);
    return result;
}

#endif /* DYNOGEN_MATH_H */
