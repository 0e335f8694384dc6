/**
 * @file fault_pil.c
 * @brief PIL fault reaction: report the fault on the emulator console and exit with
 *        PIL_EXIT_FAULT, so a fault ends the test run instead of hanging it.
 *
 * Report line:
 *   dynogen-fw: FAULT exc=<n> pc=<hex> lr=<hex> xpsr=<hex> cfsr=<hex> hfsr=<hex>
 *               mmfar=<hex> bfar=<hex> exc_return=<hex>
 * (pc, lr, xpsr are those of the stacked frame; 0 when there is none).
 */
#include <stddef.h>
#include <stdint.h>

#include "hal.h"
#include "pil.h"
#include "regs.h"
#include "semihost.h"
#include "startup.h"

#define FAULT_TEXT_BYTES (192u)

static char fault_text[FAULT_TEXT_BYTES];

static uint32_t append_text(uint32_t pos, const char *text);
static uint32_t append_hex(uint32_t pos, const char *label, uint32_t value);

static uint32_t append_text(uint32_t pos, const char *text)
{
    uint32_t p = pos;
    uint32_t i = 0u;
    while ((text[i] != '\0') && (p < (FAULT_TEXT_BYTES - 1u)))
    {
        fault_text[p] = text[i];
        p++;
        i++;
    }
    fault_text[p] = '\0';
    return p;
}

static uint32_t append_hex(uint32_t pos, const char *label, uint32_t value)
{
    static const char digits[16] = { '0', '1', '2', '3', '4', '5', '6', '7',
                                     '8', '9', 'a', 'b', 'c', 'd', 'e', 'f' };
    char hex[12];
    uint32_t i;
    hex[0] = '0';
    hex[1] = 'x';
    for (i = 0u; i < 8u; i++)
    {
        hex[2u + i] = digits[(value >> (28u - (4u * i))) & 0xFu];
    }
    hex[10] = ' ';
    hex[11] = '\0';
    return append_text(append_text(pos, label), hex);
}

void fw_fault(uint32_t exception, const uint32_t *frame, uint32_t exc_return)
{
    uint32_t p;
    uint32_t pc = 0u;
    uint32_t lr = 0u;
    uint32_t xpsr = 0u;
    hal_control_timer_stop();
    if (frame != NULL)
    {
        lr = frame[5];
        pc = frame[6];
        xpsr = frame[7];
    }
    else
    {
        /* no exception frame (not entered through HardFault_Handler) */
    }
    p = append_text(0u, "dynogen-fw: FAULT ");
    p = append_hex(p, "exc=", exception);
    p = append_hex(p, "pc=", pc);
    p = append_hex(p, "lr=", lr);
    p = append_hex(p, "xpsr=", xpsr);
    p = append_hex(p, "cfsr=", fw_reg_cfsr);
    p = append_hex(p, "hfsr=", fw_reg_hfsr);
    p = append_hex(p, "mmfar=", fw_reg_mmfar);
    p = append_hex(p, "bfar=", fw_reg_bfar);
    p = append_hex(p, "exc_return=", exc_return);
    (void)append_text(p, "\n");
    sh_write0(fault_text);
    sh_exit(PIL_EXIT_FAULT);
}
