/**
 * @file bench_echo.c
 * @brief A healthy bench for the supervisor (bench_echo.h). Written by the control
 *        interrupt only (bench_echo_read, then bench_echo_command, within one tick).
 */
#include <stdint.h>

#include "bench_echo.h"
#include "control_loop.h"

#if FW_SUPERVISOR

#if defined(FW_PRECISION_F32)
#define ECHO_ZERO (0.0f)
#define ECHO_ONE (1.0f)
#else
#define ECHO_ZERO (0.0)
#define ECHO_ONE (1.0)
#endif

static fw_real_t echo_torque;    /* the inverter's torque estimate at the next sample, N*m */

void bench_echo_read(hal_bench_t *bench)
{
    static fw_real_t echo_time;  /* timestamp of this sample, s */
    bench->ref_time = echo_time;
    bench->t_dyno = echo_torque;
    bench->t_shaft = ECHO_ZERO;
    bench->t_dm = ECHO_ZERO;
    bench->reset = ECHO_ZERO;
    echo_time = echo_time + control_loop_instance()->params.ts;
}

void bench_echo_command(fw_real_t torque_cmd)
{
    const fw_real_t lag = control_loop_supervisor()->params.dyno_lag;
    echo_torque = (lag * echo_torque) + ((ECHO_ONE - lag) * torque_cmd);
}

#endif
