/**
 * @file semihost.h
 * @brief ARM semihosting (v2.0) file I/O, text output and exit; PIL builds only.
 *
 * Operations used (ARM "Semihosting for AArch32 and AArch64", version 2.0):
 *   SYS_OPEN 0x01, SYS_CLOSE 0x02, SYS_WRITE0 0x04, SYS_WRITE 0x05, SYS_READ 0x06,
 *   SYS_SEEK 0x0A, SYS_EXIT 0x18, SYS_EXIT_EXTENDED 0x20.
 * File names are relative to the working directory of the emulator.
 * The production build contains none of this: a semihosting call without a
 * debugger attached stops a real core.
 */
#ifndef FW_SEMIHOST_H
#define FW_SEMIHOST_H

#include <stdint.h>

/** SYS_OPEN modes (ISO C fopen equivalents). */
#define SH_MODE_READ_BINARY  (1u)   /* "rb" */
#define SH_MODE_WRITE_BINARY (5u)   /* "wb" */

/** Invalid handle. */
#define SH_INVALID_HANDLE (-1)

/**
 * @brief Open a host file.
 * @param[in] name NUL-terminated file name
 * @param[in] mode SH_MODE_*
 * @return handle, or SH_INVALID_HANDLE
 */
int32_t sh_open(const char *name, uint32_t mode);

/** @brief Close a host file. @param[in] handle file handle @return 0 on success */
int32_t sh_close(int32_t handle);

/**
 * @brief Read up to len bytes.
 * @param[in]  handle file handle
 * @param[out] buf    destination
 * @param[in]  len    bytes requested
 * @return bytes read
 */
uint32_t sh_read(int32_t handle, void *buf, uint32_t len);

/**
 * @brief Write len bytes.
 * @param[in] handle file handle
 * @param[in] buf    source
 * @param[in] len    bytes to write
 * @return bytes written
 */
uint32_t sh_write(int32_t handle, const void *buf, uint32_t len);

/** @brief Move to an absolute position. @param[in] handle file handle @param[in] pos byte offset @return 0 on success */
int32_t sh_seek(int32_t handle, uint32_t pos);

/** @brief Write a NUL-terminated string to the emulator's console. @param[in] text string */
void sh_write0(const char *text);

/**
 * @brief End the emulation with an exit status (SYS_EXIT_EXTENDED; falls back to
 *        SYS_EXIT, which can only tell success from failure). Does not return.
 * @param[in] code exit status, 0 = success
 */
void sh_exit(uint32_t code);

#endif /* FW_SEMIHOST_H */
