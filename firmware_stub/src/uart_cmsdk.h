/**
 * @file uart_cmsdk.h
 * @brief Polled driver of the ARM CMSDK APB UART (UART0 of the MPS2 boards, 0x40004000).
 *
 * Registers (CMSDK technical reference): DATA 0x00, STATE 0x04 (bit 0 TX buffer full,
 * bit 1 RX buffer full), CTRL 0x08 (bit 0 TX enable, bit 1 RX enable), INTSTATUS
 * 0x0C, BAUDDIV 0x10 (>= 16). One byte of buffer each way; no interrupts are used:
 * the XCP slave polls from the main loop.
 */
#ifndef FW_UART_CMSDK_H
#define FW_UART_CMSDK_H

#include <stdbool.h>
#include <stdint.h>

/** Register block of one CMSDK APB UART. */
typedef struct
{
    uint32_t data;       /**< 0x00 receive / transmit byte */
    uint32_t state;      /**< 0x04 buffer status */
    uint32_t ctrl;       /**< 0x08 enables */
    uint32_t intstatus;  /**< 0x0C interrupt status / clear */
    uint32_t bauddiv;    /**< 0x10 baud rate divider */
} fw_uart_regs_t;

/** UART0, placed at 0x40004000 by the XCP build's link (--defsym, firmware_stub/Makefile). */
extern volatile fw_uart_regs_t fw_reg_uart0;

/**
 * @brief Enable transmitter and receiver.
 * @param[in] bauddiv baud rate divider: the peripheral clock over the baud rate (>= 16)
 */
void uart_cmsdk_init(uint32_t bauddiv);

/**
 * @brief Take a received byte, if there is one.
 * @param[out] byte the byte
 * @return true when a byte was taken
 */
bool uart_cmsdk_receive(uint8_t *byte);

/** @return true when the transmit buffer takes a byte */
bool uart_cmsdk_can_send(void);

/**
 * @brief Send a byte; call only when uart_cmsdk_can_send() is true.
 * @param[in] byte the byte
 */
void uart_cmsdk_send(uint8_t byte);

#endif /* FW_UART_CMSDK_H */
