/**
 * @file fw_ctrl.h
 * @brief The controller the firmware is built for. The firmware is written once
 *        against fw_ctrl_* names: fw_model.h (written by the Makefile from
 *        fw_model.h.in for MODEL=<C prefix>) maps them onto one generated model, and
 *        -DFW_PRECISION_F32 or -DFW_PRECISION_F64 selects the real type.
 *
 * The firmware runs a dyno speed controller: its inputs include the measured dyno
 * speed omega_meas (from the speed sensor), its outputs torque_cmd and the status
 * word, its parameters the sample time ts. Every other input comes from the
 * real-time model link.
 */
#ifndef FW_CTRL_H
#define FW_CTRL_H

#include <stdint.h>

#include "dynogen_types.h"
#include "fw_model.h"

#if defined(FW_PRECISION_F32) && !defined(FW_PRECISION_F64)

typedef float32_t fw_real_t;                       /**< real type of the controller */
#define FW_REAL_HALF (0.5f)
#define FW_REAL_US_PER_S (1.0e6f)
#define FW_REAL_PERIOD_MAX_US (500000.0f)

#elif defined(FW_PRECISION_F64) && !defined(FW_PRECISION_F32)

typedef float64_t fw_real_t;
#define FW_REAL_HALF (0.5)
#define FW_REAL_US_PER_S (1.0e6)
#define FW_REAL_PERIOD_MAX_US (500000.0)

#else
#error "define exactly one of FW_PRECISION_F32, FW_PRECISION_F64"
#endif

#endif /* FW_CTRL_H */
