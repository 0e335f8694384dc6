/**
 * @file main_pil.c
 * @brief Processor-in-the-loop entry: plays a vector file through the real control
 *        loop (SysTick interrupt, HAL, generated step) and records every output and
 *        state element per step, via semihosting files in the emulator's working
 *        directory:
 *          vectors.dgv  in:  vector file (format: dynogen.verify.vectors)
 *          results.dgr  out: result file (same module)
 *        The exit status is one of PIL_EXIT_*.
 *
 * Per chunk of steps:
 *   1. the input records are read into the HAL's buffer;
 *   2. the stack is painted, the control timer started at the parameters' ts, and the
 *      core sleeps until the interrupt has run every step (the controller instance
 *      is the production one, initialised from the default parameters and reset at
 *      the start of each sequence);
 *   3. the same inputs go once more through a second instance from thread mode, on a
 *      freshly painted stack: the deepest stack use of the step itself;
 *   4. the records are written.
 * The trailer of the result file carries the measured figures, the control loop's
 * timing supervision among them (control_loop_timing()). A fault record kept from
 * before a reset is reported on the console at boot (fault_report.c).
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "control_loop.h"
#include "cpu.h"
#if FW_CTRL_SPEED_CONTROLLER
#include "dyno_record.h"
#endif
#include "fault_report.h"
#include "hal.h"
#include "pil.h"
#include "semihost.h"
#include "startup.h"

#define PIL_VECTOR_FILE "vectors.dgv"
#define PIL_RESULT_FILE "results.dgr"
#define PIL_FORMAT_VERSION (1u)
#define PIL_VEC_HEADER_BYTES (32u)
#define PIL_RES_HEADER_BYTES (40u)
#define PIL_N_METRICS (17u)
#define PIL_METRIC_NAME_BYTES (20u)

typedef struct
{
    uint32_t n_steps;
    uint32_t n_sequences;
    uint32_t data_offset;
} pil_vec_header_t;

typedef struct
{
    uint32_t isr_stack_peak;
    uint32_t step_stack_peak;
    uint32_t steps_run;
} pil_figures_t;

static uint32_t pil_sequence_len[PIL_MAX_SEQUENCES];
static uint8_t pil_trailer[12u + (PIL_N_METRICS * (PIL_METRIC_NAME_BYTES + 4u))];
static fw_ctrl_t pil_probe_instance;
static pil_figures_t pil_figures;
#if FW_CTRL_SPEED_CONTROLLER
static int32_t pil_dyno_file = SH_INVALID_HANDLE;
#endif

static bool magic_ok(const uint8_t *bytes, const char *magic);
static void put_magic(uint8_t *dst, const char *magic);
static uint32_t read_sequence_table(int32_t file, pil_vec_header_t *header);
static uint32_t read_vector_header(int32_t file, pil_vec_header_t *header);
static uint32_t write_result_header(int32_t file, uint32_t n_steps);
static uint32_t run_chunk(uint32_t n);
static void probe_chunk(uint32_t n);
static uint32_t run_sequences(int32_t vin, int32_t vout, const pil_vec_header_t *header);
static uint32_t put_metric(uint32_t pos, uint32_t *name_pos, uint32_t value);
static uint32_t write_trailer(int32_t file);
static uint32_t open_files(int32_t *vin, int32_t *vout, pil_vec_header_t *header);
#if FW_CTRL_SPEED_CONTROLLER
static uint32_t open_dyno_file(uint32_t n_steps);
#endif
static uint32_t pil_run(void);

static bool magic_ok(const uint8_t *bytes, const char *magic)
{
    uint32_t i;
    bool ok = true;
    for (i = 0u; i < 8u; i++)
    {
        if (bytes[i] != (uint8_t)magic[i])
        {
            ok = false;
        }
        else
        {
            /* byte matches */
        }
    }
    return ok;
}

static void put_magic(uint8_t *dst, const char *magic)
{
    uint32_t i;
    for (i = 0u; i < 8u; i++)
    {
        dst[i] = (uint8_t)magic[i];
    }
}

