/**
 * @file startup.h
 * @brief Reset and exception entry points of the dyno speed-controller firmware.
 *
 * The vector table, the reset handler and the fault entries are in startup.c and
 * cpu.c; every fault entry stores the fault record first (fault_record.c,
 * fw_fault_entry()); what a fault then does (report and exit under PIL, safe torque and
 * reset in production) is in fault_pil.c / fault_prod.c behind fw_fault().
 */
#ifndef FW_STARTUP_H
#define FW_STARTUP_H

#include <stdint.h>

/** Memory extents written by the linker script (mps2.ld, symbol fw_init_table). */
typedef struct
{
    const uint32_t *data_load;   /**< load address of .data in code memory */
    uint32_t *data;              /**< run address of .data in RAM */
    uint32_t data_words;         /**< size of .data in 32-bit words */
    uint32_t *bss;               /**< start of .bss */
    uint32_t bss_words;          /**< size of .bss in 32-bit words */
    uint32_t *stack;             /**< lowest word of the main stack */
    uint32_t stack_words;        /**< size of the main stack in 32-bit words */
    uint32_t stack_base;         /**< address of the lowest stack word, as a number */
} fw_init_table_t;

/** Extents of .data, .bss and the stack (defined by the linker script). */
extern const fw_init_table_t fw_init_table;

/** Exception number of the NMI (faults pass the IPSR value, 3..6 for HardFault..UsageFault). */
#define FW_EXC_NMI          (2u)
/** Not an exception: main() returned (main_prod.c also reports 257: the control
 *  timer could not be started). */
#define FW_EXC_MAIN_RETURNED (256u)

/** Handler type of the vector table. */
typedef void (*fw_handler_t)(void);

/** Reset entry: FPU on, .data copied, .bss zeroed, then main(). */
void Reset_Handler(void);
/** Any exception without its own handler. */
void Default_Handler(void);
/** NMI: reported as a fault. */
void NMI_Handler(void);
/** HardFault and the configurable faults: entry in cpu.c passes the stacked frame. */
void HardFault_Handler(void);
/** SysTick: the control timer (hal_systick.c). */
void SysTick_Handler(void);

/**
 * @brief Fault reaction of the build, called by fw_fault_entry() once the fault is
 *        recorded; does not return.
 * @param[in] exception  exception number (FW_EXC_*), or the IPSR value
 * @param[in] frame      stacked r0-r3, r12, lr, pc, xPSR of the faulting context, or NULL
 * @param[in] exc_return EXC_RETURN value of the exception entry (0 when not known)
 */
void fw_fault(uint32_t exception, const uint32_t *frame, uint32_t exc_return);

/** The application entry (main_prod.c or main_pil.c). */
int main(void);

#endif /* FW_STARTUP_H */
