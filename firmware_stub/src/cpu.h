/**
 * @file cpu.h
 * @brief The few Cortex-M instructions C cannot express, each in its own function.
 *
 * Every inline assembly statement of the firmware is in cpu.c (MISRA C:2012
 * Dir 4.3: assembly encapsulated and isolated); see MISRA_DEVIATIONS.md.
 */
#ifndef FW_CPU_H
#define FW_CPU_H

#include <stdint.h>

/** Data and instruction synchronisation barriers (after CPACR, before using the FPU). */
void fw_cpu_barrier(void);
/** Wait for interrupt. */
void fw_cpu_wfi(void);
/** Mask / unmask configurable interrupts (PRIMASK). */
void fw_cpu_irq_disable(void);
void fw_cpu_irq_enable(void);
/** @return the current main stack pointer */
uint32_t fw_cpu_msp(void);
/** @return the interrupt program status register (active exception number) */
uint32_t fw_cpu_ipsr(void);
/**
 * @brief Semihosting call (ARM semihosting v2, T32 `BKPT 0xAB`). PIL builds only.
 * @param[in] op  operation number in r0
 * @param[in] arg parameter block or value in r1
 * @return r0 after the call
 */
uint32_t fw_cpu_semihost(uint32_t op, const void *arg);
/**
 * @brief Semihosting call whose r1 is a value, not a parameter block. PIL builds only.
 * @param[in] op    operation number in r0
 * @param[in] value value in r1
 * @return r0 after the call
 */
uint32_t fw_cpu_semihost_value(uint32_t op, uint32_t value);
/** Execute a permanently undefined instruction (the deliberate-fault test build). */
void fw_cpu_undefined(void);

#endif /* FW_CPU_H */
