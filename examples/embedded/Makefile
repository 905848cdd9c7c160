# examples/embedded/Makefile - builds the ehalab controllers ALONE (no plant,
# no solver, no Python) the way an embedded target would, and runs a fixed,
# deterministic test vector through pid, asmc and afsmc.
#
#   make run          double build, prints "type k u" lines (u with %.17g)
#   make float        single-precision build (-DEHA_REAL_FLOAT)
#   make run-float    run the float build
#   make clean
#
# -ffp-contract=off keeps a*b+c as two rounded operations (no FMA fusion), so
# the output is bitwise reproducible across compilers and matches a Python
# extension built from the same sources with the same flag.
CORE     ?= ../../core
BUILD    ?= ./build
CC       ?= cc
CSTD     := -std=c11 -Wall -Wextra -Werror -pedantic
OPT      ?= -O2
FPFLAGS  ?= -ffp-contract=off
CPPFLAGS := -I$(CORE)/include
LDLIBS   := -lm
MAKEFLAGS += --no-print-directory

SRCS := $(CORE)/src/eha_ctrl.c $(CORE)/src/eha_ctrl_smc.c $(CORE)/src/eha_ctrl_adrc.c \
        $(CORE)/src/eha_ctrl_arc.c $(CORE)/src/eha_ctrl_vffpi.c $(CORE)/src/eha_ctrl_mpc.c \
        $(CORE)/src/eha_status.c main.c
HDRS := $(wildcard $(CORE)/include/eha/eha_ctrl.h $(CORE)/include/eha/eha_status.h)

.PHONY: all float run run-float clean

all: $(BUILD)/eha_embedded

float: $(BUILD)/eha_embedded_float

$(BUILD)/eha_embedded: $(SRCS) $(HDRS) | $(BUILD)
	$(CC) $(CSTD) $(OPT) $(FPFLAGS) $(CPPFLAGS) $(SRCS) $(LDLIBS) -o $@

$(BUILD)/eha_embedded_float: $(SRCS) $(HDRS) | $(BUILD)
	$(CC) $(CSTD) $(OPT) $(FPFLAGS) -DEHA_REAL_FLOAT $(CPPFLAGS) $(SRCS) $(LDLIBS) -o $@

$(BUILD):
	mkdir -p $@

run: $(BUILD)/eha_embedded
	$(BUILD)/eha_embedded

run-float: $(BUILD)/eha_embedded_float
	$(BUILD)/eha_embedded_float

clean:
	rm -rf $(BUILD)
