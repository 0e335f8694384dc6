/**
 * @file fault_report.c
 * @brief PIL: report the fault record of an earlier boot on the emulator console (the
 *        line of fault_report.h), so the host sees what the record kept across the
 *        reset.
 */
#include <stdbool.h>
#include <stdint.h>

#include "fault_record.h"
#include "fault_report.h"
#include "semihost.h"

#define REPORT_TEXT_BYTES (384u)

static char report_text[REPORT_TEXT_BYTES];

static uint32_t report_append(uint32_t pos, const char *text);
static uint32_t report_hex(uint32_t pos, const char *label, uint32_t value);

static uint32_t report_append(uint32_t pos, const char *text)
{
    uint32_t p = pos;
    uint32_t i = 0u;
    while ((text[i] != '\0') && (p < (REPORT_TEXT_BYTES - 1u)))
    {
        report_text[p] = text[i];
        p++;
        i++;
    }
    report_text[p] = '\0';
    return p;
}

/* " label0x%08x" */
static uint32_t report_hex(uint32_t pos, const char *label, uint32_t value)
{
    static const char digits[16] = { '0', '1', '2', '3', '4', '5', '6', '7',
                                     '8', '9', 'a', 'b', 'c', 'd', 'e', 'f' };
    char hex[11];
    uint32_t i;
    hex[0] = '0';
    hex[1] = 'x';
    for (i = 0u; i < 8u; i++)
    {
        hex[2u + i] = digits[(value >> (28u - (4u * i))) & 0xFu];
    }
    hex[10] = '\0';
    uint32_t p = report_append(pos, " ");
    p = report_append(p, label);
    return report_append(p, hex);
}

bool pil_fault_record_report(void)
{
    static const char *const frame_labels[FW_FAULT_FRAME_WORDS] =
    {
        "r0=", "r1=", "r2=", "r3=", "r12=", "lr=", "pc=", "xpsr="
    };
    fw_fault_record_t rec;
    const bool valid = fw_fault_record_read(&rec);
    if (valid)
    {
        uint32_t i;
        uint32_t p = report_append(0u, "dynogen-fw: FAULT RECORD");
        p = report_hex(p, "count=", rec.count);
        p = report_hex(p, "exc=", rec.exception);
        for (i = 0u; i < FW_FAULT_FRAME_WORDS; i++)
        {
            p = report_hex(p, frame_labels[i], rec.frame[i]);
        }
        p = report_hex(p, "cfsr=", rec.cfsr);
        p = report_hex(p, "hfsr=", rec.hfsr);
        p = report_hex(p, "mmfar=", rec.mmfar);
        p = report_hex(p, "bfar=", rec.bfar);
        p = report_hex(p, "exc_return=", rec.exc_return);
        (void)report_append(p, (rec.has_frame != 0u) ? " frame=1\n" : " frame=0\n");
        sh_write0(report_text);
        fw_fault_record_clear();
    }
    else
    {
        /* no fault recorded before this boot */
    }
    return valid;
}