static uint32_t read_sequence_table(int32_t file, pil_vec_header_t *header)
{
    uint8_t word[4];
    uint32_t status = PIL_EXIT_OK;
    uint32_t total = 0u;
    uint32_t i;
    for (i = 0u; (i < header->n_sequences) && (status == PIL_EXIT_OK); i++)
    {
        if (sh_read(file, word, 4u) != 4u)
        {
            status = PIL_EXIT_VECTORS;
        }
        else
        {
            pil_sequence_len[i] = pil_get_u32(word);
            total += pil_sequence_len[i];
        }
    }
    if ((status == PIL_EXIT_OK)
        && ((total != header->n_steps) || (sh_seek(file, header->data_offset) != 0)))
    {
        sh_write0("dynogen-fw: vector file: sequence table or data offset invalid\n");
        status = PIL_EXIT_VECTORS;
    }
    else
    {
        /* table accepted, or the error is already set */
    }
    return status;
}

static uint32_t read_vector_header(int32_t file, pil_vec_header_t *header)
{
    uint8_t raw[PIL_VEC_HEADER_BYTES];
    uint32_t status;

    if (sh_read(file, raw, PIL_VEC_HEADER_BYTES) != PIL_VEC_HEADER_BYTES)
    {
        sh_write0("dynogen-fw: vector file: shorter than its header\n");
        status = PIL_EXIT_VECTORS;
    }
    else if (!magic_ok(raw, "DYNGVEC\0")
             || (pil_get_u32(&raw[8]) != PIL_FORMAT_VERSION)
             || (pil_get_u32(&raw[12]) != PIL_REAL_BYTES)
             || (pil_get_u32(&raw[16]) != PIL_N_INPUTS))
    {
        sh_write0("dynogen-fw: vector file: wrong magic, version, real size or signal count\n");
        status = PIL_EXIT_VECTORS;
    }
    else
    {
        header->n_steps = pil_get_u32(&raw[20]);
        header->n_sequences = pil_get_u32(&raw[24]);
        header->data_offset = pil_get_u32(&raw[28]);
        if (header->n_sequences > PIL_MAX_SEQUENCES)
        {
            sh_write0("dynogen-fw: vector file: too many sequences\n");
            status = PIL_EXIT_VECTORS;
        }
        else
        {
            status = read_sequence_table(file, header);
        }
    }
    return status;
}

static uint32_t write_result_header(int32_t file, uint32_t n_steps)
{
    static uint8_t header[PIL_RES_HEADER_BYTES + PIL_KINDS_BYTES];
    static uint8_t params[sizeof(fw_ctrl_params_t)];
    const uint32_t params_bytes = pil_n_params() * PIL_REAL_BYTES;
    uint32_t status = PIL_EXIT_OK;
    put_magic(header, "DYNGRES\0");
    pil_put_u32(&header[8], PIL_FORMAT_VERSION);
    pil_put_u32(&header[12], PIL_REAL_BYTES);
    pil_put_u32(&header[16], pil_n_outputs());
    pil_put_u32(&header[20], pil_n_state());
    pil_put_u32(&header[24], pil_n_params());
    pil_put_u32(&header[28], n_steps);
    pil_put_u32(&header[32], pil_record_bytes());
    pil_put_u32(&header[36], 0u);   /* no names block: the host knows the declarations */
    pil_put_output_kinds(&header[PIL_RES_HEADER_BYTES]);
    pil_pack_params(params, &control_loop_instance()->params);
    if ((sh_write(file, header, PIL_RES_HEADER_BYTES + PIL_KINDS_BYTES)
         != (PIL_RES_HEADER_BYTES + PIL_KINDS_BYTES))
        || (sh_write(file, params, params_bytes) != params_bytes))
    {
        status = PIL_EXIT_RESULTS;
    }
    else
    {
        /* header written */
    }
    return status;
}

