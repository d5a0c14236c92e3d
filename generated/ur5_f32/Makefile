# Makefile for the generated mpci_ur5 controller (mpci-codegen 0.1.0); plain make, no Python.
#
#   make               static library libmpci_ur5.a, shared library libmpci_ur5.so, host example
#   make run           run the host example (prints the torques of a recorded input sequence)
#   make firmware      the example for cortex-m4 (float), with CROSS=arm-none-eabi- by default
#   make run-qemu      run it under QEMU (machine mps2-an386), output through semihosting
#
# Embedding: compile mpci_ur5.c and mpci_ur5_ctrl.c with your firmware (C99, -lm) and
# include mpci_ur5_ctrl.h; for the constrained laws also mpci_ur5_qp.c and mpci_ur5_qp.h.

PREFIX := mpci_ur5
CC ?= cc
AR ?= ar
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror -Wdouble-promotion -Wfloat-conversion
# The constrained laws of the configuration, in the libraries and the example.
QP_SRC := mpci_ur5_qp.c
SRC := $(PREFIX).c $(PREFIX)_ctrl.c $(QP_SRC)
OBJ := $(SRC:.c=.o)
HDR := $(wildcard *.h)

CROSS ?= arm-none-eabi-
CPU ?= cortex-m4
FPU ?= fpv4-sp-d16
MACHINE ?= mps2-an386
ARM_FLAGS := -mcpu=$(CPU) -mthumb -mfpu=$(FPU) -mfloat-abi=hard
FW_CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror -Wdouble-promotion -Wfloat-conversion -ffunction-sections -fdata-sections
# the controller's objects report each function's stack frame (fw_*.su)
STACK_FLAGS ?= -fstack-usage
FW_OBJ := $(SRC:%.c=fw_%.o)
QEMU ?= qemu-system-arm

.PHONY: all run firmware run-qemu clean

all: lib$(PREFIX).a lib$(PREFIX).so example

%.o: %.c $(HDR)
	$(CC) $(CFLAGS) -c $< -o $@

lib$(PREFIX).a: $(OBJ)
	$(AR) rcs $@ $^

lib$(PREFIX).so: $(SRC) $(HDR)
	$(CC) $(CFLAGS) -fPIC -shared -o $@ $(SRC) -lm

example: example_main.c $(SRC) $(HDR)
	$(CC) $(CFLAGS) -o $@ example_main.c $(SRC) -lm

run: example
	./example

firmware: example.elf

fw_%.o: %.c $(HDR)
	$(CROSS)gcc $(ARM_FLAGS) $(FW_CFLAGS) $(STACK_FLAGS) -c $< -o $@

fw_example_main.o: example_main.c $(HDR)
	$(CROSS)gcc $(ARM_FLAGS) $(FW_CFLAGS) -c example_main.c -o $@

fw_startup.o: firmware/startup.c
	$(CROSS)gcc $(ARM_FLAGS) $(FW_CFLAGS) -c firmware/startup.c -o $@

example.elf: fw_startup.o fw_example_main.o $(FW_OBJ) firmware/mps2.ld
	$(CROSS)gcc $(ARM_FLAGS) -nostartfiles --specs=rdimon.specs -T firmware/mps2.ld -Wl,--gc-sections \
	  fw_startup.o fw_example_main.o $(FW_OBJ) -lm -o $@

run-qemu: example.elf
	$(QEMU) -M $(MACHINE) -nographic -monitor none -serial none \
	  -semihosting-config enable=on,target=native -kernel example.elf

clean:
	rm -f *.o *.su *.a *.so example example.elf
