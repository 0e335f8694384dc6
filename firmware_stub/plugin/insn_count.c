/*
 * QEMU TCG plugin: exact number of guest instructions executed per call of one
 * function (the controller step) made from one caller (the control-loop tick).
 *
 * Arguments (-plugin libdynogen_insn.so,entry=0x..,caller_lo=0x..,caller_hi=0x..,out=FILE):
 *   entry      address of the first instruction of the measured function
 *   caller_lo  [caller_lo, caller_hi): address range of the calling function
 *   caller_hi
 *   out        output file: one little-endian uint32 per completed call
 *
 * Every executed instruction is seen (an exec callback per instruction). A call
 * is measured when the entry instruction executes right after an instruction of
 * the caller (the branch-and-link); it ends at the first instruction executed in
 * the caller again (the return address). The count includes the entry and the
 * return instruction and everything called in between (helpers, libgcc), and
 * excludes the caller's own instructions. Calls from anywhere else are ignored.
 * Instructions whose condition fails (IT blocks) count as executed, as on the core.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qemu_plugin_api.h"

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

static uint64_t entry_pc;
static uint64_t caller_lo;
static uint64_t caller_hi;
static FILE *out_file;
static int armed;          /* previous instruction was in the caller */
static int active;         /* inside a measured call */
static uint64_t count;     /* instructions of the current call */
static uint64_t n_calls;
static uint64_t n_overflow;

static int in_caller(uint64_t pc)
{
    return (pc >= caller_lo) && (pc < caller_hi);
}

static void put_u32(uint64_t value)
{
    unsigned char b[4];
    uint32_t v;
    if (value > UINT32_MAX) {
        n_overflow++;
        v = UINT32_MAX;
    } else {
        v = (uint32_t)value;
    }
    b[0] = (unsigned char)(v & 0xFFu);
    b[1] = (unsigned char)((v >> 8) & 0xFFu);
    b[2] = (unsigned char)((v >> 16) & 0xFFu);
    b[3] = (unsigned char)((v >> 24) & 0xFFu);
    (void)fwrite(b, 1, sizeof b, out_file);
}

static void on_insn(unsigned int vcpu_index, void *userdata)
{
    const uint64_t pc = (uint64_t)(uintptr_t)userdata;
    (void)vcpu_index;
    if (active) {
        if (in_caller(pc)) {
            put_u32(count);
            n_calls++;
            active = 0;
            armed = 1;
        } else {
            count++;
        }
    } else if (armed && pc == entry_pc) {
        active = 1;
        count = 1;
    } else {
        armed = in_caller(pc);
    }
}

static void on_tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    size_t i;
    const size_t n = qemu_plugin_tb_n_insns(tb);
    (void)id;
    for (i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        const uint64_t pc = qemu_plugin_insn_vaddr(insn);
        qemu_plugin_register_vcpu_insn_exec_cb(insn, on_insn, QEMU_PLUGIN_CB_NO_REGS,
                                               (void *)(uintptr_t)pc);
    }
}

static void on_exit(qemu_plugin_id_t id, void *userdata)
{
    char line[160];
    (void)id;
    (void)userdata;
    if (out_file != NULL) {
        (void)fclose(out_file);
        out_file = NULL;
    }
    (void)snprintf(line, sizeof line,
                   "dynogen-insn: %" PRIu64 " calls measured%s\n", n_calls,
                   n_overflow ? " (some counts saturated)" : "");
    qemu_plugin_outs(line);
}

static int parse_u64(const char *text, uint64_t *value)
{
    char *end = NULL;
    unsigned long long v = strtoull(text, &end, 0);
    if (end == text || *end != '\0') {
        return -1;
    }
    *value = (uint64_t)v;
    return 0;
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    int i;
    const char *out_path = NULL;
    int have_entry = 0, have_lo = 0, have_hi = 0;
    (void)info;
    for (i = 0; i < argc; i++) {
        const char *arg = argv[i];
        const char *eq = strchr(arg, '=');
        int bad = 0;
        if (eq == NULL) {
            bad = 1;
        } else if (strncmp(arg, "entry=", 6) == 0) {
            bad = parse_u64(eq + 1, &entry_pc) != 0;
            have_entry = 1;
        } else if (strncmp(arg, "caller_lo=", 10) == 0) {
            bad = parse_u64(eq + 1, &caller_lo) != 0;
            have_lo = 1;
        } else if (strncmp(arg, "caller_hi=", 10) == 0) {
            bad = parse_u64(eq + 1, &caller_hi) != 0;
            have_hi = 1;
        } else if (strncmp(arg, "out=", 4) == 0) {
            out_path = eq + 1;
        } else {
            bad = 1;
        }
        if (bad) {
            fprintf(stderr, "dynogen-insn: bad argument '%s'\n", arg);
            return -1;
        }
    }
    if (!have_entry || !have_lo || !have_hi || out_path == NULL || caller_hi <= caller_lo) {
        fprintf(stderr, "dynogen-insn: need entry=, caller_lo=, caller_hi= (> lo) and out=\n");
        return -1;
    }
    out_file = fopen(out_path, "wb");
    if (out_file == NULL) {
        fprintf(stderr, "dynogen-insn: cannot create %s\n", out_path);
        return -1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb_trans);
    qemu_plugin_register_atexit_cb(id, on_exit, NULL);
    return 0;
}
