/**
 * @file xcp_main.c
 * @brief Entry of the XCP build: the control loop on the SysTick interrupt, fed from
 *        the vector set, and the XCP slave on UART0 served by the main loop.
 *
 * The main loop polls (no WFI): the UART holds one received byte, so the slave reads
 * each as it arrives rather than once per control tick.
 */
#include <stddef.h>
#include <stdint.h>

#include "control_loop.h"
#include "fault_record.h"
#include "hal.h"
#include "startup.h"
#include "uart_cmsdk.h"
#include "xcp.h"

/** fw_fault() code: the control timer could not be started at the parameters' ts. */
#define FW_EXC_START_FAILED (257u)
/** UART0 baud rate divider: 25 MHz / 115200 baud. */
#define XCP_UART_BAUDDIV (217u)

#if defined(FW_PRECISION_F32)
#define XCP_US_PER_S (1000000.0f)
#define XCP_HALF (0.5f)
#else
#define XCP_US_PER_S (1000000.0)
#define XCP_HALF (0.5)
#endif

int main(void)
{
    fw_fault_record_t fault;
    hal_init();
    uart_cmsdk_init(XCP_UART_BAUDDIV);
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
    /* the event channel's cycle: the parameters' sample time ts, in microseconds */
    const fw_real_t period_us = (control_loop_instance()->params.ts * XCP_US_PER_S) + XCP_HALF;
    xcp_slave_init((uint32_t)period_us);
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
        xcp_slave_poll();
    }
}
