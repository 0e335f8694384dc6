/**
 * @file xcp_vectors.h
 * @brief The input vector set the XCP build plays through the control loop, one row
 *        per control step, in a loop: the bit patterns of the model's inputs in
 *        declaration order (FW_CTRL_N_IN words per row; uint32 for f32, uint64 for
 *        f64).
 *
 * The table (xcp_vectors.c) is written into the build folder by
 * `python -m dynogen.a2l.vector_table` from the model's own vector set.
 */
#ifndef FW_XCP_VECTORS_H
#define FW_XCP_VECTORS_H

#include <stdint.h>

#include "fw_ctrl.h"

#if defined(FW_PRECISION_F32)
typedef uint32_t xcp_vector_word_t;     /**< bits of one float32_t */
#else
typedef uint64_t xcp_vector_word_t;     /**< bits of one float64_t */
#endif

/** The table. */
typedef struct
{
    uint32_t rows;                      /**< rows (>= 1) */
    const xcp_vector_word_t *words;     /**< rows * FW_CTRL_N_IN words, row by row */
} xcp_vector_set_t;

/** The vector set of the image (xcp_vectors.c). */
extern const xcp_vector_set_t xcp_vector_set;

#endif /* FW_XCP_VECTORS_H */
