/**
 * @file control_loop.c
 * @brief The dyno speed control loop, for the model of fw_model.h.
 *
 * The controller instance is owned by this file. It is written by the control
 * timer interrupt only (control_loop_tick) while the timer runs, and by
 * control_loop_init/reset only while it is stopped, so no locking is needed.
 */
#include <stdint.h>

#include "control_loop.h"
#include "hal.h"

#if defined(FW_PRECISION_F32)
#define FW_REAL_HALF (0.5f)
#define FW_REAL_PERIOD_MAX_US (500000.0f)
#else
#define FW_REAL_HALF (0.5)
#define FW_REAL_PERIOD_MAX_US (500000.0)
#endif

static fw_ctrl_t control_instance;

static fw_real_t control_period_us(void);

#if FW_CTRL_PERIOD_US == 0u
/* the parameters' sample time ts, in microseconds */
static fw_real_t control_period_us(void)
{
    return control_instance.params.ts * (fw_real_t)1000000u;
}
#else
/* a model without ts: the period the build gives */
static fw_real_t control_period_us(void)
{
    return (fw_real_t)FW_CTRL_PERIOD_US;
}
#endif

void control_loop_init(void)
{
    fw_ctrl_init(&control_instance, &FW_CTRL_DEFAULT_PARAMS);
}

void control_loop_reset(void)
{
    fw_ctrl_reset(&control_instance);
}

int32_t control_loop_start(void)
{
    int32_t status;
    const fw_real_t period_us = control_period_us();
    /* written as a positive test so that a NaN period is refused too */
    if ((period_us >= FW_REAL_HALF) && (period_us <= FW_REAL_PERIOD_MAX_US))
    {
        status = hal_control_timer_start((uint32_t)(period_us + FW_REAL_HALF));
    }
    else
    {
        status = HAL_ERR_RANGE;
    }
    return status;
}

void control_loop_stop(void)
{
    hal_control_timer_stop();
}

void control_loop_tick(void)
{
    fw_real_t values[FW_CTRL_N_IN];
    fw_ctrl_in_t in;
    fw_ctrl_out_t out;

    /* the inputs from the model link, in declaration order; a speed controller's
       measured speed from the sensor */
    hal_model_link_read(values);
    fw_ctrl_in_from_values(values, &in);
#if FW_CTRL_SPEED_CONTROLLER
    in.omega_meas = hal_speed_sensor_read();
#endif
    fw_ctrl_step(&control_instance, &in, &out);
    hal_outputs_write(&out);
}

const fw_ctrl_t *control_loop_instance(void)
{
    return &control_instance;
}
