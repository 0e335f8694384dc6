/**
 * @file dyno_record.h
 * @brief PIL: the torque command the dyno gets, step by step, with the supervisor's
 *        inputs and outputs, recorded into a second result file (speed controllers).
 *
 * File dyno.dgd (little-endian): header
 *   "DYNGDYN\0", u32 version 1, u32 real bytes, u32 supervisor inputs I (0: none),
 *   u32 supervisor real outputs O, u32 steps N
 * then N records of
 *   I reals: the supervisor's inputs, in its declaration order
 *   O reals: its real outputs, in declaration order; u32 its status word
 *   1 real:  the torque command sent to the dyno; u32 the loop's fault code
 * (without the supervisor I = O = 0 and the status is 0).
 */
#ifndef FW_DYNO_RECORD_H
#define FW_DYNO_RECORD_H

#include <stdint.h>

#include "fw_ctrl.h"

#if FW_CTRL_SPEED_CONTROLLER
/** Bytes of the file header. */
#define PIL_DYNO_HEADER_BYTES (28u)

/** @brief The file header. @param[out] dst PIL_DYNO_HEADER_BYTES bytes @param[in] n_steps N */
void pil_dyno_header(uint8_t *dst, uint32_t n_steps);
/** Record from the first step of the next armed chunk on (with pil_hal_arm()). */
void pil_dyno_arm(void);
/** @return the records of the chunk */
const uint8_t *pil_dyno_buffer(void);
/** @return bytes of one record */
uint32_t pil_dyno_record_bytes(void);
#endif

#endif /* FW_DYNO_RECORD_H */
