/**
 * @file dynogen_math.h
 * @brief Exact, portable powers of two used by the generated models instead of libm, and
 *        the selects and logic the generated code calls.
 *
 * Hand-written. The generated C expands exp() from + - * / and one exact function, 2^k
 * for an integer-valued k, so it computes the same bits with every C library and on
 * every target. Its Python twin in the reference model (dynogen.ops) is
 * math.ldexp(1.0, k), which gives the same results on the documented domains:
 *  - dynogen_pow2i_*: k clamped to [-b, b - 1], then one product of two entries of
 *    constant power-of-two tables, indexed by the high and low bits of k + b:
 *    2^(k - b) * 2^b. A product of two powers of two whose result is representable is
 *    exact.
 *  - dynogen_pow2i_nonpos_*: k in [-128, 0] (the exp of a non-positive argument) without
 *    the clamp, one entry of a table indexed by -k. The emitter calls these only where
 *    it proves from the graph that k is a non-NaN value in [-128, 0].
 * No libm, no type punning.
 *
 * One exception, the square root: IEEE 754 requires it correctly rounded, so it gives
 * the same bits on every conforming target (the reference model's math.sqrt, numpy's
 * float32 sqrt). dynogen_sqrt_inline_* use gcc's and clang's __builtin_sqrt/_sqrtf
 * (C99 sqrt/sqrtf of <math.h> with other compilers): compiled with -fno-math-errno
 * (nothing reads errno) they are the instruction at every optimisation level (SQRTSD /
 * SQRTSS on x86-64, VSQRT.F64 on the Cortex-M7, VSQRT.F32 on the M4F and M7) and no
 * libm symbol is referenced. Without the flag the compilers add a call of the library
 * function for a negative argument (to set errno), which the symbol gate reports.
 * Binary64 on the single-precision M4F has no instruction: there the library's
 * (correctly rounded) sqrt is called.
 *
 * Each function is defined here once, `static inline` (the `_inline_` names): the
 * generated step calls these, so the compiler expands them in place and the step makes
 * no calls that clobber registers. dynogen_math.c gives the same functions external
 * linkage under the plain names (dynogen_pow2i_f64, ...) for callers that link them.
 */
#ifndef DYNOGEN_MATH_H
#define DYNOGEN_MATH_H

#include "dynogen_types.h"

#if !defined(__GNUC__)
#include <math.h>
#endif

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

/**
 * @brief Exact power of two 2^k of a non-positive k, binary64 (no range clamp).
 * @param[in] k  integer value; domain -128 <= k <= 0, not NaN
 * @return 2^k, exact
 */
float64_t dynogen_pow2i_nonpos_f64(float64_t k);

/**
 * @brief Exact power of two 2^k of a non-positive k, binary32 (no range clamp).
 * @param[in] k  integer value; domain -128 <= k <= 0, not NaN
 * @return 2^k, exact
 */
float32_t dynogen_pow2i_nonpos_f32(float32_t k);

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
 * @brief 2^k for a non-positive k, without a range clamp: one exact table lookup, 2^-j, j = -k.
 * @param[in] k  integer value; domain -128 <= k <= 0, not NaN
 * @return 2^k, exact
 */
