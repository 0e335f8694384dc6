/**
 * @file fault_record.c
 * @brief The fault record (see fault_record.h): stored by the fault entry, read and
 *        cleared by the application.
 *
 * The record object is placed by the linker script in `.noinit` (its input section
 * `.bss.fw_fault_record`, routed there by mps2.ld ahead of `.bss`), which the reset
 * handler does not zero: its contents at boot are whatever the RAM held, and only the
 * magic and check words make it a record. It is volatile so that every word is in RAM
 * before the fault reaction resets the core.
 */
#include <stddef.h>
#include <stdint.h>

#include "fault_record.h"
#include "regs.h"
#include "startup.h"

/** The count stops here. */
#define FW_FAULT_COUNT_MAX (0xFFFFFFFFu)

static volatile fw_fault_record_t fw_fault_record;

static uint32_t fault_record_check(const fw_fault_record_t *rec);
static void fault_record_copy(fw_fault_record_t *copy);

/* complement of the XOR of every word but the check itself */
static uint32_t fault_record_check(const fw_fault_record_t *rec)
{
    uint32_t x = rec->magic ^ rec->count ^ rec->exception ^ rec->exc_return ^ rec->has_frame;
    uint32_t i;
    for (i = 0u; i < FW_FAULT_FRAME_WORDS; i++)
    {
        x ^= rec->frame[i];
    }
    x ^= rec->cfsr ^ rec->hfsr ^ rec->mmfar ^ rec->bfar;
    return ~x;
}

static void fault_record_copy(fw_fault_record_t *copy)
{
    uint32_t i;
    copy->magic = fw_fault_record.magic;
    copy->count = fw_fault_record.count;
    copy->exception = fw_fault_record.exception;
    copy->exc_return = fw_fault_record.exc_return;
    copy->has_frame = fw_fault_record.has_frame;
    for (i = 0u; i < FW_FAULT_FRAME_WORDS; i++)
    {
        copy->frame[i] = fw_fault_record.frame[i];
    }
    copy->cfsr = fw_fault_record.cfsr;
    copy->hfsr = fw_fault_record.hfsr;
    copy->mmfar = fw_fault_record.mmfar;
    copy->bfar = fw_fault_record.bfar;
    copy->check = fw_fault_record.check;
}

bool fw_fault_record_read(fw_fault_record_t *copy)
{
    fault_record_copy(copy);
    return (copy->magic == FW_FAULT_RECORD_MAGIC) && (copy->check == fault_record_check(copy));
}

void fw_fault_record_clear(void)
{
    fw_fault_record.magic = 0u;
    fw_fault_record.check = 0u;
}

void fw_fault_entry(uint32_t exception, const uint32_t *frame, uint32_t exc_return)
{
    fw_fault_record_t rec;
    uint32_t i;
    /* the count goes on from a valid record of an earlier fault (before a reset) */
    uint32_t count = 1u;
    if (fw_fault_record_read(&rec))
    {
        count = rec.count;
        if (count < FW_FAULT_COUNT_MAX)
        {
            count = count + 1u;
        }
        else
        {
            /* saturated */
        }
    }
    else
    {
        /* the first fault since the record was invalid */
    }
    rec.magic = FW_FAULT_RECORD_MAGIC;
    rec.count = count;
    rec.exception = exception;
    rec.exc_return = exc_return;
    rec.has_frame = 0u;
    for (i = 0u; i < FW_FAULT_FRAME_WORDS; i++)
    {
        rec.frame[i] = 0u;
    }
    if (frame != NULL)
    {
        rec.has_frame = 1u;
        for (i = 0u; i < FW_FAULT_FRAME_WORDS; i++)
        {
            rec.frame[i] = frame[i];
        }
    }
    else
    {
        /* no stacked frame (not entered through HardFault_Handler) */
    }
    rec.cfsr = fw_reg_cfsr;
    rec.hfsr = fw_reg_hfsr;
    rec.mmfar = fw_reg_mmfar;
    rec.bfar = fw_reg_bfar;
    rec.check = fault_record_check(&rec);
    fw_fault_record.magic = rec.magic;
    fw_fault_record.count = rec.count;
    fw_fault_record.exception = rec.exception;
    fw_fault_record.exc_return = rec.exc_return;
    fw_fault_record.has_frame = rec.has_frame;
    for (i = 0u; i < FW_FAULT_FRAME_WORDS; i++)
    {
        fw_fault_record.frame[i] = rec.frame[i];
    }
    fw_fault_record.cfsr = rec.cfsr;
    fw_fault_record.hfsr = rec.hfsr;
    fw_fault_record.mmfar = rec.mmfar;
    fw_fault_record.bfar = rec.bfar;
    fw_fault_record.check = rec.check;
    fw_fault(exception, frame, exc_return);
}
