/**
 * @file regs.h
 * @brief Cortex-M system control registers used by the firmware.
 *
 * The objects are placed at their architectural addresses by the linker script
 * (mps2.ld), so C accesses them without converting integers to pointers.
 */
#ifndef FW_REGS_H
#define FW_REGS_H

#include <stdint.h>

extern volatile uint32_t fw_reg_icsr;      /**< SCB ICSR  0xE000ED04 */
extern volatile uint32_t fw_reg_aircr;     /**< SCB AIRCR 0xE000ED0C */
extern volatile uint32_t fw_reg_shpr3;     /**< SCB SHPR3 0xE000ED20 */
extern volatile uint32_t fw_reg_cfsr;      /**< SCB CFSR  0xE000ED28 */
extern volatile uint32_t fw_reg_hfsr;      /**< SCB HFSR  0xE000ED2C */
extern volatile uint32_t fw_reg_mmfar;     /**< SCB MMFAR 0xE000ED34 */
extern volatile uint32_t fw_reg_bfar;      /**< SCB BFAR  0xE000ED38 */
extern volatile uint32_t fw_reg_cpacr;     /**< SCB CPACR 0xE000ED88 */
extern volatile uint32_t fw_reg_syst_csr;  /**< SysTick CSR 0xE000E010 */
extern volatile uint32_t fw_reg_syst_rvr;  /**< SysTick RVR 0xE000E014 */
extern volatile uint32_t fw_reg_syst_cvr;  /**< SysTick CVR 0xE000E018 */

/** CPACR: full access to CP10 and CP11 (the FPU). */
#define FW_CPACR_CP10_CP11_FULL (0x00F00000u)
/** ICSR: clear a pending SysTick. */
#define FW_ICSR_PENDSTCLR       (0x02000000u)
/** ICSR: a SysTick is pending (read). */
#define FW_ICSR_PENDSTSET       (0x04000000u)
/** SysTick CSR bits. */
#define FW_SYST_ENABLE          (0x00000001u)
#define FW_SYST_TICKINT         (0x00000002u)
#define FW_SYST_CLKSOURCE_CPU   (0x00000004u)
/** SysTick reload is 24 bits wide. */
#define FW_SYST_RELOAD_MAX      (0x00FFFFFFu)

#endif /* FW_REGS_H */
