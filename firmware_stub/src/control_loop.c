/**
 * @file control_loop.c
 * @brief The dyno speed control loop, for the model of fw_model.h.
 *
 * The controller instance is owned by this file. It is written by the control
 * timer interrupt only (control_loop_tick) while the timer runs, and by
 * control_loop_init/reset only while it is stopped, so no locking is needed. The same
 * holds for the supervisor's instance and the timing supervision (control_timing).
 *
 * Overrun detection: the SysTick exception cannot preempt its own handler, so when the
 * timer expires again while a tick runs, that expiry stays pending. The tick tests it
 * after its step, before it sends the outputs (hal_control_timer_overrun()): a pending
 * expiry means this tick's outputs leave after the next period began. A run of
 * CONTROL_OVERRUN_TRIP such ticks latches the safe state (control_loop.h).
 *
 * With the supervisor (FW_SUPERVISOR, speed controllers), the tick steps it after the
 * controller: the controller's inputs and outputs, the bench's further signals
 * (hal_bench_read) in, the torque command to the dyno out. The controller's outputs
 * still go to hal_outputs_write (status word, PIL record); the dyno gets the
 * supervisor's command (hal_dyno_torque_write), or zero once the overrun safe state is
 * latched, which takes precedence.
 *
 * The PIL build can slow the step down (FW_SLOW_LOOPS > 0: a busy loop after the
 * step, on the ticks FW_SLOW_FROM, FW_SLOW_RUN select; firmware_stub/Makefile), to
 * show the detection and the safe state under the emulator.
 */
#include <stdbool.h>
#include <stdint.h>

#include "control_loop.h"
#include "hal.h"

#if defined(FW_PRECISION_F32)
#define FW_REAL_HALF (0.5f)
#define FW_REAL_PERIOD_MAX_US (500000.0f)
#else
#define FW_REAL_HALF (0.5)
#define FW_REAL_PERIOD_MAX_US (500000.0)
#endif

/** Counters saturate here. */
#define CONTROL_COUNT_MAX (0xFFFFFFFFu)

#if !defined(FW_SLOW_LOOPS)
#define FW_SLOW_LOOPS (0u)
#endif

static fw_ctrl_t control_instance;
static control_loop_timing_t control_timing;
#if FW_SUPERVISOR
static fw_sup_t control_supervisor;
static fw_sup_in_t control_sup_in;       /* the supervisor's last sample */
static fw_sup_out_t control_sup_out;
static fw_real_t control_supervise(const fw_ctrl_in_t *in, const fw_ctrl_out_t *out);
#endif

static fw_real_t control_period_us(void);
static uint32_t control_saturating_inc(uint32_t n);
static void control_timing_check(void);
#if FW_SLOW_LOOPS > 0u
static void control_slow_down(uint32_t tick);
#endif

#if FW_CTRL_PERIOD_US == 0u
/* the parameters' sample time ts, in microseconds */
static fw_real_t control_period_us(void)
{
    return control_instance.params.ts * (fw_real_t)1000000u;
}
#else
/* a model without ts: the period the build gives */
static fw_real_t control_period_us(void)
{
    return (fw_real_t)FW_CTRL_PERIOD_US;
}
#endif

static uint32_t control_saturating_inc(uint32_t n)
{
    uint32_t next = n;
    if (n < CONTROL_COUNT_MAX)
    {
        next = n + 1u;
    }
    else
    {
        /* saturated */
    }
    return next;
}

/* the overrun test of the current tick; latches the safe state */
static void control_timing_check(void)
{
    /* elapsed first: if the period ends between the two reads, the pending test sees it */
    const uint32_t elapsed = hal_control_timer_elapsed();
    if (hal_control_timer_overrun())
    {
        control_timing.overruns = control_saturating_inc(control_timing.overruns);
        control_timing.consecutive = control_saturating_inc(control_timing.consecutive);
        if (control_timing.consecutive > control_timing.consecutive_max)
        {
            control_timing.consecutive_max = control_timing.consecutive;
        }
        else
        {
            /* not a longer run */
        }
        if ((control_timing.consecutive >= CONTROL_OVERRUN_TRIP)
            && (control_timing.fault_code == CONTROL_FAULT_NONE))
        {
            control_timing.fault_code = CONTROL_FAULT_OVERRUN;
            control_timing.trip_tick = control_timing.ticks;
        }
        else
        {
            /* below the trip count, or latched already */
        }
    }
    else
    {
        control_timing.consecutive = 0u;
        if (elapsed > control_timing.response_max)
        {
            control_timing.response_max = elapsed;
        }
        else
        {
            /* not longer */
        }
    }
    control_timing.ticks = control_saturating_inc(control_timing.ticks);
}

#if FW_SLOW_LOOPS > 0u
/* PIL test build: make the selected ticks longer by a busy loop after the step */
static volatile uint32_t control_slow_sink;        /* the loop's stores are not removed */

static void control_slow_down(uint32_t tick)
{
    uint32_t i;
    bool slow = true;
#if FW_SLOW_FROM > 0u
    slow = (tick >= FW_SLOW_FROM);
#endif
#if (FW_SLOW_FROM == 0u) && (FW_SLOW_RUN == 0u)
    (void)tick;                     /* every tick is slowed */
#endif
#if FW_SLOW_RUN > 0u
    /* runs of FW_SLOW_RUN slowed ticks, each followed by one tick at full speed */
    if (slow)
    {
        slow = ((tick - FW_SLOW_FROM) % (FW_SLOW_RUN + 1u)) < FW_SLOW_RUN;
    }
    else
    {
        /* before the first slowed tick */
    }
#endif
    if (slow)
    {
        for (i = 0u; i < FW_SLOW_LOOPS; i++)
        {
            control_slow_sink = i;
        }
    }
    else
    {
        /* this tick at full speed */
    }
}
#endif

