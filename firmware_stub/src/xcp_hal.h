/**
 * @file xcp_hal.h
 * @brief The records the XCP build keeps of the last control step (xcp_hal.c), read
 *        by the master through the A2L's MEASUREMENTs and DAQ lists.
 *
 * The names are the A2L generator's (python/dynogen/a2l/image.py).
 */
#ifndef FW_XCP_HAL_H
#define FW_XCP_HAL_H

#include <stdint.h>

#include "fw_ctrl.h"

/** Inputs of the last control step. */
extern fw_ctrl_in_t xcp_hal_inputs;
/** Outputs of the last control step. */
extern fw_ctrl_out_t xcp_hal_outputs;
/** Control steps run since reset (the step whose outputs xcp_hal_outputs holds). */
extern volatile uint32_t xcp_hal_steps;
/** The torque command sent to the dyno in the last step (the supervisor's, N*m). */
extern fw_real_t xcp_hal_dyno_torque;

#endif /* FW_XCP_HAL_H */
