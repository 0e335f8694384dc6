/**
 * @file pil.h
 * @brief Processor-in-the-loop build: vector player and result recorder.
 *
 * File formats (little-endian) are documented in python/dynogen/verify/vectors.py,
 * which writes the vector file and reads the result file. One input record holds the
 * model's inputs in declaration order (FW_CTRL_N_IN reals). The layout of one result
 * record is fixed by pil_pack_record() below: the real outputs in declaration order
 * (fw_ctrl_out_values), the status as uint32 (if the model has one), then every state
 * element in declaration order, arrays row-major.
 */
#ifndef FW_PIL_H
#define FW_PIL_H

#include <stdbool.h>
#include <stdint.h>

#include "fw_ctrl.h"

/** Inputs per step: the model's, in declaration order. */
#define PIL_N_INPUTS (FW_CTRL_N_IN)
/** Steps per chunk: vectors are read and results written one chunk at a time. */
#define PIL_CHUNK_STEPS (128u)
/** Most sequences in one vector file. */
#define PIL_MAX_SEQUENCES (4096u)
/** Bytes of one real. */
#define PIL_REAL_BYTES ((uint32_t)sizeof(fw_real_t))
/** Bytes of one input record. */
#define PIL_IN_RECORD_BYTES (PIL_N_INPUTS * PIL_REAL_BYTES)
/** Bytes of the output kinds in the result header (one per output, padded to 4). */
#define PIL_KINDS_BYTES ((((FW_CTRL_N_OUT_REALS + FW_CTRL_HAS_STATUS) + 3u) / 4u) * 4u)
/** Upper bound of one result record (the packed record has no padding). */
#define PIL_OUT_RECORD_MAX ((uint32_t)(sizeof(fw_ctrl_out_t) + sizeof(fw_ctrl_state_t)))

/** Exit status of the PIL image (the emulator's exit status). */
#define PIL_EXIT_OK       (0u)   /**< all vectors run, results written */
#define PIL_EXIT_VECTORS  (2u)   /**< vector file missing, unreadable or malformed */
#define PIL_EXIT_FAULT    (3u)   /**< processor fault, reported on the console */
#define PIL_EXIT_RESULTS  (4u)   /**< result file cannot be written */
#define PIL_EXIT_TIMER    (5u)   /**< the control timer cannot be started at ts */

/* ---- hal_pil.c: the HAL's sensor/actuator side fed from the vector buffer ---- */

/** @return the input buffer: PIL_CHUNK_STEPS records of PIL_N_INPUTS reals */
fw_real_t *pil_hal_input_buffer(void);
/** @return the result buffer: PIL_CHUNK_STEPS records of pil_record_bytes() */
const uint8_t *pil_hal_record_buffer(void);
/**
 * @brief Play n_steps input records through the control loop from the next tick on;
 *        the timer is stopped by the tick that records the last one.
 * @param[in] n_steps 1 .. PIL_CHUNK_STEPS
 */
void pil_hal_arm(uint32_t n_steps);
/** @return true when the armed steps have all been recorded */
bool pil_hal_done(void);

/**
 * @brief Step an instance through the first n_steps input records of the buffer,
 *        outside the control loop (the thread-mode stack probe). In its own file, so
 *        never inlined: its frame, which holds the input and output structs, lies
 *        between the caller and the steps.
 * @param[in,out] instance controller instance
 * @param[in]     n_steps  records to play, 0 .. PIL_CHUNK_STEPS
 * @return the stack pointer at the calls of the step (the reference of its depth)
 */
uint32_t pil_hal_replay(fw_ctrl_t *instance, uint32_t n_steps);

/* ---- pil_io.c: packing ---- */

/** @return number of controller outputs (reals and status) */
uint32_t pil_n_outputs(void);
/**
 * @brief Output kinds of the result header: 'f' per real output, 'u' for the status
 *        (if any), zero padding to a multiple of 4 bytes.
 * @param[out] dst PIL_KINDS_BYTES bytes
 */
void pil_put_output_kinds(uint8_t *dst);
/** @return number of state elements */
uint32_t pil_n_state(void);
/** @return number of parameter elements */
uint32_t pil_n_params(void);
/** @return bytes of one packed result record */
uint32_t pil_record_bytes(void);
/**
 * @brief Pack one result record.
 * @param[out] dst   at least pil_record_bytes() bytes
 * @param[in]  out   outputs of the step
 * @param[in]  state state after the step
 */
void pil_pack_record(uint8_t *dst, const fw_ctrl_out_t *out, const fw_ctrl_state_t *state);
/**
 * @brief Pack the parameters, flattened in declaration order.
 * @param[out] dst    at least pil_n_params() * PIL_REAL_BYTES bytes
 * @param[in]  params parameters
 */
void pil_pack_params(uint8_t *dst, const fw_ctrl_params_t *params);
/** @brief Store v little-endian. @param[out] dst 4 bytes @param[in] v value */
void pil_put_u32(uint8_t *dst, uint32_t v);
/** @brief Load a little-endian uint32. @param[in] src 4 bytes @return value */
uint32_t pil_get_u32(const uint8_t *src);

/* ---- stack_probe.c: stack painting ---- */

/** Fill the unused stack below the caller's frame with the paint pattern. */
void pil_stack_paint(void);
/**
 * @brief Deepest stack use since the last pil_stack_paint().
 * @param[in] sp_ref stack pointer the depth is measured from
 * @return bytes between sp_ref and the lowest overwritten word
 */
uint32_t pil_stack_depth(uint32_t sp_ref);

#endif /* FW_PIL_H */
