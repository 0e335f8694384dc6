/**
 * @file hal_stub.c
 * @brief Production stub of the sensor and actuator side of the HAL.
 *
 * The volatile objects stand for the speed-measurement register of the encoder
 * interface, the receive buffer of the real-time model link (one real per controller
 * input, in declaration order; the measured speed's slot unused), the bench signals of
 * the supervisor and the torque-command register of the inverter interface of a real
 * board.
 */
#include <stdint.h>

#include "hal.h"

#if defined(FW_PRECISION_F32)
#define HAL_ZERO (0.0f)
#else
#define HAL_ZERO (0.0)
#endif

static volatile fw_real_t hal_speed_register;                 /* encoder speed, rad/s */
static volatile fw_real_t hal_link_frame[FW_CTRL_N_IN];       /* model link receive buffer */
static volatile fw_real_t hal_torque_register;                /* inverter: torque command, N*m */
static volatile uint32_t hal_status_register;                 /* host: controller status word */
#if FW_SUPERVISOR
/* the model link's timestamp and DM torque, the inverter's torque estimate, the torque
   flange, the operator's reset (hal_bench_t in that order) */
static volatile fw_real_t hal_bench_registers[5];
#endif

void hal_init(void)
{
    uint32_t i;
    hal_torque_register = HAL_ZERO;
    hal_status_register = 0u;
    hal_speed_register = HAL_ZERO;
    for (i = 0u; i < FW_CTRL_N_IN; i++)
    {
        hal_link_frame[i] = HAL_ZERO;
    }
#if FW_SUPERVISOR
    for (i = 0u; i < 5u; i++)
    {
        hal_bench_registers[i] = HAL_ZERO;
    }
#endif
}

fw_real_t hal_speed_sensor_read(void)
{
    return hal_speed_register;
}

void hal_model_link_read(fw_real_t values[FW_CTRL_N_IN])
{
    uint32_t i;
    for (i = 0u; i < FW_CTRL_N_IN; i++)
    {
        values[i] = hal_link_frame[i];
    }
}

void hal_outputs_write(const fw_ctrl_out_t *out)
{
    hal_status_register = out->status;
}

void hal_dyno_torque_write(fw_real_t torque_cmd)
{
    hal_torque_register = torque_cmd;
}

#if FW_SUPERVISOR
void hal_bench_read(hal_bench_t *bench)
{
    bench->ref_time = hal_bench_registers[0];
    bench->t_dyno = hal_bench_registers[1];
    bench->t_shaft = hal_bench_registers[2];
    bench->t_dm = hal_bench_registers[3];
    bench->reset = hal_bench_registers[4];
}
#endif

void hal_torque_safe(void)
{
    hal_torque_register = HAL_ZERO;
}
