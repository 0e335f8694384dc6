/**
 * @file control_loop.h
 * @brief The dyno speed control loop: one generated-controller step per control
 *        timer interrupt.
 */
#ifndef FW_CONTROL_LOOP_H
#define FW_CONTROL_LOOP_H

#include <stdint.h>

#include "fw_ctrl.h"
#if FW_SUPERVISOR
#include "fw_sup.h"
#endif

/** Consecutive overrun control periods that put the loop into its safe state:
 *  the configuration's controller.overrun_trip_count (fw_model.h, from the build). */
#define CONTROL_OVERRUN_TRIP (FW_OVERRUN_TRIP)

/** Fault codes of the control loop's safe state (control_loop_timing_t.fault_code). */
#define CONTROL_FAULT_NONE    (0u)   /**< running */
#define CONTROL_FAULT_OVERRUN (1u)   /**< CONTROL_OVERRUN_TRIP consecutive ticks overran */
#define CONTROL_FAULT_RESET   (2u)   /**< booted after a processor fault (fault record) */

/** control_loop_timing_t.trip_tick before a trip. */
#define CONTROL_NO_TICK (0xFFFFFFFFu)

/**
 * Timing supervision of the control loop, written by the tick only. A tick overruns
 * when the next one is due before it sends its outputs (hal_control_timer_overrun()).
 * After CONTROL_OVERRUN_TRIP overruns in a row the loop latches its safe state: the
 * torque command sent to the dyno is zero from that tick on (the controller is still
 * stepped, its status and state still sent), until control_loop_fault_clear().
 * Counters saturate at UINT32_MAX.
 */
typedef struct
{
    uint32_t ticks;            /**< control ticks run since control_loop_init() */
    uint32_t overruns;         /**< ticks that overran their period */
    uint32_t consecutive;      /**< overruns in a row up to the last tick */
    uint32_t consecutive_max;  /**< longest run of overruns */
    uint32_t fault_code;       /**< CONTROL_FAULT_*, latched */
    uint32_t trip_tick;        /**< index (from 0) of the tick that latched the fault */
    uint32_t response_max;     /**< longest tick that kept its period, in timer counts from
                                    the expiry that raised it to its outputs */
} control_loop_timing_t;

/** Initialise the controller instance from the default (bench configuration) parameters. */
void control_loop_init(void);

/** Reset the controller's and the supervisor's state (parameters kept); call only while
 *  the loop is stopped. The overrun safe state stays latched. */
void control_loop_reset(void);

/** Release the safe state: fault code cleared, the run of overruns forgotten, the
 *  controller state reset (the counters of ticks and overruns are kept); call only
 *  while the loop is stopped. */
void control_loop_fault_clear(void);

/**
 * @brief Latch the safe state with a fault code found outside the loop (the fault
 *        record at boot); a latched fault is kept. Call only while the loop is stopped.
 * @param[in] fault_code CONTROL_FAULT_*
 */
void control_loop_latch(uint32_t fault_code);

/** @return the timing supervision's counters and fault (read-only) */
const control_loop_timing_t *control_loop_timing(void);

/**
 * @brief Start the control timer at the parameters' sample time `ts`.
 * @return HAL_OK, or HAL_ERR_RANGE when ts cannot be produced by the timer
 */
int32_t control_loop_start(void);

/** Stop the control timer. */
void control_loop_stop(void);

/** One control sample: model-link inputs and measured speed in, step, overrun check,
 *  torque out (zero in the safe state) (timer interrupt). */
void control_loop_tick(void);

/** @return the controller instance (read-only; for the PIL recorder) */
const fw_ctrl_t *control_loop_instance(void);

#if FW_SUPERVISOR
/** @return the supervisor instance (read-only) */
const fw_sup_t *control_loop_supervisor(void);
/** @return the supervisor's inputs of the last tick (read-only; for the PIL recorder) */
const fw_sup_in_t *control_loop_supervisor_in(void);
/** @return the supervisor's outputs of the last tick (read-only; for the PIL recorder) */
const fw_sup_out_t *control_loop_supervisor_out(void);
#endif

#endif /* FW_CONTROL_LOOP_H */
