# Firmware stub of the dyno speed controller, for the QEMU MPS2 boards.
#
#   make                          production images of every target/precision (MODEL)
#   make image TARGET=cortex-m7 PRECISION=f32 VARIANT=pil MODEL=dynogen_pi
#   make model-header MODEL=dynogen_smc PRECISION=f64   only write fw_model.h
#   make image VARIANT=xcp        M4F image with the XCP slave on UART0, and its A2L
#   make plugin                   the QEMU instruction-count plugin (host gcc)
#   make clean
#
# MODEL     C prefix of the generated model the image runs (default dynogen_ctrl, the
#           SNPI-RBF; `dynogen models` lists each model's prefix)
# ROLE      speed-controller (default): inputs with omega_meas (from the speed sensor),
#           outputs with torque_cmd and status, parameter ts | model: any other model,
#           every input from the model link (PIL variant only)
# STATUS    1 (default): the outputs include the uint32 status | 0: no uint32 output
# PERIOD_US control period in microseconds; 0 (default): the parameters' ts
# SUPERVISOR 1 (default for a speed controller, production and pil): the control loop
#           steps the safety supervisor (dynogen_sup_<prec>.c in GEN_DIR) after the
#           controller, and its torque goes to the dyno | 0 (default for xcp, whose A2L
#           describes one model; ROLE=model: 0): the controller's torque does
# TARGET    cortex-m4f (QEMU mps2-an386, default precision f32)
#           cortex-m7  (QEMU mps2-an500, default precision f64)
# PRECISION f32 | f64  (f64 on cortex-m4f runs on software double precision)
# VARIANT   production (no semihosting, no stdio) | pil (semihosting vector player)
#           | xcp (the control loop fed from the model's vector set in flash, an XCP on
#           SxI slave on UART0 for calibration and DAQ, the A2L written next to the ELF)
# XCP_ROWS  xcp: rows of the vector set in the image, played in a loop (default 8192)
# PYTHON    xcp: the Python with dynogen installed (default: the repository's .venv)
# FAULT_TEST 0 | 1 (PIL: undefined instruction at start) | 2 (PIL: hangs)
#           | 3 (PIL: a load from an unmapped address, FAULT_ADDRESS, with the production
#           fault reaction: the fault record, a system reset, the record reported at the
#           next boot) | 4 (PIL: the same fault on the first boot; the second plays the
#           vectors, the loop latched in its safe state after the fault)
# OVERRUN_TRIP consecutive overrun control periods that latch the safe state; default:
#           the configuration's controller.overrun_trip_count (read with PYTHON)
# SLOW_LOOPS PIL: busy-loop iterations after the step (0, default: none), on the ticks
#           from SLOW_FROM on (default 0), in runs of SLOW_RUN ticks each followed by one
#           at full speed (0, default: every tick); the overrun test builds
# C_SRC     hand-written controller support C (dynogen_types.h, dynogen_math.c)
# GEN_DIR   generated model C (<MODEL>_<prec>.{h,c}, <MODEL>_params_<prec>.c)
# BUILD     output root; one folder per model and configuration below it
#
# The firmware names the model only through fw_model.h, written into the build folder
# from src/fw_model.h.in with MODEL and PRECISION filled in.

SHELL := /bin/bash
FW_DIR := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))

MODEL ?= dynogen_ctrl
ROLE ?= speed-controller
STATUS ?= 1
PERIOD_US ?= 0
TARGET ?= cortex-m4f
VARIANT ?= production
FAULT_TEST ?= 0
C_SRC ?= $(abspath $(FW_DIR)/../c_src)
GEN_DIR ?= $(C_SRC)/generated
BUILD ?= $(FW_DIR)/build
STACK_SIZE ?= 0x2000

CROSS ?= arm-none-eabi-
CC := $(CROSS)gcc
SIZE := $(CROSS)size
HOST_CC ?= gcc

ifeq ($(TARGET),cortex-m4f)
  CPU_FLAGS := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
  DEFAULT_PRECISION := f32
  QEMU_MACHINE := mps2-an386
else ifeq ($(TARGET),cortex-m7)
  CPU_FLAGS := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard
  DEFAULT_PRECISION := f64
  QEMU_MACHINE := mps2-an500
else
  $(error TARGET must be cortex-m4f or cortex-m7, not '$(TARGET)')
endif
PRECISION ?= $(DEFAULT_PRECISION)
ifeq ($(filter $(PRECISION),f32 f64),)
  $(error PRECISION must be f32 or f64, not '$(PRECISION)')
