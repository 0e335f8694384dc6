/**
 * @file fault_record.h
 * @brief The record of the last processor fault, kept in RAM across resets.
 *
 * Every fault entry (HardFault and the configurable faults escalated to it, NMI, any
 * exception without a handler) passes through fw_fault_entry(), which stores the
 * stacked frame of the faulting context and the fault status registers before the
 * build's fault reaction (fw_fault()) runs. The record lies in the `.noinit` section
 * (mps2.ld): the reset handler zeroes `.bss` but not `.noinit`, so the record of a
 * fault survives the system reset that the production fault reaction requests, for
 * the next boot or a service tool to read. A check word tells a record from the
 * power-on contents of the RAM.
 */
#ifndef FW_FAULT_RECORD_H
#define FW_FAULT_RECORD_H

#include <stdbool.h>
#include <stdint.h>

/** Words of the stacked exception frame that are recorded: r0-r3, r12, lr, pc, xPSR. */
#define FW_FAULT_FRAME_WORDS (8u)

/** The record (all words, so that the check covers it without padding). */
typedef struct
{
    uint32_t magic;                        /**< FW_FAULT_RECORD_MAGIC when stored */
    uint32_t count;                        /**< faults stored since the record was last invalid */
    uint32_t exception;                    /**< exception number (IPSR), or FW_EXC_* */
    uint32_t exc_return;                   /**< EXC_RETURN of the entry, 0 when not known */
    uint32_t has_frame;                    /**< 1: frame holds the stacked registers */
    uint32_t frame[FW_FAULT_FRAME_WORDS];  /**< r0, r1, r2, r3, r12, lr, pc, xPSR */
    uint32_t cfsr;                         /**< SCB CFSR (UsageFault, BusFault, MemManage status) */
    uint32_t hfsr;                         /**< SCB HFSR */
    uint32_t mmfar;                        /**< SCB MMFAR */
    uint32_t bfar;                         /**< SCB BFAR */
    uint32_t check;                        /**< complement of the XOR of the words above */
} fw_fault_record_t;

/** "FLTR": the record holds a fault. */
#define FW_FAULT_RECORD_MAGIC (0x464C5452u)

/**
 * @brief Store the fault in the record, then run the build's fault reaction
 *        (fw_fault()); does not return.
 * @param[in] exception  exception number (IPSR) or FW_EXC_*
 * @param[in] frame      stacked r0-r3, r12, lr, pc, xPSR of the faulting context, or NULL
 * @param[in] exc_return EXC_RETURN value of the exception entry (0 when not known)
 */
void fw_fault_entry(uint32_t exception, const uint32_t *frame, uint32_t exc_return);

/**
 * @brief Copy the record if it holds a fault.
 * @param[out] copy the record
 * @return true when the record is valid (magic and check word)
 */
bool fw_fault_record_read(fw_fault_record_t *copy);

/** Invalidate the record (after it has been reported). */
void fw_fault_record_clear(void);

#endif /* FW_FAULT_RECORD_H */
