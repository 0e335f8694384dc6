/**
 * @file fault_prod.c
 * @brief Production fault reaction: zero torque, control timer off, system reset.
 *
 * A dynamometer that loses its controller must free-wheel: the torque command is
 * set to zero first, then the core requests a system reset (AIRCR.SYSRESETREQ).
 * The loop after the request only waits for the reset to take effect.
 */
#include <stddef.h>
#include <stdint.h>

#include "cpu.h"
#include "hal.h"
#include "regs.h"
#include "startup.h"

/** AIRCR: write key and system reset request. */
#define FW_AIRCR_SYSRESET (0x05FA0004u)

void fw_fault(uint32_t exception, const uint32_t *frame, uint32_t exc_return)
{
    (void)exception;
    (void)frame;
    (void)exc_return;
    fw_cpu_irq_disable();
    hal_torque_safe();
    hal_control_timer_stop();
    fw_cpu_barrier();
    fw_reg_aircr = FW_AIRCR_SYSRESET;
    fw_cpu_barrier();
    for (;;)
    {
        /* waiting for the reset requested above */
    }
}
