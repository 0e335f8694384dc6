/**
 * @file dyno_record.c
 * @brief PIL: the HAL's dyno command and bench signals (bench_echo.c's healthy bench)
 *        and the record of what the dyno gets (dyno_record.h).
 */
#include <stdint.h>
#include <string.h>

#include "bench_echo.h"
#include "control_loop.h"
#include "dyno_record.h"
#include "hal.h"
#include "pil.h"

#if FW_CTRL_SPEED_CONTROLLER

/* the supervisor's inputs (every one real, in declaration order) and real outputs
   (torque_cmd, tripped, safe) recorded */
#if FW_SUPERVISOR
#define DYNO_SUP_IN ((uint32_t)(sizeof(fw_sup_in_t) / sizeof(fw_real_t)))
#define DYNO_SUP_OUT (3u)
#else
#define DYNO_SUP_IN (0u)
#define DYNO_SUP_OUT (0u)
#endif
/* supervisor reals, its status, the dyno command, the fault code */
#define DYNO_RECORD_BYTES (((DYNO_SUP_IN + DYNO_SUP_OUT + 1u) * PIL_REAL_BYTES) + 8u)

static uint8_t dyno_buffer[PIL_CHUNK_STEPS * DYNO_RECORD_BYTES];
static uint32_t dyno_step;

static uint32_t dyno_put_real(uint8_t *dst, uint32_t pos, fw_real_t value);
#if FW_SUPERVISOR
static uint32_t dyno_put_supervisor(uint8_t *dst, uint32_t pos);
#endif

/* the bytes of one real at dst[pos]; the next position */
static uint32_t dyno_put_real(uint8_t *dst, uint32_t pos, fw_real_t value)
{
    (void)memcpy(&dst[pos], &value, sizeof(value));
    return pos + PIL_REAL_BYTES;
}

#if FW_SUPERVISOR
/* the supervisor's last sample: inputs in declaration order, real outputs, status */
static uint32_t dyno_put_supervisor(uint8_t *dst, uint32_t pos)
{
    const fw_sup_in_t *in = control_loop_supervisor_in();
    const fw_sup_out_t *out = control_loop_supervisor_out();
    uint32_t p = pos;
    p = dyno_put_real(dst, p, in->omega_ref);
    p = dyno_put_real(dst, p, in->ref_time);
    p = dyno_put_real(dst, p, in->omega_meas);
    p = dyno_put_real(dst, p, in->ctrl_torque);
    p = dyno_put_real(dst, p, in->ctrl_status);
    p = dyno_put_real(dst, p, in->t_dyno);
    p = dyno_put_real(dst, p, in->t_shaft);
    p = dyno_put_real(dst, p, in->t_dm);
    p = dyno_put_real(dst, p, in->enable);
    p = dyno_put_real(dst, p, in->periods);
    p = dyno_put_real(dst, p, in->reset);
    p = dyno_put_real(dst, p, out->torque_cmd);
    p = dyno_put_real(dst, p, out->tripped);
    p = dyno_put_real(dst, p, out->safe);
    pil_put_u32(&dst[p], out->status);
    return p + 4u;
}

void hal_bench_read(hal_bench_t *bench)
{
    bench_echo_read(bench);
}
#endif

void pil_dyno_header(uint8_t *dst, uint32_t n_steps)
{
    static const uint8_t magic[8] = { 0x44u, 0x59u, 0x4Eu, 0x47u, 0x44u, 0x59u, 0x4Eu, 0u };
    uint32_t i;
    for (i = 0u; i < 8u; i++)
    {
        dst[i] = magic[i];
    }
    pil_put_u32(&dst[8], 1u);
    pil_put_u32(&dst[12], PIL_REAL_BYTES);
    pil_put_u32(&dst[16], DYNO_SUP_IN);
    pil_put_u32(&dst[20], DYNO_SUP_OUT);
    pil_put_u32(&dst[24], n_steps);
}

void pil_dyno_arm(void)
{
    dyno_step = 0u;
}

const uint8_t *pil_dyno_buffer(void)
{
    return dyno_buffer;
}

uint32_t pil_dyno_record_bytes(void)
{
    return DYNO_RECORD_BYTES;
}

void hal_dyno_torque_write(fw_real_t torque_cmd)
{
    if (dyno_step < PIL_CHUNK_STEPS)
    {
        uint8_t *dst = &dyno_buffer[dyno_step * DYNO_RECORD_BYTES];
        uint32_t p = 0u;
#if FW_SUPERVISOR
        p = dyno_put_supervisor(dst, p);
#else
        pil_put_u32(&dst[p], 0u);
        p += 4u;
#endif
        p = dyno_put_real(dst, p, torque_cmd);
        pil_put_u32(&dst[p], control_loop_timing()->fault_code);
        dyno_step = dyno_step + 1u;
    }
    else
    {
        /* a tick after the last armed record (hal_outputs_write stops the timer) */
    }
#if FW_SUPERVISOR
    bench_echo_command(torque_cmd);
#endif
}

#endif /* FW_CTRL_SPEED_CONTROLLER */
