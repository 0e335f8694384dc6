/**
 * @file semihost.c
 * @brief Semihosting layer of the PIL build (see semihost.h).
 *
 * Parameter blocks are structs of 32-bit members (pointers are 32 bits on the
 * target), passed by address: no pointer is converted to an integer.
 */
#include <stdint.h>

#include "cpu.h"
#include "semihost.h"

#define SYS_OPEN          (0x01u)
#define SYS_CLOSE         (0x02u)
#define SYS_WRITE0        (0x04u)
#define SYS_WRITE         (0x05u)
#define SYS_READ          (0x06u)
#define SYS_SEEK          (0x0Au)
#define SYS_EXIT          (0x18u)
#define SYS_EXIT_EXTENDED (0x20u)

#define ADP_STOPPED_APPLICATION_EXIT (0x20026u)
#define ADP_STOPPED_RUNTIME_ERROR    (0x20023u)

/** Longest file name accepted. */
#define SH_NAME_MAX (255u)

typedef struct
{
    const char *name;
    uint32_t mode;
    uint32_t length;
} sh_open_block_t;

typedef struct
{
    int32_t handle;
} sh_handle_block_t;

typedef struct
{
    int32_t handle;
    void *buf;
    uint32_t length;
} sh_read_block_t;

typedef struct
{
    int32_t handle;
    const void *buf;
    uint32_t length;
} sh_write_block_t;

typedef struct
{
    int32_t handle;
    uint32_t position;
} sh_seek_block_t;

typedef struct
{
    uint32_t reason;
    uint32_t subcode;
} sh_exit_block_t;

static uint32_t sh_strlen(const char *text);
static uint32_t sh_transferred(uint32_t len, uint32_t not_done);

static uint32_t sh_strlen(const char *text)
{
    uint32_t n = 0u;
    while ((n < SH_NAME_MAX) && (text[n] != '\0'))
    {
        n++;
    }
    return n;
}

/* bytes transferred by SYS_READ / SYS_WRITE, which return the count NOT transferred */
static uint32_t sh_transferred(uint32_t len, uint32_t not_done)
{
    uint32_t result;
    if (not_done > len)
    {
        result = 0u;
    }
    else
    {
        result = len - not_done;
    }
    return result;
}

int32_t sh_open(const char *name, uint32_t mode)
{
    sh_open_block_t block;
    block.name = name;
    block.mode = mode;
    block.length = sh_strlen(name);
    return (int32_t)fw_cpu_semihost(SYS_OPEN, &block);
}

int32_t sh_close(int32_t handle)
{
    sh_handle_block_t block;
    block.handle = handle;
    return (int32_t)fw_cpu_semihost(SYS_CLOSE, &block);
}

uint32_t sh_read(int32_t handle, void *buf, uint32_t len)
{
    sh_read_block_t block;
    block.handle = handle;
    block.buf = buf;
    block.length = len;
    return sh_transferred(len, fw_cpu_semihost(SYS_READ, &block));
}

uint32_t sh_write(int32_t handle, const void *buf, uint32_t len)
{
    sh_write_block_t block;
    block.handle = handle;
    block.buf = buf;
    block.length = len;
    return sh_transferred(len, fw_cpu_semihost(SYS_WRITE, &block));
}

int32_t sh_seek(int32_t handle, uint32_t pos)
{
    sh_seek_block_t block;
    block.handle = handle;
    block.position = pos;
    return (int32_t)fw_cpu_semihost(SYS_SEEK, &block);
}

void sh_write0(const char *text)
{
    (void)fw_cpu_semihost(SYS_WRITE0, text);
}

void sh_exit(uint32_t code)
{
    sh_exit_block_t block;
    block.reason = ADP_STOPPED_APPLICATION_EXIT;
    block.subcode = code;
    (void)fw_cpu_semihost(SYS_EXIT_EXTENDED, &block);
    /* only reached when SYS_EXIT_EXTENDED is not supported */
    if (code == 0u)
    {
        (void)fw_cpu_semihost_value(SYS_EXIT, ADP_STOPPED_APPLICATION_EXIT);
    }
    else
    {
        (void)fw_cpu_semihost_value(SYS_EXIT, ADP_STOPPED_RUNTIME_ERROR);
    }
    for (;;)
    {
        fw_cpu_wfi();
    }
}
