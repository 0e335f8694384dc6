/**
 * @file hal_stub.c
 * @brief Production stub of the sensor and actuator side of the HAL.
 *
 * The volatile objects stand for the speed-measurement register of the encoder
 * interface, the receive buffer of the real-time model link and the torque-command
 * register of the inverter interface of a real board.
 */
#include <stdint.h>

#include "hal.h"

#if defined(FW_PRECISION_F32)
#define HAL_ZERO (0.0f)
#else
#define HAL_ZERO (0.0)
#endif

static volatile fw_real_t hal_speed_register;        /* encoder speed, rad/s */
static volatile fw_real_t hal_ref_speed_register;    /* model link: omega_ref */
static volatile fw_real_t hal_ref_accel_register;    /* model link: domega_ref */
static volatile fw_real_t hal_ref_fx_register;       /* model link: fx_max */
static volatile fw_real_t hal_ref_enable_register;   /* model link: enable */
static volatile fw_real_t hal_torque_register;       /* inverter: torque command, N*m */
static volatile uint32_t hal_status_register;        /* supervisor: status word */

void hal_init(void)
{
    hal_torque_register = HAL_ZERO;
    hal_status_register = 0u;
    hal_speed_register = HAL_ZERO;
    hal_ref_speed_register = HAL_ZERO;
    hal_ref_accel_register = HAL_ZERO;
    hal_ref_fx_register = HAL_ZERO;
    hal_ref_enable_register = HAL_ZERO;
}

fw_real_t hal_speed_sensor_read(void)
{
    return hal_speed_register;
}

void hal_reference_read(hal_reference_t *ref)
{
    ref->omega_ref = hal_ref_speed_register;
    ref->domega_ref = hal_ref_accel_register;
    ref->fx_max = hal_ref_fx_register;
    ref->enable = hal_ref_enable_register;
}

void hal_torque_write(const fw_ctrl_out_t *out)
{
    hal_torque_register = out->torque_cmd;
    hal_status_register = out->status;
}

void hal_torque_safe(void)
{
    hal_torque_register = HAL_ZERO;
}
