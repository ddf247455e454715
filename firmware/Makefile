# Firmware images of the lander_rt core for an emulated flight computer.
#
#   make -C firmware                  build/mps2_an500/core_check.elf
#   BUILD=DIR puts the outputs under DIR (default: firmware/build).
#
# The board: ARM MPS2 with the AN500 image (QEMU -M mps2-an500), a Cortex-M7 with the
# double-precision FPU. The core is csrc/'s flight library (make -C csrc cross), its flags read
# from csrc/Makefile, so the image runs the very objects a flight build links; the board's own files
# (mps2_an500/: vector table, reset, linker script) and each check's main are compiled with the
# same flags. newlib's semihosting (rdimon) gives the host's files and stdout.

FW_DIR := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))
CORE := $(FW_DIR)/../csrc
BUILD ?= $(FW_DIR)/build
CROSS_CC ?= arm-none-eabi-gcc
CROSS_CFLAGS := $(shell $(MAKE) -s --no-print-directory -C $(CORE) print-cross-flags)
BOARD := $(FW_DIR)/mps2_an500
OUT := $(BUILD)/mps2_an500
LIB := $(BUILD)/core/cortex-m7/liblrt.a

.PHONY: all clean $(LIB)
all: $(OUT)/core_check.elf

$(LIB):
	$(MAKE) -s --no-print-directory -C $(CORE) cross BUILD=$(abspath $(BUILD))/core

$(OUT)/%.o: $(BOARD)/%.c
	@mkdir -p $(dir $@)
	$(CROSS_CC) $(CROSS_CFLAGS) -I $(CORE) -c $< -o $@

$(OUT)/core_check.elf: $(OUT)/startup.o $(OUT)/core_check.o $(LIB) $(BOARD)/mps2_an500.ld
	$(CROSS_CC) $(CROSS_CFLAGS) --specs=rdimon.specs -T $(BOARD)/mps2_an500.ld -Wl,--gc-sections \
		$(OUT)/startup.o $(OUT)/core_check.o $(LIB) -lm -o $@

clean:
	rm -rf $(BUILD)
