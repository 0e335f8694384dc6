/**
 * @file hal_pil.c
 * @brief PIL implementation of the HAL's sensor and actuator side.
 *
 * The speed sensor and the model-link references return input record k of the
 * buffer; the torque write records the outputs and the whole controller state of
 * step k and advances k. After the last armed record it stops the control timer,
 * so exactly the armed number of steps runs.
 */
#include <stdbool.h>
#include <stdint.h>

#include "control_loop.h"
#include "hal.h"
#include "pil.h"

static fw_real_t pil_in_buffer[PIL_CHUNK_STEPS * PIL_N_INPUTS];
static uint8_t pil_record_buffer[PIL_CHUNK_STEPS * PIL_OUT_RECORD_MAX];
static volatile uint32_t pil_step;       /* record of the current tick */
static volatile uint32_t pil_n_steps;    /* records armed */
static volatile bool pil_done;

static fw_real_t pil_input_value(uint32_t k, uint32_t signal);

static fw_real_t pil_input_value(uint32_t k, uint32_t signal)
{
    return pil_in_buffer[(k * PIL_N_INPUTS) + signal];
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

void pil_hal_input(uint32_t k, fw_ctrl_in_t *in)
{
    in->omega_ref = pil_input_value(k, 0u);
    in->domega_ref = pil_input_value(k, 1u);
    in->omega_meas = pil_input_value(k, 2u);
    in->fx_max = pil_input_value(k, 3u);
    in->enable = pil_input_value(k, 4u);
}

void hal_init(void)
{
    pil_hal_arm(0u);
}

fw_real_t hal_speed_sensor_read(void)
{
    return pil_input_value(pil_step, 2u);
}

void hal_reference_read(hal_reference_t *ref)
{
    const uint32_t k = pil_step;
    ref->omega_ref = pil_input_value(k, 0u);
    ref->domega_ref = pil_input_value(k, 1u);
    ref->fx_max = pil_input_value(k, 3u);
    ref->enable = pil_input_value(k, 4u);
}

void hal_torque_write(const fw_ctrl_out_t *out)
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