/* ISR-driven run of n armed steps; measures the interrupt path's stack depth */
static uint32_t run_chunk(uint32_t n)
{
    const uint32_t sp = fw_cpu_msp();
    uint32_t status = PIL_EXIT_OK;
    pil_stack_paint();
    pil_hal_arm(n);
#if FW_CTRL_SPEED_CONTROLLER
    pil_dyno_arm();
#endif
    if (control_loop_start() != HAL_OK)
    {
        status = PIL_EXIT_TIMER;
    }
    else
    {
        /* sleep with interrupts masked around the test, so no tick is missed
         * between testing the flag and sleeping; WFI wakes on the pending tick */
        fw_cpu_irq_disable();
        while (!pil_hal_done())
        {
            fw_cpu_wfi();
            fw_cpu_irq_enable();
            fw_cpu_irq_disable();
        }
        fw_cpu_irq_enable();
        control_loop_stop();
        const uint32_t depth = pil_stack_depth(sp);
        if (depth > pil_figures.isr_stack_peak)
        {
            pil_figures.isr_stack_peak = depth;
        }
        else
        {
            /* not deeper */
        }
        pil_figures.steps_run += n;
    }
    return status;
}

/* thread-mode run of the same inputs on a second instance: stack depth of the step.
 * The depth is taken below the SP at which pil_hal_replay() calls the step; the frame
 * of pil_stack_depth() lies above it, inside the frame pil_hal_replay() had, so the
 * measurement does not count itself. */
static void probe_chunk(uint32_t n)
{
    uint32_t sp;
    pil_stack_paint();
    sp = pil_hal_replay(&pil_probe_instance, n);
    const uint32_t depth = pil_stack_depth(sp);
    if (depth > pil_figures.step_stack_peak)
    {
        pil_figures.step_stack_peak = depth;
    }
    else
    {
        /* not deeper */
    }
}

static uint32_t run_sequences(int32_t vin, int32_t vout, const pil_vec_header_t *header)
{
    uint32_t status = PIL_EXIT_OK;
    uint32_t s;
    for (s = 0u; (s < header->n_sequences) && (status == PIL_EXIT_OK); s++)
    {
        uint32_t remaining = pil_sequence_len[s];
        control_loop_reset();
        fw_ctrl_reset(&pil_probe_instance);
        while ((remaining > 0u) && (status == PIL_EXIT_OK))
        {
            const uint32_t n = (remaining < PIL_CHUNK_STEPS) ? remaining : PIL_CHUNK_STEPS;
            const uint32_t in_bytes = n * PIL_IN_RECORD_BYTES;
            const uint32_t out_bytes = n * pil_record_bytes();
            if (sh_read(vin, pil_hal_input_buffer(), in_bytes) != in_bytes)
            {
                sh_write0("dynogen-fw: vector file: truncated data\n");
                status = PIL_EXIT_VECTORS;
            }
            else
            {
                status = run_chunk(n);
            }
            if (status == PIL_EXIT_OK)
            {
                probe_chunk(n);
                if (sh_write(vout, pil_hal_record_buffer(), out_bytes) != out_bytes)
                {
                    status = PIL_EXIT_RESULTS;
                }
#if FW_CTRL_SPEED_CONTROLLER
                else if (sh_write(pil_dyno_file, pil_dyno_buffer(), n * pil_dyno_record_bytes())
                         != (n * pil_dyno_record_bytes()))
                {
                    status = PIL_EXIT_RESULTS;
                }
#endif
                else
                {
                    remaining -= n;
                }
            }
            else
            {
                /* error already set */
            }
        }
    }
    return status;
}