#if FW_SUPERVISOR
/* one supervisor sample after the controller's; returns the torque for the dyno */
static fw_real_t control_supervise(const fw_ctrl_in_t *in, const fw_ctrl_out_t *out)
{
    hal_bench_t bench;
    hal_bench_read(&bench);
    control_sup_in.omega_ref = in->omega_ref;
    control_sup_in.ref_time = bench.ref_time;
    control_sup_in.omega_meas = in->omega_meas;
    control_sup_in.ctrl_torque = out->torque_cmd;
    control_sup_in.ctrl_status = (fw_real_t)out->status;
    control_sup_in.t_dyno = bench.t_dyno;
    control_sup_in.t_shaft = bench.t_shaft;
    control_sup_in.t_dm = bench.t_dm;
    control_sup_in.enable = in->enable;
    /* after a tick that overran, this one starts late and a period may be lost */
#if defined(FW_PRECISION_F32)
    control_sup_in.periods = (control_timing.consecutive > 0u) ? 2.0f : 1.0f;
#else
    control_sup_in.periods = (control_timing.consecutive > 0u) ? 2.0 : 1.0;
#endif
    control_sup_in.reset = bench.reset;
    fw_sup_step(&control_supervisor, &control_sup_in, &control_sup_out);
    return control_sup_out.torque_cmd;
}
#endif

void control_loop_init(void)
{
    fw_ctrl_init(&control_instance, &FW_CTRL_DEFAULT_PARAMS);
#if FW_SUPERVISOR
    fw_sup_init(&control_supervisor, &FW_SUP_DEFAULT_PARAMS);
#endif
    control_timing.ticks = 0u;
    control_timing.overruns = 0u;
    control_timing.consecutive = 0u;
    control_timing.consecutive_max = 0u;
    control_timing.fault_code = CONTROL_FAULT_NONE;
    control_timing.trip_tick = CONTROL_NO_TICK;
    control_timing.response_max = 0u;
}

void control_loop_reset(void)
{
    fw_ctrl_reset(&control_instance);
#if FW_SUPERVISOR
    fw_sup_reset(&control_supervisor);
#endif
}

void control_loop_fault_clear(void)
{
    control_timing.fault_code = CONTROL_FAULT_NONE;
    control_timing.consecutive = 0u;
    control_timing.trip_tick = CONTROL_NO_TICK;
    fw_ctrl_reset(&control_instance);
}

void control_loop_latch(uint32_t fault_code)
{
    if ((control_timing.fault_code == CONTROL_FAULT_NONE) && (fault_code != CONTROL_FAULT_NONE))
    {
        control_timing.fault_code = fault_code;
        control_timing.trip_tick = control_timing.ticks;
    }
    else
    {
        /* latched already, or nothing to latch */
    }
}

const control_loop_timing_t *control_loop_timing(void)
{
    return &control_timing;
}

#if FW_SUPERVISOR
const fw_sup_t *control_loop_supervisor(void)
{
    return &control_supervisor;
}

const fw_sup_in_t *control_loop_supervisor_in(void)
{
    return &control_sup_in;
}

const fw_sup_out_t *control_loop_supervisor_out(void)
{
    return &control_sup_out;
}
#endif

int32_t control_loop_start(void)
{
    int32_t status;
    const fw_real_t period_us = control_period_us();
    /* written as a positive test so that a NaN period is refused too */
    if ((period_us >= FW_REAL_HALF) && (period_us <= FW_REAL_PERIOD_MAX_US))
    {
        status = hal_control_timer_start((uint32_t)(period_us + FW_REAL_HALF));
    }
    else
    {
        status = HAL_ERR_RANGE;
    }
    return status;
}

void control_loop_stop(void)
{
    hal_control_timer_stop();
}

void control_loop_tick(void)
{
    fw_real_t values[FW_CTRL_N_IN];
    fw_ctrl_in_t in;
    fw_ctrl_out_t out;
#if FW_CTRL_SPEED_CONTROLLER
    fw_real_t torque;
#endif

    /* the inputs from the model link, in declaration order; a speed controller's
       measured speed from the sensor */
    hal_model_link_read(values);
    fw_ctrl_in_from_values(values, &in);
#if FW_CTRL_SPEED_CONTROLLER
    in.omega_meas = hal_speed_sensor_read();
#endif
    fw_ctrl_step(&control_instance, &in, &out);
#if FW_SUPERVISOR
    torque = control_supervise(&in, &out);
#elif FW_CTRL_SPEED_CONTROLLER
    torque = out.torque_cmd;
#endif
#if FW_SLOW_LOOPS > 0u
    control_slow_down(control_timing.ticks);
#endif
    control_timing_check();
#if FW_CTRL_SPEED_CONTROLLER
    if (control_timing.fault_code != CONTROL_FAULT_NONE)
    {
        /* safe state: zero torque, the dyno free-wheels */
#if defined(FW_PRECISION_F32)
        torque = 0.0f;
#else
        torque = 0.0;
#endif
    }
    else
    {
        /* the supervisor's (or without it the controller's) torque */
    }
    hal_dyno_torque_write(torque);
#endif
    hal_outputs_write(&out);
}

const fw_ctrl_t *control_loop_instance(void)
{
    return &control_instance;
}
