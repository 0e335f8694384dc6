/* Deliberately faulty C for tests/test_prove.py: each function holds one run-time error
 * of a kind the proof must find, reached on part of its input domain only (so Eva's
 * alarm is "unknown" and the analysis goes on to the next one). Hand-written; never
 * part of a build. */
#include <math.h>
#include <stdint.h>
#include "__fc_builtin.h"
#include "dynogen_math.h"

static const float64_t dynogen_test_table[4] = {1.0, 2.0, 4.0, 8.0};

/* index_bound: j in [0, 4] reads one past the table */
static float64_t dynogen_test_index(void)
{
    const uint32_t j = Frama_C_unsigned_int_interval(0u, 4u);
    return dynogen_test_table[j];
}

/* float_to_int: a NaN reaching the clamp-free power of two (its domain excludes NaN) */
static float64_t dynogen_test_nan_to_int(void)
{
    const int which = Frama_C_int_interval(0, 1);
    const float64_t k = (which == 0) ? -3.0 : (float64_t)NAN;
    return dynogen_pow2i_nonpos_inline_f64(k);
}

/* initialization: a local written on one branch only */
static float64_t dynogen_test_uninitialised(void)
{
    float64_t x;
    if (Frama_C_int_interval(0, 1) == 0) {
        x = 1.0;
    } else {
        /* x not written */
    }
    return x;
}

/* unsigned_overflow: a status word summed from flags that may wrap */
static uint32_t dynogen_test_status_wrap(void)
{
    const uint32_t a = Frama_C_unsigned_int_interval(0u, 4294967295u);
    return a + 16u;
}

/* shift: a shift by up to 40 bits of a 32-bit word */
static uint32_t dynogen_test_shift(void)
{
    const uint32_t n = Frama_C_unsigned_int_interval(0u, 40u);
    return 1u << n;
}

int main(void)
{
    float64_t sum = dynogen_test_index();
    sum = sum + dynogen_test_nan_to_int();
    sum = sum + dynogen_test_uninitialised();
    const uint32_t word = dynogen_test_status_wrap();
    const uint32_t bit = dynogen_test_shift();
    Frama_C_show_each_dynogen_step_returned(sum, word, bit);
    return 0;
}