static inline float64_t dynogen_pow2i_nonpos_inline_f64(float64_t k)
{
    /* 2^-i, i = 0..128 */
    static const float64_t negative_power[129] = {
        1.0, 0.5, 0.25, 0.125,
        0.0625, 0.03125, 0.015625, 0.0078125,
        0.00390625, 0.001953125, 0.0009765625, 0.00048828125,
        0.000244140625, 0.0001220703125, 6.103515625e-05, 3.0517578125e-05,
        1.52587890625e-05, 7.62939453125e-06, 3.814697265625e-06, 1.9073486328125e-06,
        9.5367431640625e-07, 4.76837158203125e-07, 2.384185791015625e-07, 1.1920928955078125e-07,
        5.960464477539063e-08, 2.9802322387695312e-08, 1.4901161193847656e-08, 7.450580596923828e-09,
        3.725290298461914e-09, 1.862645149230957e-09, 9.313225746154785e-10, 4.656612873077393e-10,
        2.3283064365386963e-10, 1.1641532182693481e-10, 5.820766091346741e-11, 2.9103830456733704e-11,
        1.4551915228366852e-11, 7.275957614183426e-12, 3.637978807091713e-12, 1.8189894035458565e-12,
        9.094947017729282e-13, 4.547473508864641e-13, 2.2737367544323206e-13, 1.1368683772161603e-13,
        5.684341886080802e-14, 2.842170943040401e-14, 1.4210854715202004e-14, 7.105427357601002e-15,
        3.552713678800501e-15, 1.7763568394002505e-15, 8.881784197001252e-16, 4.440892098500626e-16,
        2.220446049250313e-16, 1.1102230246251565e-16, 5.551115123125783e-17, 2.7755575615628914e-17,
        1.3877787807814457e-17, 6.938893903907228e-18, 3.469446951953614e-18, 1.734723475976807e-18,
        8.673617379884035e-19, 4.336808689942018e-19, 2.168404344971009e-19, 1.0842021724855044e-19,
        5.421010862427522e-20, 2.710505431213761e-20, 1.3552527156068805e-20, 6.776263578034403e-21,
        3.3881317890172014e-21, 1.6940658945086007e-21, 8.470329472543003e-22, 4.235164736271502e-22,
        2.117582368135751e-22, 1.0587911840678754e-22, 5.293955920339377e-23, 2.6469779601696886e-23,
        1.3234889800848443e-23, 6.617444900424222e-24, 3.308722450212111e-24, 1.6543612251060553e-24,
        8.271806125530277e-25, 4.1359030627651384e-25, 2.0679515313825692e-25, 1.0339757656912846e-25,
        5.169878828456423e-26, 2.5849394142282115e-26, 1.2924697071141057e-26, 6.462348535570529e-27,
        3.2311742677852644e-27, 1.6155871338926322e-27, 8.077935669463161e-28, 4.0389678347315804e-28,
        2.0194839173657902e-28, 1.0097419586828951e-28, 5.048709793414476e-29, 2.524354896707238e-29,
        1.262177448353619e-29, 6.310887241768095e-30, 3.1554436208840472e-30, 1.5777218104420236e-30,
        7.888609052210118e-31, 3.944304526105059e-31, 1.9721522630525295e-31, 9.860761315262648e-32,
        4.930380657631324e-32, 2.465190328815662e-32, 1.232595164407831e-32, 6.162975822039155e-33,
        3.0814879110195774e-33, 1.5407439555097887e-33, 7.703719777548943e-34, 3.851859888774472e-34,
        1.925929944387236e-34, 9.62964972193618e-35, 4.81482486096809e-35, 2.407412430484045e-35,
        1.2037062152420224e-35, 6.018531076210112e-36, 3.009265538105056e-36, 1.504632769052528e-36,
        7.52316384526264e-37, 3.76158192263132e-37, 1.88079096131566e-37, 9.4039548065783e-38,
        4.70197740328915e-38, 2.350988701644575e-38, 1.1754943508222875e-38, 5.877471754111438e-39,
        2.938735877055719e-39
    };
    const uint32_t j = (uint32_t)(-k);                 /* exact: an integer in [0, 128] */
    const float64_t result = negative_power[j];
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
 * @brief 2^k for a non-positive k, without a range clamp: one exact table lookup, 2^-j, j = -k.
 * @param[in] k  integer value; domain -128 <= k <= 0, not NaN
 * @return 2^k, exact (2^k for k < -126 is subnormal, and exactly representable)
 */
static inline float32_t dynogen_pow2i_nonpos_inline_f32(float32_t k)
{
    /* 2^-i, i = 0..128 */
    static const float32_t negative_power[129] = {
        1.0f, 0.5f, 0.25f, 0.125f, 0.0625f, 0.03125f,
        0.015625f, 0.0078125f, 0.00390625f, 0.001953125f, 0.0009765625f, 0.00048828125f,
        0.00024414062f, 0.00012207031f, 6.1035156e-05f, 3.0517578e-05f, 1.5258789e-05f, 7.6293945e-06f,
        3.8146973e-06f, 1.9073486e-06f, 9.536743e-07f, 4.7683716e-07f, 2.3841858e-07f, 1.1920929e-07f,
        5.9604645e-08f, 2.9802322e-08f, 1.4901161e-08f, 7.450581e-09f, 3.7252903e-09f, 1.8626451e-09f,
        9.313226e-10f, 4.656613e-10f, 2.3283064e-10f, 1.1641532e-10f, 5.820766e-11f, 2.910383e-11f,
        1.4551915e-11f, 7.275958e-12f, 3.637979e-12f, 1.8189894e-12f, 9.094947e-13f, 4.5474735e-13f,
        2.2737368e-13f, 1.1368684e-13f, 5.684342e-14f, 2.842171e-14f, 1.4210855e-14f, 7.1054274e-15f,
        3.5527137e-15f, 1.7763568e-15f, 8.881784e-16f, 4.440892e-16f, 2.220446e-16f, 1.110223e-16f,
        5.551115e-17f, 2.7755576e-17f, 1.3877788e-17f, 6.938894e-18f, 3.469447e-18f, 1.7347235e-18f,
        8.6736174e-19f, 4.3368087e-19f, 2.1684043e-19f, 1.0842022e-19f, 5.421011e-20f, 2.7105054e-20f,
        1.3552527e-20f, 6.7762636e-21f, 3.3881318e-21f, 1.6940659e-21f, 8.4703295e-22f, 4.2351647e-22f,
        2.1175824e-22f, 1.0587912e-22f, 5.293956e-23f, 2.646978e-23f, 1.323489e-23f, 6.617445e-24f,
        3.3087225e-24f, 1.6543612e-24f, 8.271806e-25f, 4.135903e-25f, 2.0679515e-25f, 1.0339758e-25f,
        5.169879e-26f, 2.5849394e-26f, 1.2924697e-26f, 6.4623485e-27f, 3.2311743e-27f, 1.6155871e-27f,
        8.077936e-28f, 4.038968e-28f, 2.019484e-28f, 1.009742e-28f, 5.04871e-29f, 2.524355e-29f,
        1.2621775e-29f, 6.3108872e-30f, 3.1554436e-30f, 1.5777218e-30f, 7.888609e-31f, 3.9443045e-31f,
        1.9721523e-31f, 9.8607613e-32f, 4.9303807e-32f, 2.4651903e-32f, 1.2325952e-32f, 6.162976e-33f,
        3.081488e-33f, 1.540744e-33f, 7.70372e-34f, 3.85186e-34f, 1.92593e-34f, 9.62965e-35f,
        4.814825e-35f, 2.4074124e-35f, 1.2037062e-35f, 6.018531e-36f, 3.0092655e-36f, 1.5046328e-36f,
        7.523164e-37f, 3.761582e-37f, 1.880791e-37f, 9.403955e-38f, 4.7019774e-38f, 2.3509887e-38f,
        1.1754944e-38f, 5.877472e-39f, 2.938736e-39f
    };
    const uint32_t j = (uint32_t)(-k);                 /* exact: an integer in [0, 128] */
    const float32_t result = negative_power[j];
    return result;
}

/**
 * @brief Correctly rounded square root, binary64 (C99 sqrt; see the file comment).
 * @param[in] x  value; domain x >= 0 (NaN below)
 * @return sqrt(x), correctly rounded
 */
static inline float64_t dynogen_sqrt_inline_f64(float64_t x)
{
#if defined(__GNUC__)
    return __builtin_sqrt(x);
#else
    return sqrt(x);
#endif
}

/**
 * @brief Correctly rounded square root, binary32 (C99 sqrtf; see the file comment).
 * @param[in] x  value; domain x >= 0 (NaN below)
 * @return sqrt(x), correctly rounded
 */
static inline float32_t dynogen_sqrt_inline_f32(float32_t x)
{
#if defined(__GNUC__)
    return __builtin_sqrtf(x);
#else
    return sqrtf(x);
#endif
}

/*
 * Selects and logic of the generated code, `static inline` so every generated source
 * shares one definition (no two files define an internal identifier of the same name,
 * MISRA C:2012 rule 5.9) and the compiler expands them in place. They are functions,
 * not inline operators: cppcheck's value-flow analysis (run by the MISRA gate) is
 * superlinear in the number of inline ?:, && and || in one function. The select is a
 * real `c ? a : b` with a fixed operand order (no arithmetic, so -0.0 stays -0.0).
 */

/* The real selects below are left out where a host build brings its own of the same
 * value (DYNOGEN_REAL_SELECTS_DEFINED: `dynogen sil`'s dynogen_sil_selects.h). */
#ifndef DYNOGEN_REAL_SELECTS_DEFINED
/* select c ? a : b (the model's where / if_else) */
static inline float64_t dynogen_sel_f64(bool c, float64_t a, float64_t b)
{
    return c ? a : b;
}
#endif

/* select c ? a : b of unsigned integers (status bits) */
static inline uint32_t dynogen_selu_f64(bool c, uint32_t a, uint32_t b)
{
    return c ? a : b;
}

/* select c ? a : b of conditions */
static inline bool dynogen_selc_f64(bool c, bool a, bool b)
{
    return c ? a : b;
}

/* logical and (both operands are plain values) */
static inline bool dynogen_and_f64(bool a, bool b)
{
    return a && b;
}

/* logical or (both operands are plain values) */
static inline bool dynogen_or_f64(bool a, bool b)
{
    return a || b;
}

/* logical not */
static inline bool dynogen_not_f64(bool a)
{
    return !a;
}

#ifndef DYNOGEN_REAL_SELECTS_DEFINED
/* select c ? a : b (the model's where / if_else) */
static inline float32_t dynogen_sel_f32(bool c, float32_t a, float32_t b)
{
    return c ? a : b;
}
#endif

/* select c ? a : b of unsigned integers (status bits) */
static inline uint32_t dynogen_selu_f32(bool c, uint32_t a, uint32_t b)
{
    return c ? a : b;
}

/* select c ? a : b of conditions */
static inline bool dynogen_selc_f32(bool c, bool a, bool b)
{
    return c ? a : b;
}

/* logical and (both operands are plain values) */
static inline bool dynogen_and_f32(bool a, bool b)
{
    return a && b;
}

/* logical or (both operands are plain values) */
static inline bool dynogen_or_f32(bool a, bool b)
{
    return a || b;
}

/* logical not */
static inline bool dynogen_not_f32(bool a)
{
    return !a;
}

#endif /* DYNOGEN_MATH_H */