/* append the next metric name (from *name_pos), NUL-padded, and its value */
static uint32_t put_metric(uint32_t pos, uint32_t *name_pos, uint32_t value)
{
    /* metric names, in trailer order, NUL-separated */
    static const char pil_metric_names[] =
        "steps_run\0" "isr_stack_peak\0" "step_stack_peak\0" "instance_bytes\0"
        "state_bytes\0" "params_bytes\0" "stack_bytes\0" "sysclk_hz\0" "real_bytes\0"
        "chunk_steps\0" "ticks\0" "overruns\0" "overrun_run_max\0" "overrun_trip_count\0"
        "fault_code\0" "trip_tick\0" "response_max_counts";
    uint32_t i = 0u;
    uint32_t q = *name_pos;
    while ((q < (uint32_t)sizeof(pil_metric_names)) && (pil_metric_names[q] != '\0'))
    {
        if (i < (PIL_METRIC_NAME_BYTES - 1u))
        {
            pil_trailer[pos + i] = (uint8_t)pil_metric_names[q];
            i++;
        }
        else
        {
            /* name longer than the field: cut */
        }
        q++;
    }
    while (i < PIL_METRIC_NAME_BYTES)
    {
        pil_trailer[pos + i] = 0u;
        i++;
    }
    *name_pos = q + 1u;
    pil_put_u32(&pil_trailer[pos + PIL_METRIC_NAME_BYTES], value);
    return pos + PIL_METRIC_NAME_BYTES + 4u;
}

static uint32_t write_trailer(int32_t file)
{
    uint32_t p = 12u;
    uint32_t status = PIL_EXIT_OK;
    put_magic(pil_trailer, "DYNGEND\0");
    pil_put_u32(&pil_trailer[8], PIL_N_METRICS);
    uint32_t q = 0u;
    p = put_metric(p, &q, pil_figures.steps_run);
    p = put_metric(p, &q, pil_figures.isr_stack_peak);
    p = put_metric(p, &q, pil_figures.step_stack_peak);
    p = put_metric(p, &q, (uint32_t)sizeof(fw_ctrl_t));
    p = put_metric(p, &q, (uint32_t)sizeof(fw_ctrl_state_t));
    p = put_metric(p, &q, (uint32_t)sizeof(fw_ctrl_params_t));
    p = put_metric(p, &q, fw_init_table.stack_words * 4u);
    p = put_metric(p, &q, HAL_SYSCLK_HZ);
    p = put_metric(p, &q, PIL_REAL_BYTES);
    p = put_metric(p, &q, PIL_CHUNK_STEPS);
    p = put_metric(p, &q, control_loop_timing()->ticks);
    p = put_metric(p, &q, control_loop_timing()->overruns);
    p = put_metric(p, &q, control_loop_timing()->consecutive_max);
    p = put_metric(p, &q, CONTROL_OVERRUN_TRIP);
    p = put_metric(p, &q, control_loop_timing()->fault_code);
    p = put_metric(p, &q, control_loop_timing()->trip_tick);
    p = put_metric(p, &q, control_loop_timing()->response_max);
    if (sh_write(file, pil_trailer, p) != p)
    {
        status = PIL_EXIT_RESULTS;
    }
    else
    {
        /* trailer written */
    }
    return status;
}

static uint32_t open_files(int32_t *vin, int32_t *vout, pil_vec_header_t *header)
{
    uint32_t status;
    *vin = sh_open(PIL_VECTOR_FILE, SH_MODE_READ_BINARY);
    *vout = SH_INVALID_HANDLE;
    if (*vin == SH_INVALID_HANDLE)
    {
        sh_write0("dynogen-fw: cannot open " PIL_VECTOR_FILE "\n");
        status = PIL_EXIT_VECTORS;
    }
    else
    {
        status = read_vector_header(*vin, header);
    }
    if (status == PIL_EXIT_OK)
    {
        *vout = sh_open(PIL_RESULT_FILE, SH_MODE_WRITE_BINARY);
        if (*vout == SH_INVALID_HANDLE)
        {
            sh_write0("dynogen-fw: cannot create " PIL_RESULT_FILE "\n");
            status = PIL_EXIT_RESULTS;
        }
        else
        {
            status = write_result_header(*vout, header->n_steps);
        }
    }
    else
    {
        /* error already set */
    }
    return status;
}

