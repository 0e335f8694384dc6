/**
 * @file pil_io.c
 * @brief Packing of result records and parameters (little-endian, no padding).
 *
 * The element order is the declaration order of the reference model
 * (dynogen.controller.snpi_rbf: OUTPUTS, state_signals, param_signals), arrays
 * row-major; the host checks the counts written in the result header.
 */
#include <stdint.h>
#include <string.h>

#include "pil.h"

/** Controller outputs: six reals, then the status word. */
#define PIL_N_OUT_REALS (6u)

static uint32_t put_real(uint8_t *dst, uint32_t pos, fw_real_t value);
static uint32_t put_reals(uint8_t *dst, uint32_t pos, const fw_real_t *values, uint32_t n);
static uint32_t pack_state(uint8_t *dst, uint32_t pos, const fw_ctrl_state_t *state);

static uint32_t put_real(uint8_t *dst, uint32_t pos, fw_real_t value)
{
    (void)memcpy(&dst[pos], &value, sizeof(value));
    return pos + PIL_REAL_BYTES;
}

static uint32_t put_reals(uint8_t *dst, uint32_t pos, const fw_real_t *values, uint32_t n)
{
    uint32_t i;
    uint32_t p = pos;
    for (i = 0u; i < n; i++)
    {
        p = put_real(dst, p, values[i]);
    }
    return p;
}

/* number of rows and columns of a state or parameter matrix */
#define PIL_ROWS(m) ((uint32_t)(sizeof(m) / sizeof((m)[0])))
#define PIL_COLS(m) ((uint32_t)(sizeof((m)[0]) / sizeof((m)[0][0])))
#define PIL_LEN(v) ((uint32_t)(sizeof(v) / sizeof((v)[0])))

static uint32_t pack_state(uint8_t *dst, uint32_t pos, const fw_ctrl_state_t *state)
{
    uint32_t p = pos;
    uint32_t j;
    p = put_real(dst, p, state->kp);
    p = put_real(dst, p, state->ki);
    p = put_real(dst, p, state->xi);
    p = put_real(dst, p, state->u_prev);
    p = put_real(dst, p, state->y_prev);
    p = put_real(dst, p, state->y_prev2);
    p = put_reals(dst, p, state->w, PIL_LEN(state->w));
    p = put_reals(dst, p, state->w_prev, PIL_LEN(state->w_prev));
    p = put_reals(dst, p, state->b, PIL_LEN(state->b));
    p = put_reals(dst, p, state->b_prev, PIL_LEN(state->b_prev));
    for (j = 0u; j < PIL_ROWS(state->c); j++)
    {
        p = put_reals(dst, p, state->c[j], PIL_COLS(state->c));
    }
    for (j = 0u; j < PIL_ROWS(state->c_prev); j++)
    {
        p = put_reals(dst, p, state->c_prev[j], PIL_COLS(state->c_prev));
    }
    return p;
}

uint32_t pil_n_outputs(void)
{
    return PIL_N_OUT_REALS + 1u;
}

uint32_t pil_n_state(void)
{
    const fw_ctrl_state_t *s = NULL;
    /* sizeof does not evaluate its operand: no null pointer is dereferenced */
    return (uint32_t)(sizeof(*s) / sizeof(fw_real_t));
}

uint32_t pil_n_params(void)
{
    const fw_ctrl_params_t *p = NULL;
    return (uint32_t)(sizeof(*p) / sizeof(fw_real_t));
}

uint32_t pil_record_bytes(void)
{
    return (PIL_N_OUT_REALS * PIL_REAL_BYTES) + 4u + (pil_n_state() * PIL_REAL_BYTES);
}

void pil_pack_record(uint8_t *dst, const fw_ctrl_out_t *out, const fw_ctrl_state_t *state)
{
    uint32_t p = 0u;
    p = put_real(dst, p, out->torque_cmd);
    p = put_real(dst, p, out->kp);
    p = put_real(dst, p, out->ki);
    p = put_real(dst, p, out->dydu);
    p = put_real(dst, p, out->inertia_torque);
    p = put_real(dst, p, out->adhesion_torque);
    pil_put_u32(&dst[p], out->status);
    p += 4u;
    (void)pack_state(dst, p, state);
}

void pil_pack_params(uint8_t *dst, const fw_ctrl_params_t *params)
{
    uint32_t p = 0u;
    uint32_t j;
    p = put_real(dst, p, params->ts);
    p = put_real(dst, p, params->kp_initial);
    p = put_real(dst, p, params->ki_initial);
    p = put_real(dst, p, params->kp_max);
    p = put_real(dst, p, params->ki_min);
    p = put_real(dst, p, params->ki_max);
    p = put_real(dst, p, params->eta);
    p = put_real(dst, p, params->eta_rbf);
    p = put_real(dst, p, params->alpha);
    p = put_real(dst, p, params->lock_error);
    p = put_real(dst, p, params->rbf_torque_scale);
    p = put_real(dst, p, params->rbf_speed_scale);
    p = put_real(dst, p, params->rbf_base_width_min);
    p = put_reals(dst, p, params->b_initial, PIL_LEN(params->b_initial));
    for (j = 0u; j < PIL_ROWS(params->c_initial); j++)
    {
        p = put_reals(dst, p, params->c_initial[j], PIL_COLS(params->c_initial));
    }
    p = put_reals(dst, p, params->w_initial, PIL_LEN(params->w_initial));
    p = put_real(dst, p, params->torque_max);
    p = put_real(dst, p, params->j_emulated);
    p = put_real(dst, p, params->adhesion_lever);
    p = put_real(dst, p, params->omega_limit);
    p = put_real(dst, p, params->domega_limit);
    (void)put_real(dst, p, params->fx_max_limit);
}

void pil_put_u32(uint8_t *dst, uint32_t v)
{
    dst[0] = (uint8_t)(v & 0xFFu);
    dst[1] = (uint8_t)((v >> 8u) & 0xFFu);
    dst[2] = (uint8_t)((v >> 16u) & 0xFFu);
    dst[3] = (uint8_t)((v >> 24u) & 0xFFu);
}

uint32_t pil_get_u32(const uint8_t *src)
{
    return (uint32_t)src[0] | ((uint32_t)src[1] << 8u) | ((uint32_t)src[2] << 16u)
           | ((uint32_t)src[3] << 24u);
}
