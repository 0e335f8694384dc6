/**
 * @file stack_probe.c
 * @brief Stack painting: measured worst-case stack depth.
 *
 * pil_stack_paint() fills the stack from its lowest word up to the caller's frame
 * with a pattern; pil_stack_depth() finds the lowest word no longer holding it.
 * A function that happens to store the pattern value itself at its deepest word
 * would be under-measured by one word; the pattern is not a plausible float or
 * return address.
 */
#include <stdint.h>

#include "cpu.h"
#include "pil.h"
#include "startup.h"

#define PIL_STACK_PATTERN (0xA5C3E1F7u)

void pil_stack_paint(void)
{
    const uint32_t sp = fw_cpu_msp();
    uint32_t words;
    uint32_t i;
    if (sp > fw_init_table.stack_base)
    {
        words = (sp - fw_init_table.stack_base) / 4u;
    }
    else
    {
        words = 0u;
    }
    if (words > fw_init_table.stack_words)
    {
        words = fw_init_table.stack_words;
    }
    else
    {
        /* sp inside the stack region, as expected */
    }
    for (i = 0u; i < words; i++)
    {
        fw_init_table.stack[i] = PIL_STACK_PATTERN;
    }
}

uint32_t pil_stack_depth(uint32_t sp_ref)
{
    uint32_t i = 0u;
    uint32_t lowest;
    uint32_t depth;
    while ((i < fw_init_table.stack_words) && (fw_init_table.stack[i] == PIL_STACK_PATTERN))
    {
        i++;
    }
    lowest = fw_init_table.stack_base + (i * 4u);
    if (sp_ref > lowest)
    {
        depth = sp_ref - lowest;
    }
    else
    {
        depth = 0u;
    }
    return depth;
}
