/**
 * @file pil_io.c
 * @brief Packing of result records and parameters (little-endian, no padding).
 *
 * The element order is the declaration order of the reference model (the Model's
 * outputs, state and parameter signals), arrays row-major, as the generated
 * *_values functions of fw_model.h give it; the host checks the counts written in
 * the result header.
 */
#include <stdint.h>
#include <string.h>

#include "pil.h"

static uint32_t put_real(uint8_t *dst, uint32_t pos, fw_real_t value);
static uint32_t put_reals(uint8_t *dst, uint32_t pos, const fw_real_t *values, uint32_t n);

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

uint32_t pil_n_outputs(void)
{
    return FW_CTRL_N_OUT_REALS + FW_CTRL_HAS_STATUS;
}

void pil_put_output_kinds(uint8_t *dst)
{
    uint32_t i;
    for (i = 0u; i < PIL_KINDS_BYTES; i++)
    {
        if (i < FW_CTRL_N_OUT_REALS)
        {
            dst[i] = (uint8_t)'f';
        }
        else if (i < (FW_CTRL_N_OUT_REALS + FW_CTRL_HAS_STATUS))
        {
            dst[i] = (uint8_t)'u';
        }
        else
        {
            dst[i] = 0u;
        }
    }
}

uint32_t pil_n_state(void)
{
    return FW_CTRL_N_STATE;
}

uint32_t pil_n_params(void)
{
    return FW_CTRL_N_PARAMS;
}

uint32_t pil_record_bytes(void)
{
    return (FW_CTRL_N_OUT_REALS * PIL_REAL_BYTES) + (FW_CTRL_HAS_STATUS * 4u)
           + (FW_CTRL_N_STATE * PIL_REAL_BYTES);
}

void pil_pack_record(uint8_t *dst, const fw_ctrl_out_t *out, const fw_ctrl_state_t *state)
{
    /* staging arrays of the generated *_values functions: static, so the packing
       called from the control interrupt adds no large frame to its stack */
    static fw_real_t pil_outputs[FW_CTRL_N_OUT_REALS];
    static fw_real_t pil_states[FW_CTRL_N_STATE];
    uint32_t p;
    fw_ctrl_out_values(out, pil_outputs);
    fw_ctrl_state_values(state, pil_states);
    p = put_reals(dst, 0u, pil_outputs, FW_CTRL_N_OUT_REALS);
#if FW_CTRL_HAS_STATUS
    pil_put_u32(&dst[p], out->status);
    p += 4u;
#endif
    (void)put_reals(dst, p, pil_states, FW_CTRL_N_STATE);
}

void pil_pack_params(uint8_t *dst, const fw_ctrl_params_t *params)
{
    static fw_real_t pil_params[FW_CTRL_N_PARAMS];
    fw_ctrl_params_values(params, pil_params);
    (void)put_reals(dst, 0u, pil_params, FW_CTRL_N_PARAMS);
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
