# Flight builds of the lander_rt core, without Python.
#
#   make -C csrc host                  static library for this machine
#   make -C csrc cross                 static library for a Cortex-M7 with DP FPU
#   make -C csrc test GAINS_DIR=DIR    C test driver under ASan+UBSan, against the
#                                      header `lander-rt export-gains` wrote to DIR/lrt_gains.h
#   BUILD=DIR puts the outputs under DIR (default: csrc/build).
#
# The Python package does not use this file: cffi compiles the same sources
# (lander_rt/_build_core.py).

SRC_DIR := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))
BUILD ?= $(SRC_DIR)/build
SOURCES := lrt_model.c lrt_impedance.c lrt_supervisor.c lrt_tripod_lifecycle.c lrt_gain_schedule.c lrt_e2e.c lrt_codec.c
HEADERS := $(SRC_DIR)/lrt_model.h $(SRC_DIR)/lrt_impedance.h $(SRC_DIR)/lrt_supervisor.h \
           $(SRC_DIR)/lrt_tripod_lifecycle.h $(SRC_DIR)/lrt_gain_schedule.h $(SRC_DIR)/lrt_bounds.h \
           $(SRC_DIR)/lrt_e2e.h $(SRC_DIR)/lrt_codec.h

# The core's own warning contract, on host and target alike.
STRICT := -std=c99 -Wall -Wextra -Werror -pedantic -Wshadow -Wstrict-prototypes \
          -Wmissing-prototypes -Wcast-qual -Wconversion -Wdouble-promotion

HOST_CC ?= gcc
HOST_AR ?= ar
HOST_CFLAGS := $(STRICT) -O2 -fno-math-errno

CROSS_CC ?= arm-none-eabi-gcc
CROSS_AR ?= arm-none-eabi-ar
# Cortex-M7 with the double-precision FPU (FPv5-D16), hard-float ABI.
CROSS_ARCH := -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb
CROSS_CFLAGS := $(STRICT) $(CROSS_ARCH) -O2 -fno-math-errno -ffunction-sections -fdata-sections \
                -fstack-usage -fcallgraph-info=su

SAN_FLAGS := -std=c99 -Wall -Wextra -Werror -pedantic -O1 -g \
             -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

HOST_OBJ := $(SOURCES:%.c=$(BUILD)/host/%.o)
CROSS_OBJ := $(SOURCES:%.c=$(BUILD)/cortex-m7/%.o)

.PHONY: all host cross test clean print-cross-flags
all: host cross

# The flight build's flags, for the firmware images (firmware/Makefile) to compile with.
print-cross-flags:
	@echo $(CROSS_CFLAGS)

host: $(BUILD)/host/liblrt.a
cross: $(BUILD)/cortex-m7/liblrt.a

$(BUILD)/host/%.o: $(SRC_DIR)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) -c $< -o $@

$(BUILD)/host/liblrt.a: $(HOST_OBJ)
	$(HOST_AR) rcs $@ $^

# -fstack-usage and -fcallgraph-info write X.su and X.ci beside the object.
$(BUILD)/cortex-m7/%.o: $(SRC_DIR)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CROSS_CC) $(CROSS_CFLAGS) -c $< -o $@

$(BUILD)/cortex-m7/liblrt.a: $(CROSS_OBJ)
	$(CROSS_AR) rcs $@ $^

test: $(BUILD)/sanitize/test_core
	$(BUILD)/sanitize/test_core

$(BUILD)/sanitize/test_core: $(SRC_DIR)/tests/test_core.c $(addprefix $(SRC_DIR)/,$(SOURCES)) $(HEADERS) $(GAINS_DIR)/lrt_gains.h
	@test -n "$(GAINS_DIR)" || { echo "GAINS_DIR is not set: run lander-rt export-gains first" >&2; exit 2; }
	@mkdir -p $(dir $@)
	$(HOST_CC) $(SAN_FLAGS) -I$(SRC_DIR) -I$(GAINS_DIR) $(SRC_DIR)/tests/test_core.c \
	    $(addprefix $(SRC_DIR)/,$(SOURCES)) -lm -o $@

clean:
	rm -rf $(BUILD)
