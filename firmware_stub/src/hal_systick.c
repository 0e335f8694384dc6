/**
 * @file hal_systick.c
 * @brief Control timer on SysTick (processor clock), shared by every build.
 */
#include <stdbool.h>
#include <stdint.h>

#include "control_loop.h"
#include "hal.h"
#include "regs.h"
#include "startup.h"

int32_t hal_control_timer_start(uint32_t period_us)
{
    int32_t status;
    if ((period_us == 0u) || (period_us > (FW_SYST_RELOAD_MAX / HAL_SYSCLK_PER_US)))
    {
        status = HAL_ERR_RANGE;
    }
    else
    {
        fw_reg_syst_csr = 0u;
        fw_reg_syst_rvr = (period_us * HAL_SYSCLK_PER_US) - 1u;
        fw_reg_syst_cvr = 0u;
        fw_reg_icsr = FW_ICSR_PENDSTCLR;
        fw_reg_syst_csr = FW_SYST_ENABLE | FW_SYST_TICKINT | FW_SYST_CLKSOURCE_CPU;
        status = HAL_OK;
    }
    return status;
}

void hal_control_timer_stop(void)
{
    fw_reg_syst_csr = 0u;
    fw_reg_icsr = FW_ICSR_PENDSTCLR;
}

bool hal_control_timer_overrun(void)
{
    /* the SysTick exception is pending again: it cannot preempt its own handler, so the
       expiry that would start the next tick happened during this one */
    return (fw_reg_icsr & FW_ICSR_PENDSTSET) != 0u;
}

uint32_t hal_control_timer_elapsed(void)
{
    /* the counter runs down from the reload value; the tick was raised when it
       reached zero and reloaded */
    return fw_reg_syst_rvr - fw_reg_syst_cvr;
}

void SysTick_Handler(void)
{
    control_loop_tick();
}
