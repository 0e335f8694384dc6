/*
 * Linker script for the ARM MPS2 boards as modelled by QEMU:
 *   mps2-an386 (Cortex-M4F) and mps2-an500 (Cortex-M7).
 * Both share the memory map used here: code in ZBT SSRAM1 at 0x00000000 (4 MiB),
 * data in ZBT SSRAM2/3 at 0x20000000 (4 MiB).
 *
 * RAM layout: the stack comes first, at the bottom of RAM, so that an overflow
 * leaves RAM downwards instead of silently overwriting .data/.bss; then .noinit (kept
 * across resets), .data, .bss.
 *
 * The C startup never converts integers to pointers: the addresses it needs (the
 * .data/.bss/stack extents and the system control registers) are provided here as
 * symbols and objects.
 */
MEMORY
{
    CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rw)  : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)

FW_STACK_SIZE = DEFINED(FW_STACK_SIZE) ? FW_STACK_SIZE : 0x2000;

/* System control space registers (ARMv7-M ARM, B3.2), accessed from C as volatile objects */
fw_reg_icsr    = 0xE000ED04;    /* interrupt control and state */
fw_reg_aircr   = 0xE000ED0C;    /* application interrupt and reset control */
fw_reg_shpr3   = 0xE000ED20;    /* system handler priorities 12-15 (SysTick) */
fw_reg_cfsr    = 0xE000ED28;    /* configurable fault status */
fw_reg_hfsr    = 0xE000ED2C;    /* hard fault status */
fw_reg_mmfar   = 0xE000ED34;    /* memory management fault address */
fw_reg_bfar    = 0xE000ED38;    /* bus fault address */
fw_reg_cpacr   = 0xE000ED88;    /* coprocessor access control (FPU enable) */
fw_reg_syst_csr = 0xE000E010;   /* SysTick control and status */
fw_reg_syst_rvr = 0xE000E014;   /* SysTick reload value */
fw_reg_syst_cvr = 0xE000E018;   /* SysTick current value */

SECTIONS
{
    /* Vector table at address 0: initial main stack pointer, then the handlers. */
    .vectors ORIGIN(CODE) :
    {
        LONG(ADDR(.stack) + SIZEOF(.stack))
        KEEP(*(.rodata.fw_vector_table))
    } > CODE

    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.* .constdata .constdata.*)
        . = ALIGN(4);
        /* extents for the reset handler (see fw_init_table_t in src/startup.h) */
        fw_init_table = .;
        LONG(LOADADDR(.data))
        LONG(ADDR(.data))
        LONG(SIZEOF(.data) / 4)
        LONG(ADDR(.bss))
        LONG(SIZEOF(.bss) / 4)
        LONG(ADDR(.stack))
        LONG(SIZEOF(.stack) / 4)
        LONG(ADDR(.stack))
    } > CODE

    .ARM.exidx :
    {
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    } > CODE

    .stack (NOLOAD) :
    {
        . = ALIGN(8);
        . = . + FW_STACK_SIZE;
        . = ALIGN(8);
    } > RAM

    /* Not zeroed by the reset handler, not loaded: the fault record (src/fault_record.c)
       keeps the last fault across a system reset. Its input section is taken here
       before .bss collects the others. */
    .noinit (NOLOAD) :
    {
        . = ALIGN(4);
        KEEP(*(.noinit .noinit.* .bss.fw_fault_record))
        . = ALIGN(4);
    } > RAM

    .data :
    {
        . = ALIGN(4);
        *(.data .data.*)
        . = ALIGN(4);
    } > RAM AT > CODE

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
    } > RAM

    /DISCARD/ :
    {
        *(.ARM.attributes.discarded)
    }
}
