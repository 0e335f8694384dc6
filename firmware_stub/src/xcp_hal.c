/**
 * @file xcp_hal.c
 * @brief The HAL's sensor and actuator side in the XCP build: the control loop fed
 *        from the vector set (xcp_vectors.h), row k at control step k (in a loop),
 *        and the inputs, outputs and step count of the last step kept in RAM, where
 *        the A2L's MEASUREMENTs and the XCP master's DAQ lists find them.
 *
 * Written by the control interrupt only (hal_model_link_read, hal_speed_sensor_read,
 * hal_outputs_write, in that order within one tick); read by the master through XCP.
 * After the outputs of a step are stored, the control-step event samples the DAQ lists.
 */
#include <stdint.h>
#include <string.h>

#include "bench_echo.h"
#include "hal.h"
#include "xcp.h"
#include "xcp_hal.h"
#include "xcp_vectors.h"

#if defined(FW_PRECISION_F32)
#define HAL_ZERO (0.0f)
#else
#define HAL_ZERO (0.0)
#endif

fw_ctrl_in_t xcp_hal_inputs;
fw_ctrl_out_t xcp_hal_outputs;
volatile uint32_t xcp_hal_steps;
fw_real_t xcp_hal_dyno_torque;

static uint32_t xcp_hal_row;             /* row of the next step */

void hal_init(void)
{
    xcp_hal_row = 0u;
    xcp_hal_steps = 0u;
    xcp_hal_dyno_torque = HAL_ZERO;
    (void)memset(&xcp_hal_inputs, 0, sizeof(xcp_hal_inputs));
    (void)memset(&xcp_hal_outputs, 0, sizeof(xcp_hal_outputs));
}

void hal_model_link_read(fw_real_t values[FW_CTRL_N_IN])
{
    uint32_t i;
    const uint32_t base = xcp_hal_row * FW_CTRL_N_IN;
    for (i = 0u; i < FW_CTRL_N_IN; i++)
    {
        /* the value with exactly the bits of the table (NaN payloads included) */
        (void)memcpy(&values[i], &xcp_vector_set.words[base + i], sizeof(fw_real_t));
    }
    fw_ctrl_in_from_values(values, &xcp_hal_inputs);
    if ((xcp_hal_row + 1u) < xcp_vector_set.rows)
    {
        xcp_hal_row = xcp_hal_row + 1u;
    }
    else
    {
        xcp_hal_row = 0u;                /* the table again from its first row */
    }
}

fw_real_t hal_speed_sensor_read(void)
{
    return xcp_hal_inputs.omega_meas;
}

void hal_outputs_write(const fw_ctrl_out_t *out)
{
    xcp_hal_outputs = *out;
    xcp_hal_steps = xcp_hal_steps + 1u;
    xcp_slave_event(XCP_EVENT_CONTROL_STEP);
}

void hal_dyno_torque_write(fw_real_t torque_cmd)
{
    xcp_hal_dyno_torque = torque_cmd;
#if FW_SUPERVISOR
    bench_echo_command(torque_cmd);
#endif
}

#if FW_SUPERVISOR
void hal_bench_read(hal_bench_t *bench)
{
    bench_echo_read(bench);
}
#endif

void hal_torque_safe(void)
{
    xcp_hal_outputs.torque_cmd = HAL_ZERO;
    xcp_hal_dyno_torque = HAL_ZERO;
}
