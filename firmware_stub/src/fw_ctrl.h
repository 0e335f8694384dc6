/**
 * @file fw_ctrl.h
 * @brief Precision selection: the firmware is written once against fw_* names and
 *        built for the f32 or the f64 generated controller (-DFW_PRECISION_F32 or
 *        -DFW_PRECISION_F64).
 */
#ifndef FW_CTRL_H
#define FW_CTRL_H

#include <stdint.h>

#if defined(FW_PRECISION_F32) && !defined(FW_PRECISION_F64)

#include "dynogen_ctrl_f32.h"
typedef float32_t fw_real_t;                       /**< real type of the controller */
typedef dynogen_ctrl_f32_t fw_ctrl_t;              /**< controller instance */
typedef dynogen_ctrl_in_f32_t fw_ctrl_in_t;
typedef dynogen_ctrl_out_f32_t fw_ctrl_out_t;
#define fw_ctrl_init dynogen_ctrl_init_f32
#define fw_ctrl_reset dynogen_ctrl_reset_f32
#define fw_ctrl_step dynogen_ctrl_step_f32
#define FW_CTRL_DEFAULT_PARAMS dynogen_ctrl_default_params_f32
#define FW_REAL_HALF (0.5f)
#define FW_REAL_US_PER_S (1.0e6f)
#define FW_REAL_PERIOD_MAX_US (500000.0f)

#elif defined(FW_PRECISION_F64) && !defined(FW_PRECISION_F32)

#include "dynogen_ctrl_f64.h"
typedef float64_t fw_real_t;
typedef dynogen_ctrl_f64_t fw_ctrl_t;
typedef dynogen_ctrl_in_f64_t fw_ctrl_in_t;
typedef dynogen_ctrl_out_f64_t fw_ctrl_out_t;
#define fw_ctrl_init dynogen_ctrl_init_f64
#define fw_ctrl_reset dynogen_ctrl_reset_f64
#define fw_ctrl_step dynogen_ctrl_step_f64
#define FW_CTRL_DEFAULT_PARAMS dynogen_ctrl_default_params_f64
#define FW_REAL_HALF (0.5)
#define FW_REAL_US_PER_S (1.0e6)
#define FW_REAL_PERIOD_MAX_US (500000.0)

#else
#error "define exactly one of FW_PRECISION_F32, FW_PRECISION_F64"
#endif

#endif /* FW_CTRL_H */
