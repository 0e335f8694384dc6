/**
 * @file uart_cmsdk.c
 * @brief Polled driver of the CMSDK APB UART (see uart_cmsdk.h).
 */
#include <stdbool.h>
#include <stdint.h>

#include "uart_cmsdk.h"

#define UART_STATE_TX_FULL  (0x01u)
#define UART_STATE_RX_FULL  (0x02u)
#define UART_CTRL_TX_ENABLE (0x01u)
#define UART_CTRL_RX_ENABLE (0x02u)
#define UART_BAUDDIV_MIN    (16u)

void uart_cmsdk_init(uint32_t bauddiv)
{
    fw_reg_uart0.ctrl = 0u;
    fw_reg_uart0.bauddiv = (bauddiv < UART_BAUDDIV_MIN) ? UART_BAUDDIV_MIN : bauddiv;
    fw_reg_uart0.ctrl = UART_CTRL_TX_ENABLE | UART_CTRL_RX_ENABLE;
}

bool uart_cmsdk_receive(uint8_t *byte)
{
    bool received;
    if ((fw_reg_uart0.state & UART_STATE_RX_FULL) != 0u)
    {
        *byte = (uint8_t)(fw_reg_uart0.data & 0xFFu);
        received = true;
    }
    else
    {
        received = false;
    }
    return received;
}

bool uart_cmsdk_can_send(void)
{
    return (fw_reg_uart0.state & UART_STATE_TX_FULL) == 0u;
}

void uart_cmsdk_send(uint8_t byte)
{
    fw_reg_uart0.data = (uint32_t)byte;
}
