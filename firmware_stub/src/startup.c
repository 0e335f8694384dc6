/**
 * @file startup.c
 * @brief Vector table and reset handler (C only; no vendor or library start-up code).
 *
 * Reset sequence:
 *   1. the core loads SP from word 0 and the PC from word 1 of the vector table;
 *   2. Reset_Handler enables the FPU (CPACR) before any floating-point instruction
 *      can run (the code is built with -mfloat-abi=hard: any function may use it);
 *   3. .data is copied from its load address, .bss is zeroed;
 *   4. main() runs; it does not return (if it does, that is reported as a fault).
 * The init loops are word loops over extents given by the linker script; this file
 * is compiled with -fno-tree-loop-distribute-patterns so they are not turned into
 * library calls.
 */
#include <stddef.h>
#include <stdint.h>

#include "cpu.h"
#include "fault_record.h"
#include "regs.h"
#include "startup.h"

/** Number of external interrupt vectors reserved (MPS2 has 32 used by the FPGA image). */
#define FW_N_EXTERNAL_IRQ (32u)

static void fw_copy_data(void);
static void fw_zero_bss(void);

/*
 * Vector table from entry 1 (entry 0, the initial stack pointer, is written by the
 * linker script just before this object, section .rodata.fw_vector_table).
 */
extern const fw_handler_t fw_vector_table[15u + FW_N_EXTERNAL_IRQ];
const fw_handler_t fw_vector_table[15u + FW_N_EXTERNAL_IRQ] =
{
    Reset_Handler,      /*  1 Reset */
    NMI_Handler,        /*  2 NMI */
    HardFault_Handler,  /*  3 HardFault */
    HardFault_Handler,  /*  4 MemManage (escalates to HardFault unless enabled) */
    HardFault_Handler,  /*  5 BusFault */
    HardFault_Handler,  /*  6 UsageFault */
    NULL,               /*  7 reserved */
    NULL,               /*  8 reserved */
    NULL,               /*  9 reserved */
    NULL,               /* 10 reserved */
    Default_Handler,    /* 11 SVCall */
    Default_Handler,    /* 12 DebugMonitor */
    NULL,               /* 13 reserved */
    Default_Handler,    /* 14 PendSV */
    SysTick_Handler,    /* 15 SysTick: the control timer */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 0-3 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 4-7 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 8-11 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 12-15 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 16-19 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 20-23 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler,   /* IRQ 24-27 */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler    /* IRQ 28-31 */
};

static void fw_copy_data(void)
{
    uint32_t i;
    for (i = 0u; i < fw_init_table.data_words; i++)
    {
        fw_init_table.data[i] = fw_init_table.data_load[i];
    }
}

static void fw_zero_bss(void)
{
    uint32_t i;
    for (i = 0u; i < fw_init_table.bss_words; i++)
    {
        fw_init_table.bss[i] = 0u;
    }
}

void Reset_Handler(void)
{
    /* FPU first: CP10/CP11 full access, then barriers so the next instruction sees it */
    fw_reg_cpacr = fw_reg_cpacr | FW_CPACR_CP10_CP11_FULL;
    fw_cpu_barrier();
    fw_copy_data();
    fw_zero_bss();
    (void)main();
    fw_fault_entry(FW_EXC_MAIN_RETURNED, NULL, 0u);
}

void NMI_Handler(void)
{
    fw_fault_entry(FW_EXC_NMI, NULL, 0u);
}

void Default_Handler(void)
{
    fw_fault_entry(fw_cpu_ipsr() & 0x1FFu, NULL, 0u);
}