endif
ifneq ($(shell echo '$(MODEL)' | grep -Ex '[a-z_][a-z0-9_]*'),$(MODEL))
  $(error MODEL must be a generated model's lower-case C prefix (e.g. dynogen_pi), not '$(MODEL)')
endif
ifeq ($(filter $(ROLE),speed-controller model),)
  $(error ROLE must be speed-controller or model, not '$(ROLE)')
endif
ifeq ($(filter $(STATUS),0 1),)
  $(error STATUS must be 0 or 1, not '$(STATUS)')
endif
ifneq ($(shell echo '$(PERIOD_US)' | grep -Ex '[0-9]{1,6}'),$(PERIOD_US))
  $(error PERIOD_US must be a number of microseconds (0: the parameters' ts), not '$(PERIOD_US)')
endif
ifeq ($(ROLE),speed-controller)
  FW_SPEED := 1
  # the XCP image's A2L describes one model: the controller alone by default there
  ifeq ($(VARIANT),xcp)
    SUPERVISOR ?= 0
  else
    SUPERVISOR ?= 1
  endif
  ifneq ($(STATUS)$(PERIOD_US),10)
    $(error ROLE=speed-controller has the status output and the period ts: STATUS=1 PERIOD_US=0)
  endif
else
  FW_SPEED := 0
  SUPERVISOR ?= 0
  ifneq ($(SUPERVISOR),0)
    $(error the supervisor runs with a speed controller: ROLE=model builds SUPERVISOR=0)
  endif
  ifeq ($(VARIANT),production)
    $(error the production firmware runs a speed controller: ROLE=model builds VARIANT=pil only)
  endif
endif
ifeq ($(filter $(SUPERVISOR),0 1),)
  $(error SUPERVISOR must be 0 or 1, not '$(SUPERVISOR)')
endif
ifeq ($(SUPERVISOR)$(FW_SPEED),01)
  ifneq ($(VARIANT),xcp)
    SUP_SUFFIX := -nosup
  endif
endif
ifeq ($(SUPERVISOR)$(VARIANT),1xcp)
  SUP_SUFFIX := -sup
endif
ifeq ($(filter $(VARIANT),production pil xcp),)
  $(error VARIANT must be production, pil or xcp, not '$(VARIANT)')
endif
ifeq ($(VARIANT)$(ROLE),xcpmodel)
  $(error the XCP build runs a speed controller: ROLE=model builds VARIANT=pil only)
endif
ifneq ($(FAULT_TEST),0)
  ifneq ($(VARIANT),pil)
    $(error FAULT_TEST needs VARIANT=pil)
  endif
  FAULT_SUFFIX := -fault$(FAULT_TEST)
endif

PYTHON ?= $(firstword $(wildcard $(FW_DIR)/../.venv/bin/python) python3)
# N of the overrun trip: from the validated configuration unless given
ifeq ($(origin OVERRUN_TRIP),undefined)
  OVERRUN_TRIP := $(shell $(PYTHON) -c 'from dynogen.config import load_config; print(load_config().controller.overrun_trip_count)' 2>/dev/null)
endif
ifneq ($(shell echo '$(OVERRUN_TRIP)' | grep -Ex '[1-9][0-9]{0,3}'),$(OVERRUN_TRIP))
  $(error OVERRUN_TRIP must be a count 1..9999 (default: controller.overrun_trip_count of the configuration, read with $(PYTHON)), not '$(OVERRUN_TRIP)')
endif
SLOW_LOOPS ?= 0
SLOW_FROM ?= 0
SLOW_RUN ?= 0
FAULT_ADDRESS ?= 0x90000000
ifneq ($(shell echo '$(SLOW_LOOPS) $(SLOW_FROM) $(SLOW_RUN)' | grep -Ex '[0-9]{1,9} [0-9]{1,9} [0-9]{1,9}'),$(SLOW_LOOPS) $(SLOW_FROM) $(SLOW_RUN))
  $(error SLOW_LOOPS, SLOW_FROM and SLOW_RUN must be counts, not '$(SLOW_LOOPS)' '$(SLOW_FROM)' '$(SLOW_RUN)')
endif
ifneq ($(SLOW_LOOPS),0)
  ifneq ($(VARIANT),pil)
    $(error SLOW_LOOPS needs VARIANT=pil)
  endif
  SLOW_SUFFIX := -slow$(SLOW_LOOPS)-$(SLOW_FROM)-$(SLOW_RUN)
endif

NAME := $(MODEL)-fw-$(TARGET)-$(PRECISION)-$(VARIANT)$(FAULT_SUFFIX)$(SLOW_SUFFIX)$(SUP_SUFFIX)
OUT := $(BUILD)/$(MODEL)/$(TARGET)-$(PRECISION)-$(VARIANT)$(FAULT_SUFFIX)$(SLOW_SUFFIX)$(SUP_SUFFIX)
ELF := $(OUT)/$(NAME).elf
PREC_UPPER := $(shell echo $(PRECISION) | tr a-z A-Z)
MODEL_UPPER := $(shell echo $(MODEL) | tr a-z A-Z)
MODEL_HEADER := $(OUT)/include/fw_model.h

# C99 without contraction or fast-math: the target must compute the host's bits.
CSTD := -std=c99 -ffp-contract=off -fno-fast-math
WARN := -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow -Wcast-qual \
        -Wstrict-prototypes -Wmissing-prototypes -Wundef -Werror
OPT := -O2 -g
# The generated controller is one long straight-line function whose cost is register
# pressure. Measured with `dynogen pil` (instructions per step max, step stack; M4F f32,
# M7 f64, M7 f32):
#   -O3 / -O2                                   1006 1082 1041 / 232 568 240 B
#   -O2 -fno-schedule-insns -fno-tree-pre       913  994  950  /  96 256  96 B
#   ... -flive-range-shrinkage (below)          904  989  940  /  96 248  96 B
# The pre-register-allocation scheduler lengthens live ranges; PRE turns each Gaussian's
# argument clamp into a branch around a constant-folded copy of exp(), which splits the
# step into blocks, and across blocks the compiler spills state values it could
# otherwise load again. None of these options changes a floating-point result.
CTRL_OPT := -O2 -g -fno-schedule-insns -fno-tree-pre -flive-range-shrinkage
DEFS := -DFW_PRECISION_$(PREC_UPPER)
ifeq ($(VARIANT),pil)
  DEFS += -DFW_PIL -DFW_FAULT_TEST=$(FAULT_TEST)
  ifneq ($(SLOW_LOOPS),0)
    DEFS += -DFW_SLOW_LOOPS=$(SLOW_LOOPS)u -DFW_SLOW_FROM=$(SLOW_FROM)u -DFW_SLOW_RUN=$(SLOW_RUN)u
  endif
endif
INCS := -I$(OUT)/include -I$(FW_DIR)/src -I$(FW_DIR)/pil -I$(C_SRC) -I$(GEN_DIR)
COMMON_CFLAGS := $(CPU_FLAGS) $(CSTD) $(WARN) -ffunction-sections -fdata-sections \
          -fno-common -fstack-usage -MMD -MP $(DEFS) $(INCS)
CFLAGS := $(COMMON_CFLAGS) $(OPT)
# sqrt (the generated plant models) is the correctly rounded instruction of the FPU;
# without errno it is emitted inline, with no library call behind a NaN check (software
# double on the M4F calls newlib's sqrt, which is correctly rounded too).
CTRL_CFLAGS := $(COMMON_CFLAGS) $(CTRL_OPT) -fno-math-errno
# The reset handler's loops must stay loops (no memcpy/memset before .data/.bss exist).
STARTUP_CFLAGS := -fno-tree-loop-distribute-patterns
# newlib's libc is linked for memcpy/memset only, its libm for sqrt in software double
# precision; there are no system calls, so any use of stdio or another OS service fails
# to link.
LDFLAGS := $(CPU_FLAGS) -nostartfiles --specs=nano.specs -T $(FW_DIR)/mps2.ld \
           -Wl,--defsym=FW_STACK_SIZE=$(STACK_SIZE) -Wl,--gc-sections -Wl,--fatal-warnings \
           -Wl,--no-warn-rwx-segments -Wl,-Map=$(OUT)/$(NAME).map -Wl,--cref
LDLIBS := -lm -lc -lgcc

COMMON_SRC := $(FW_DIR)/src/startup.c $(FW_DIR)/src/cpu.c $(FW_DIR)/src/control_loop.c \
              $(FW_DIR)/src/hal_systick.c $(FW_DIR)/src/fault_record.c
PROD_SRC := $(FW_DIR)/src/main_prod.c $(FW_DIR)/src/hal_stub.c $(FW_DIR)/src/fault_prod.c
PIL_SRC := $(FW_DIR)/pil/main_pil.c $(FW_DIR)/pil/hal_pil.c $(FW_DIR)/pil/fault_pil.c \
           $(FW_DIR)/pil/semihost.c $(FW_DIR)/pil/pil_io.c $(FW_DIR)/pil/stack_probe.c \
           $(FW_DIR)/pil/fault_report.c
ifeq ($(FW_SPEED),1)
  PIL_SRC += $(FW_DIR)/pil/dyno_record.c
endif
# FAULT_TEST=3 takes the production fault reaction (record, zero torque, system reset)
# and reads from an unmapped address, an object placed by the link like regs.h's
ifneq ($(filter $(FAULT_TEST),3 4),)
  PIL_SRC := $(subst $(FW_DIR)/pil/fault_pil.c,$(FW_DIR)/src/fault_prod.c,$(PIL_SRC))
  LDFLAGS_FAULT := -Wl,--defsym=fw_test_unmapped=$(FAULT_ADDRESS)
endif
CTRL_SRC := $(GEN_DIR)/$(MODEL)_$(PRECISION).c $(GEN_DIR)/$(MODEL)_params_$(PRECISION).c \
            $(C_SRC)/dynogen_math.c
# the safety supervisor, compiled like the controller; a healthy bench for the builds
# without one (PIL, XCP)
SUP_MODEL := dynogen_sup
ifeq ($(SUPERVISOR),1)
  SUP_SRC := $(GEN_DIR)/$(SUP_MODEL)_$(PRECISION).c $(GEN_DIR)/$(SUP_MODEL)_params_$(PRECISION).c
  SUP_OBJ := $(OUT)/ctrl/$(SUP_MODEL)_$(PRECISION).o $(OUT)/ctrl/$(SUP_MODEL)_params_$(PRECISION).o
  ifneq ($(VARIANT),production)
    COMMON_SRC += $(FW_DIR)/src/bench_echo.c
  endif
endif

# The XCP build: its own entry and HAL side, the slave, the UART driver, the production
# fault reaction, and the vector table generated into the build folder. UART0 and the
# RAM (the slave's memory access) are objects placed by the link, like regs.h's.
XCP_SRC := $(FW_DIR)/src/xcp_main.c $(FW_DIR)/src/xcp_hal.c $(FW_DIR)/src/xcp.c \
           $(FW_DIR)/src/uart_cmsdk.c $(FW_DIR)/src/fault_prod.c
XCP_ROWS ?= 8192
XCP_VECTORS_C := $(OUT)/gen/xcp_vectors.c
XCP_A2L := $(OUT)/$(NAME).a2l
XCP_LDFLAGS := -Wl,--defsym=fw_reg_uart0=0x40004000 -Wl,--defsym=xcp_mem_ram=0x20000000

ifeq ($(VARIANT),pil)
  FW_SRC := $(COMMON_SRC) $(PIL_SRC)
  LDFLAGS += $(LDFLAGS_FAULT)
else ifeq ($(VARIANT),xcp)
  FW_SRC := $(COMMON_SRC) $(XCP_SRC)
  LDFLAGS += $(XCP_LDFLAGS)
else
  FW_SRC := $(COMMON_SRC) $(PROD_SRC)
endif

FW_OBJ := $(patsubst $(FW_DIR)/%.c,$(OUT)/fw/%.o,$(FW_SRC))
ifeq ($(VARIANT),xcp)
  FW_OBJ += $(OUT)/fw/gen/xcp_vectors.o
endif
CTRL_OBJ := $(OUT)/ctrl/$(MODEL)_$(PRECISION).o $(OUT)/ctrl/$(MODEL)_params_$(PRECISION).o \
            $(OUT)/ctrl/dynogen_math.o
OBJ := $(FW_OBJ) $(CTRL_OBJ) $(SUP_OBJ)

# Rebuild everything when the configuration (flags, source folders) changes.
CONFIG_TEXT := $(MODEL) $(ROLE) $(STATUS) $(PERIOD_US) $(OVERRUN_TRIP) $(SUPERVISOR) $(CC) $(CFLAGS) $(CTRL_CFLAGS) $(STARTUP_CFLAGS) $(LDFLAGS) $(LDLIBS) $(C_SRC) $(GEN_DIR)
ifeq ($(VARIANT),xcp)
  CONFIG_TEXT += $(XCP_ROWS) $(PYTHON)
endif
CONFIG_STAMP := $(OUT)/build.cfg

PLUGIN_SRC := $(FW_DIR)/plugin/insn_count.c
PLUGIN := $(BUILD)/plugin/libdynogen_insn.so

.PHONY: all image model-header check-sources plugin sizes clean FORCE

all:
	$(MAKE) -f $(FW_DIR)/Makefile image TARGET=cortex-m4f PRECISION=f32 VARIANT=production MODEL=$(MODEL)
	$(MAKE) -f $(FW_DIR)/Makefile image TARGET=cortex-m7 PRECISION=f64 VARIANT=production MODEL=$(MODEL)
	$(MAKE) -f $(FW_DIR)/Makefile image TARGET=cortex-m7 PRECISION=f32 VARIANT=production MODEL=$(MODEL)

image: check-sources $(ELF) $(if $(filter xcp,$(VARIANT)),$(XCP_A2L))
	@echo "$(ELF) ($(QEMU_MACHINE))"

model-header: $(MODEL_HEADER)
	@echo "$(MODEL_HEADER)"

check-sources:
	@for f in $(CTRL_SRC) $(SUP_SRC) $(C_SRC)/dynogen_types.h $(GEN_DIR)/$(MODEL)_$(PRECISION).h; do \
	  [ -f "$$f" ] || { echo "missing $$f: generate the controller C first (dynogen codegen --model NAME --out $(GEN_DIR))" >&2; exit 1; }; \
	done

$(CONFIG_STAMP): FORCE
	@mkdir -p $(OUT)
	@echo '$(CONFIG_TEXT)' | cmp -s - $@ || echo '$(CONFIG_TEXT)' > $@

# fw_* names -> the generated API of $(MODEL) in $(PRECISION)
$(MODEL_HEADER): $(FW_DIR)/src/fw_model.h.in $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	sed -e 's/@MODEL@/$(MODEL)/g' -e 's/@MACRO@/$(MODEL_UPPER)/g' -e 's/@PREC@/$(PRECISION)/g' \
	    -e 's/@PRECU@/$(PREC_UPPER)/g' -e 's/@SPEED@/$(FW_SPEED)/g' -e 's/@STATUS@/$(STATUS)/g' \
	    -e 's/@PERIOD_US@/$(PERIOD_US)/g' -e 's/@OVERRUN_TRIP@/$(OVERRUN_TRIP)/g' \
	    -e 's/@SUPERVISOR@/$(SUPERVISOR)/g' $< > $@.tmp \
	  && mv $@.tmp $@

$(OUT)/fw/src/startup.o: $(FW_DIR)/src/startup.c $(CONFIG_STAMP) $(MODEL_HEADER)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(STARTUP_CFLAGS) -c $< -o $@

$(OUT)/fw/%.o: $(FW_DIR)/%.c $(CONFIG_STAMP) $(MODEL_HEADER)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(OUT)/ctrl/%.o: $(GEN_DIR)/%.c $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CTRL_CFLAGS) -c $< -o $@

$(OUT)/ctrl/dynogen_math.o: $(C_SRC)/dynogen_math.c $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CTRL_CFLAGS) -c $< -o $@

# xcp: the model's vector set as C data, and the A2L of the image (dynogen a2l)
A2L_PY := $(wildcard $(FW_DIR)/../python/dynogen/a2l/*.py $(FW_DIR)/../python/dynogen/a2l/templates/*.j2)
$(XCP_VECTORS_C): $(CONFIG_STAMP) $(A2L_PY)
	@mkdir -p $(dir $@)
	$(PYTHON) -m dynogen.a2l.vector_table --prefix $(MODEL) --precision $(PRECISION) \
	  --rows $(XCP_ROWS) --out $@

$(OUT)/fw/gen/xcp_vectors.o: $(XCP_VECTORS_C) $(CONFIG_STAMP) $(MODEL_HEADER)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(XCP_A2L): $(ELF) $(A2L_PY)
	$(PYTHON) -m dynogen a2l --elf $< --out $@

$(ELF): $(OBJ) $(FW_DIR)/mps2.ld $(CONFIG_STAMP)
	$(CC) $(LDFLAGS) $(OBJ) $(LDLIBS) -o $@
	$(SIZE) -A $(CTRL_OBJ) > $(OUT)/controller-size.txt
	$(SIZE) $@

sizes: $(ELF)
	@cat $(OUT)/controller-size.txt

# QEMU TCG plugin counting the instructions of each controller step (host shared object).
plugin: $(PLUGIN)

$(PLUGIN): $(PLUGIN_SRC) $(FW_DIR)/plugin/qemu_plugin_api.h
	@mkdir -p $(dir $@)
	$(HOST_CC) -std=c99 -O2 -Wall -Wextra -Werror -fPIC -shared -fvisibility=hidden \
	  -I$(FW_DIR)/plugin $< -o $@

clean:
	rm -rf $(BUILD)

FORCE:

# The dependency files of the last build, unless the configuration changed since (then
# everything is rebuilt anyway, and a source folder named in them may be gone).
ifeq ($(shell cat $(CONFIG_STAMP) 2>/dev/null),$(CONFIG_TEXT))
-include $(OBJ:.o=.d)
endif
