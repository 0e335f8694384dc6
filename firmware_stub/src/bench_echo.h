/**
 * @file bench_echo.h
 * @brief A healthy bench's answers to the supervisor, for the builds that run without a
 *        bench (PIL, XCP): the real-time model's timestamp advancing by ts every tick,
 *        the inverter's torque estimate the first-order response of the dyno torque loop
 *        to the commands sent (the supervisor's own lag parameter), shaft and DM torque
 *        zero, no reset request.
 */
#ifndef FW_BENCH_ECHO_H
#define FW_BENCH_ECHO_H

#include "hal.h"

#if FW_SUPERVISOR
/**
 * @brief This sample's bench signals.
 * @param[out] bench the signals
 */
void bench_echo_read(hal_bench_t *bench);

/**
 * @brief The torque command sent to the dyno this sample (the next sample's estimate
 *        responds to it).
 * @param[in] torque_cmd N*m
 */
void bench_echo_command(fw_real_t torque_cmd);
#endif

#endif /* FW_BENCH_ECHO_H */
