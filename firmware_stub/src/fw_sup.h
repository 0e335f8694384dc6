/**
 * @file fw_sup.h
 * @brief The safety supervisor the control loop steps after the speed controller
 *        (FW_SUPERVISOR, fw_model.h): the generated model of registry name
 *        `supervisor`, C prefix dynogen_sup, in the firmware's precision, under
 *        fw_sup_* names. No other firmware file names it.
 */
#ifndef FW_SUP_H
#define FW_SUP_H

#include "fw_ctrl.h"

#if FW_SUPERVISOR

#if defined(FW_PRECISION_F32)

#include "dynogen_sup_f32.h"

typedef dynogen_sup_f32_t fw_sup_t;          /**< instance: parameters and state */
typedef dynogen_sup_in_f32_t fw_sup_in_t;    /**< inputs of one sample */
typedef dynogen_sup_out_f32_t fw_sup_out_t;  /**< outputs of one sample */

#define fw_sup_init dynogen_sup_init_f32
#define fw_sup_reset dynogen_sup_reset_f32
#define fw_sup_step dynogen_sup_step_f32
#define FW_SUP_DEFAULT_PARAMS dynogen_sup_default_params_f32

#else

#include "dynogen_sup_f64.h"

typedef dynogen_sup_f64_t fw_sup_t;
typedef dynogen_sup_in_f64_t fw_sup_in_t;
typedef dynogen_sup_out_f64_t fw_sup_out_t;

#define fw_sup_init dynogen_sup_init_f64
#define fw_sup_reset dynogen_sup_reset_f64
#define fw_sup_step dynogen_sup_step_f64
#define FW_SUP_DEFAULT_PARAMS dynogen_sup_default_params_f64

#endif

#endif /* FW_SUPERVISOR */

#endif /* FW_SUP_H */
