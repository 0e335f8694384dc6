/**
 * @file hal_pil.c
 * @brief PIL implementation of the HAL's sensor and actuator side.
 *
 * Input record k of the buffer holds the model's inputs in declaration order (the
 * vector file's columns): the model link returns the record, a speed controller's
 * speed sensor its omega_meas; the output write records the outputs and the whole
 * state of step k and advances k. After the last armed record it stops the control timer, so
 * exactly the armed number of steps runs.
 */
#include <stdbool.h>
#include <stdint.h>

#include "control_loop.h"
#include "cpu.h"
#include "hal.h"
#include "pil.h"

static fw_real_t pil_in_buffer[PIL_CHUNK_STEPS * FW_CTRL_N_IN];
static uint8_t pil_record_buffer[PIL_CHUNK_STEPS * PIL_OUT_RECORD_MAX];
static volatile uint32_t pil_step;       /* record of the current tick */
static volatile uint32_t pil_n_steps;    /* records armed */
static volatile bool pil_done;

static fw_real_t pil_input_value(uint32_t k, uint32_t signal);
static void pil_hal_input(uint32_t k, fw_ctrl_in_t *in);

static fw_real_t pil_input_value(uint32_t k, uint32_t signal)
{
    return pil_in_buffer[(k * FW_CTRL_N_IN) + signal];
}

fw_real_t *pil_hal_input_buffer(void)
{
    return pil_in_buffer;
}

const uint8_t *pil_hal_record_buffer(void)
{
    return pil_record_buffer;
}

void pil_hal_arm(uint32_t n_steps)
{
    pil_step = 0u;
    pil_n_steps = n_steps;
    pil_done = (n_steps == 0u);
}

bool pil_hal_done(void)
{
    return pil_done;
}

/* decode input record k of the buffer */
static void pil_hal_input(uint32_t k, fw_ctrl_in_t *in)
{
    fw_ctrl_in_from_values(&pil_in_buffer[k * FW_CTRL_N_IN], in);
}

uint32_t pil_hal_replay(fw_ctrl_t *instance, uint32_t n_steps)
{
    fw_ctrl_in_t in;
    fw_ctrl_out_t out;
    uint32_t k;
    const uint32_t sp = fw_cpu_msp();
    for (k = 0u; k < n_steps; k++)
    {
        pil_hal_input(k, &in);
        fw_ctrl_step(instance, &in, &out);
    }
    return sp;
}

void hal_init(void)
{
    pil_hal_arm(0u);
}

#if FW_CTRL_SPEED_CONTROLLER
fw_real_t hal_speed_sensor_read(void)
{
    fw_ctrl_in_t in;
    pil_hal_input(pil_step, &in);
    return in.omega_meas;
}
#endif

void hal_model_link_read(fw_real_t values[FW_CTRL_N_IN])
{
    const uint32_t k = pil_step;
    uint32_t i;
    for (i = 0u; i < FW_CTRL_N_IN; i++)
    {
        values[i] = pil_input_value(k, i);
    }
}

void hal_outputs_write(const fw_ctrl_out_t *out)
{
    const uint32_t k = pil_step;
    if (k < pil_n_steps)
    {
        pil_pack_record(&pil_record_buffer[k * pil_record_bytes()], out,
                        &control_loop_instance()->state);
        pil_step = k + 1u;
        if ((k + 1u) >= pil_n_steps)
        {
            hal_control_timer_stop();
            pil_done = true;
        }
        else
        {
            /* more records armed */
        }
    }
    else
    {
        /* a tick after the last record: nothing is armed */
        hal_control_timer_stop();
    }
}

void hal_torque_safe(void)
{
    hal_control_timer_stop();
}
