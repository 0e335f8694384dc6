/**
 * @file hal.h
 * @brief Hardware abstraction of the dyno speed-controller board.
 *
 * Four services: the dyno speed sensor, the frame of the bench's real-time model link
 * (every other controller input: reference speed and acceleration, adhesion limit,
 * enable, and whatever more the model declares, e.g. a model load), the torque command
 * to the dyno inverter, and the periodic control timer. The timer is SysTick on every
 * build (hal_systick.c); the sensor and actuator side is hal_stub.c in production
 * (register stand-ins) and pil/hal_pil.c in the processor-in-the-loop build (test
 * vectors in, outputs and state recorded).
 */
#ifndef FW_HAL_H
#define FW_HAL_H

#include <stdbool.h>
#include <stdint.h>

#include "fw_ctrl.h"

/** Core clock of the MPS2 FPGA images (SysTick counts it). */
#define HAL_SYSCLK_HZ (25000000u)
/** SysTick counts per microsecond. */
#define HAL_SYSCLK_PER_US (HAL_SYSCLK_HZ / 1000000u)

/** Status of the HAL calls. */
#define HAL_OK        (0)
#define HAL_ERR_RANGE (-1)

/** Initialise the sensor and actuator side; the torque command starts at zero. */
void hal_init(void);

#if FW_CTRL_SPEED_CONTROLLER
/**
 * @brief Read the measured dyno speed.
 * @return speed in rad/s
 */
fw_real_t hal_speed_sensor_read(void);
#endif

/**
 * @brief Read this control sample's frame of the real-time model link: one real per
 *        controller input, in the inputs' declaration order (that of
 *        fw_ctrl_in_from_values()). A speed controller's measured speed is not part
 *        of the link: the control loop takes omega_meas from hal_speed_sensor_read().
 * @param[out] values FW_CTRL_N_IN reals
 */
void hal_model_link_read(fw_real_t values[FW_CTRL_N_IN]);

/**
 * @brief Send the controller's outputs of this sample: its status word to the bench
 *        host (the PIL build records every output and the state; the torque that goes
 *        to the dyno is hal_dyno_torque_write()'s).
 * @param[in] out controller output of this sample
 */
void hal_outputs_write(const fw_ctrl_out_t *out);

#if FW_CTRL_SPEED_CONTROLLER
/**
 * @brief Send the torque command of this sample to the dyno inverter: the supervisor's
 *        (the controller's without it), zero in the overrun safe state. Called by the
 *        tick before hal_outputs_write().
 * @param[in] torque_cmd N*m, positive = motoring
 */
void hal_dyno_torque_write(fw_real_t torque_cmd);
#endif

#if FW_SUPERVISOR
/** The bench signals the supervisor checks besides the controller's own. */
typedef struct
{
    fw_real_t ref_time;   /**< the real-time model's timestamp of the reference, s */
    fw_real_t t_dyno;     /**< dyno torque estimated by the inverter, N*m */
    fw_real_t t_shaft;    /**< shaft torque (torque flange), N*m */
    fw_real_t t_dm;       /**< DM torque of the device under test, N*m */
    fw_real_t reset;      /**< 1: the operator releases the supervisor's latch */
} hal_bench_t;

/**
 * @brief Read this sample's bench signals for the supervisor.
 * @param[out] bench the signals
 */
void hal_bench_read(hal_bench_t *bench);
#endif

/** Command zero torque at once (fault reaction; the PIL build stops the timer). */
void hal_torque_safe(void);

/**
 * @brief Start the periodic control timer; its interrupt calls control_loop_tick().
 * @param[in] period_us period in microseconds, 1 .. 500000
 * @return HAL_OK, or HAL_ERR_RANGE if the period cannot be produced
 */
int32_t hal_control_timer_start(uint32_t period_us);

/** Stop the control timer and discard a pending tick. */
void hal_control_timer_stop(void);

/**
 * @brief Is the next tick already due? Called by the tick before it sends its outputs:
 *        true when the timer expired again while the tick ran (its interrupt is
 *        pending), i.e. the tick took longer than one control period.
 * @return true when the current tick has overrun its period
 */
bool hal_control_timer_overrun(void);

/**
 * @return timer counts (HAL_SYSCLK_PER_US per microsecond) since the current period
 *         began, i.e. since the expiry that raised the current tick; meaningful while
 *         hal_control_timer_overrun() is false
 */
uint32_t hal_control_timer_elapsed(void);

#endif /* FW_HAL_H */
