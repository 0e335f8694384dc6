/**
 * @file fw_ctrl.h
 * @brief The controller the firmware is built for. The firmware is written once
 *        against fw_ctrl_* names: fw_model.h (written by the Makefile from
 *        fw_model.h.in for MODEL=<C prefix>) maps them onto one generated model, and
 *        -DFW_PRECISION_F32 or -DFW_PRECISION_F64 selects the real type.
 *
 * The production firmware runs a dyno speed controller (FW_CTRL_SPEED_CONTROLLER): its
 * inputs include the measured dyno speed omega_meas (from the speed sensor), its
 * outputs torque_cmd and the status word, its parameters the sample time ts; every
 * other input comes from the real-time model link. The PIL build runs any model:
 * without a speed sensor every input comes from the link (the vector player).
 */
#ifndef FW_CTRL_H
#define FW_CTRL_H

#include <stdint.h>

#include "dynogen_types.h"
#include "fw_model.h"

#if defined(FW_PRECISION_F32) && !defined(FW_PRECISION_F64)

typedef float32_t fw_real_t;                       /**< real type of the controller */

#elif defined(FW_PRECISION_F64) && !defined(FW_PRECISION_F32)

typedef float64_t fw_real_t;

#else
#error "define exactly one of FW_PRECISION_F32, FW_PRECISION_F64"
#endif

#endif /* FW_CTRL_H */
