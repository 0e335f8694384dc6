/**
 * @file cpu.c
 * @brief Inline assembly of the firmware, isolated (MISRA Dir 4.3; deviation of
 *        Rule 1.2 for the `__asm__` extension, see MISRA_DEVIATIONS.md).
 */
#include "cpu.h"
#include "startup.h"

void fw_cpu_barrier(void)
{
    __asm__ volatile ("dsb 0xF\n\tisb 0xF" : : : "memory");
}

void fw_cpu_wfi(void)
{
    __asm__ volatile ("wfi" : : : "memory");
}

void fw_cpu_irq_disable(void)
{
    __asm__ volatile ("cpsid i" : : : "memory");
}

void fw_cpu_irq_enable(void)
{
    __asm__ volatile ("cpsie i" : : : "memory");
}

uint32_t fw_cpu_msp(void)
{
    uint32_t sp;
    __asm__ volatile ("mrs %0, msp" : "=r" (sp));
    return sp;
}

uint32_t fw_cpu_ipsr(void)
{
    uint32_t ipsr;
    __asm__ volatile ("mrs %0, ipsr" : "=r" (ipsr));
    return ipsr;
}

#if defined(FW_PIL)
uint32_t fw_cpu_semihost(uint32_t op, const void *arg)
{
    uint32_t result;
    __asm__ volatile (
        "mov r0, %1\n\t"
        "mov r1, %2\n\t"
        "bkpt 0xAB\n\t"
        "mov %0, r0"
        : "=r" (result)
        : "r" (op), "r" (arg)
        : "r0", "r1", "memory");
    return result;
}

uint32_t fw_cpu_semihost_value(uint32_t op, uint32_t value)
{
    uint32_t result;
    __asm__ volatile (
        "mov r0, %1\n\t"
        "mov r1, %2\n\t"
        "bkpt 0xAB\n\t"
        "mov %0, r0"
        : "=r" (result)
        : "r" (op), "r" (value)
        : "r0", "r1", "memory");
    return result;
}

void fw_cpu_undefined(void)
{
    __asm__ volatile ("udf #0" : : : "memory");
}
#endif

/*
 * HardFault entry: the stacked exception frame is on the main or the process stack
 * (EXC_RETURN bit 2); pass it, the exception number and EXC_RETURN to fw_fault_entry()
 * (fault_record.c: the fault record, then the build's fw_fault()).
 * Naked: no prologue may move the stack pointer before it is read.
 */
__attribute__((naked)) void HardFault_Handler(void)
{
    __asm__ volatile (
        "tst lr, #4\n\t"
        "ite eq\n\t"
        "mrseq r1, msp\n\t"
        "mrsne r1, psp\n\t"
        "mrs r0, ipsr\n\t"
        "mov r2, lr\n\t"
        "b fw_fault_entry\n\t");
}
