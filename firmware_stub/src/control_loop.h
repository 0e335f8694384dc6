/**
 * @file control_loop.h
 * @brief The dyno speed control loop: one generated-controller step per control
 *        timer interrupt.
 */
#ifndef FW_CONTROL_LOOP_H
#define FW_CONTROL_LOOP_H

#include <stdint.h>

#include "fw_ctrl.h"

/** Initialise the controller instance from the default (bench configuration) parameters. */
void control_loop_init(void);

/** Reset the controller state (parameters kept); call only while the loop is stopped. */
void control_loop_reset(void);

/**
 * @brief Start the control timer at the parameters' sample time `ts`.
 * @return HAL_OK, or HAL_ERR_RANGE when ts cannot be produced by the timer
 */
int32_t control_loop_start(void);

/** Stop the control timer. */
void control_loop_stop(void);

/** One control sample: model-link inputs and measured speed in, step, torque out
 *  (timer interrupt). */
void control_loop_tick(void);

/** @return the controller instance (read-only; for the PIL recorder) */
const fw_ctrl_t *control_loop_instance(void);

#endif /* FW_CONTROL_LOOP_H */
