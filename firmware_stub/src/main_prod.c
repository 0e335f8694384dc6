/**
 * @file main_prod.c
 * @brief Production entry: controller from the default parameters, control loop
 *        on the timer interrupt, the core sleeps in between.
 */
#include <stddef.h>
#include <stdint.h>

#include "control_loop.h"
#include "cpu.h"
#include "fault_record.h"
#include "hal.h"
#include "startup.h"

/** fw_fault() code: the control timer could not be started at the parameters' ts. */
#define FW_EXC_START_FAILED (257u)

int main(void)
{
    fw_fault_record_t fault;
    hal_init();
    control_loop_init();
    if (fw_fault_record_read(&fault))
    {
        /* a processor fault reset the firmware: the dyno stays free-wheeling (torque
           command zero) until the bench releases the safe state; the record stays for
           a service tool */
        control_loop_latch(CONTROL_FAULT_RESET);
    }
    else
    {
        /* a power-on (or a reset that was no fault) */
    }
    if (control_loop_start() != HAL_OK)
    {
        fw_fault_entry(FW_EXC_START_FAILED, NULL, 0u);
    }
    else
    {
        /* the control loop runs in the SysTick interrupt from here on */
    }
    for (;;)
    {
        fw_cpu_wfi();
    }
}
