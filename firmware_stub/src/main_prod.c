/**
 * @file main_prod.c
 * @brief Production entry: controller from the default parameters, control loop
 *        on the timer interrupt, the core sleeps in between.
 */
#include <stddef.h>
#include <stdint.h>

#include "control_loop.h"
#include "cpu.h"
#include "hal.h"
#include "startup.h"

/** fw_fault() code: the control timer could not be started at the parameters' ts. */
#define FW_EXC_START_FAILED (257u)

int main(void)
{
    hal_init();
    control_loop_init();
    if (control_loop_start() != HAL_OK)
    {
        fw_fault(FW_EXC_START_FAILED, NULL, 0u);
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