#if FW_CTRL_SPEED_CONTROLLER
/* the file of the dyno commands (dyno_record.h) */
static uint32_t open_dyno_file(uint32_t n_steps)
{
    static uint8_t dyno_header[PIL_DYNO_HEADER_BYTES];
    uint32_t status = PIL_EXIT_OK;
    pil_dyno_file = sh_open("dyno.dgd", SH_MODE_WRITE_BINARY);
    pil_dyno_header(dyno_header, n_steps);
    if ((pil_dyno_file == SH_INVALID_HANDLE)
        || (sh_write(pil_dyno_file, dyno_header, PIL_DYNO_HEADER_BYTES) != PIL_DYNO_HEADER_BYTES))
    {
        sh_write0("dynogen-fw: cannot write dyno.dgd\n");
        status = PIL_EXIT_RESULTS;
    }
    else
    {
        /* header written */
    }
    return status;
}
#endif

static uint32_t pil_run(void)
{
    pil_vec_header_t header = { 0u, 0u, 0u };
    int32_t vin;
    int32_t vout;
    uint32_t status = open_files(&vin, &vout, &header);
#if FW_CTRL_SPEED_CONTROLLER
    if (status == PIL_EXIT_OK)
    {
        status = open_dyno_file(header.n_steps);
    }
    else
    {
        /* error already set */
    }
#endif
    if (status == PIL_EXIT_OK)
    {
        status = run_sequences(vin, vout, &header);
    }
    else
    {
        /* error already set */
    }
    if (status == PIL_EXIT_OK)
    {
        status = write_trailer(vout);
    }
    else
    {
        /* error already set */
    }
#if FW_CTRL_SPEED_CONTROLLER
    if (pil_dyno_file != SH_INVALID_HANDLE)
    {
        (void)sh_close(pil_dyno_file);
    }
    else
    {
        /* nothing to close */
    }
#endif
    if (vout != SH_INVALID_HANDLE)
    {
        (void)sh_close(vout);
    }
    else
    {
        /* nothing to close */
    }
    if (vin != SH_INVALID_HANDLE)
    {
        (void)sh_close(vin);
    }
    else
    {
        /* nothing to close */
    }
    return status;
}

#if (FW_FAULT_TEST == 3) || (FW_FAULT_TEST == 4)
/* an address no device decodes (the build's FAULT_ADDRESS, placed by the link) */
extern volatile uint32_t fw_test_unmapped;
static volatile uint32_t pil_fault_sink;

static void pil_fault_bus_read(void);

static void pil_fault_bus_read(void)
{
    pil_fault_sink = fw_test_unmapped;
}
#endif

int main(void)
{
#if FW_FAULT_TEST == 3
    /* deliberate bus fault with the production fault reaction: the first boot faults,
       the record survives the system reset, the second boot reports it and exits */
    if (pil_fault_record_report())
    {
        sh_exit(PIL_EXIT_FAULT);
    }
    else
    {
        pil_fault_bus_read();
    }
#else
    /* a fault before the last reset: reported, and the loop starts in its safe state as
       in production (main_prod.c) */
    const bool after_fault = pil_fault_record_report();
#if FW_FAULT_TEST == 4
    /* deliberate bus fault on the first boot; the second plays the vectors after it */
    if (!after_fault)
    {
        pil_fault_bus_read();
    }
    else
    {
        /* booted after the fault: the run below, in the safe state */
    }
#endif
#endif
    hal_init();
    control_loop_init();
#if FW_FAULT_TEST != 3
    if (after_fault)
    {
        control_loop_latch(CONTROL_FAULT_RESET);
    }
    else
    {
        /* a power-on */
    }
#endif
    fw_ctrl_init(&pil_probe_instance, &FW_CTRL_DEFAULT_PARAMS);
#if FW_FAULT_TEST == 1
    /* deliberate-fault build: an undefined instruction must end in fw_fault() */
    fw_cpu_undefined();
#elif FW_FAULT_TEST == 2
    /* deliberate-hang build: the host's timeout must end the run */
    for (;;)
    {
        fw_cpu_wfi();
    }
#else
    /* normal PIL build */
#endif
    sh_exit(pil_run());
    return 0;
}
