/**
 * @file dynogen_types.h
 * @brief Fixed-width scalar types of the dynogen controller C code.
 *
 * Hand-written. All interfaces of the generated controller use these types and the
 * fixed-width integer types of stdint.h; no plain int or double appears in them.
 * float32_t and float64_t are the IEEE 754 binary32 and binary64 formats (the names
 * follow the CMSIS-DSP convention). Define DYNOGEN_HAVE_FLOAT_TYPEDEFS before
 * including this header when another header (e.g. CMSIS arm_math_types.h) already
 * provides the same two typedefs.
 */
#ifndef DYNOGEN_TYPES_H
#define DYNOGEN_TYPES_H

#include <stdint.h>
#include <stdbool.h>

#ifndef DYNOGEN_HAVE_FLOAT_TYPEDEFS
/** IEEE 754 binary32. */
typedef float float32_t;
/** IEEE 754 binary64. */
typedef double float64_t;
#endif

#endif /* DYNOGEN_TYPES_H */
