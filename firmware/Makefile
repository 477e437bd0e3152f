# MKalpha firmware for the ATmega328P (Arduino Uno): the Arduino sketch and the plain-C build.
#
#   make                      header + both firmwares + flash/SRAM report (default)
#   make EXPR='([0] + [1])'   another controller: an expression (with LAYOUT=BITS) ...
#   make CONTROLLER=best.json ... or a controller file (kind gp, nn or table)
#   make CONTROLLER_H=dir/mkalpha_controller.h   a header exported already
#   make EXTRA_FLAGS=-DMKALPHA_USE_EXPRESSION    the expression form instead of the table
#   make sim                  run both firmwares in simavr over all 16 percepts
#   make harness              the libsimavr test harness (host gcc, -lsimavr)
#   make expr-check CHECKLIST=dir/mkalpha_checklist.h   test firmware (see test/expr_check.c)
#   make arduino-cli          the sketch built by arduino-cli (its arduino:avr core installed)
#   make arduino-builder      the sketch built by Debian's arduino-builder (the Arduino IDE's
#                             builder, apt-get install arduino-builder arduino-core-avr)
#
# Needs avr-gcc, avr-libc and binutils-avr; the sketch also needs the Arduino AVR core
# (Debian's arduino-core-avr), built here the "plain" way: core sources to an archive,
# the .ino to a .cpp that includes Arduino.h, linked with LTO and --gc-sections.
# Outputs go to build/ (gitignored).

MCU      ?= atmega328p
F_CPU    ?= 16000000UL
BUILD    ?= build
CORE_DIR ?= $(BUILD)/arduino-core
ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
ARDUINO_VERSION ?= 10807
FLASH_MAX ?= 32256
SRAM_MAX  ?= 2048
EXTRA_FLAGS ?=
SIM_CYCLES ?= 400000000

PYTHON ?= $(if $(wildcard ../.venv/bin/python),../.venv/bin/python,python3)
# the paper's complete tree (Table 2) on the paper's layout, unless told otherwise
EXPR   ?= ((([1] + [3])^([2] | [0])) + (([0]^[1])^([0] + [1])))
LAYOUT ?= 101000010000010
CONTROLLER ?=

CC_AVR  := avr-gcc
CXX_AVR := avr-g++
AR_AVR  := avr-gcc-ar
SIZE    := avr-size
HOST_CC ?= gcc

ifdef CONTROLLER_H
HEADER := $(CONTROLLER_H)
else
HEADER := $(BUILD)/gen/mkalpha_controller.h
endif
ifneq ($(notdir $(HEADER)),mkalpha_controller.h)
$(error CONTROLLER_H must name a file called mkalpha_controller.h, got $(HEADER))
endif
HEADER_DIR := $(patsubst %/,%,$(dir $(HEADER)))

MCU_FLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU)
C_FLAGS   := $(MCU_FLAGS) -std=c99 -Os -g -Wall -Wextra -Werror -ffunction-sections -fdata-sections
LD_FLAGS  := $(MCU_FLAGS) -Wl,--gc-sections
INCLUDES  := -I$(HEADER_DIR) -I.

# The Arduino core, with the flags of the core's platform.txt (arduino:avr:uno)
CORE_SRC  := $(ARDUINO_AVR)/cores/arduino
CORE_DEFS := $(MCU_FLAGS) -DARDUINO=$(ARDUINO_VERSION) -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR
CORE_INC  := -I$(CORE_SRC) -I$(ARDUINO_AVR)/variants/standard
CORE_CFLAGS   := -c -g -Os -w -std=gnu11 -ffunction-sections -fdata-sections -flto -fno-fat-lto-objects
CORE_CXXFLAGS := -c -g -Os -w -std=gnu++11 -fpermissive -fno-exceptions -ffunction-sections \
                 -fdata-sections -fno-threadsafe-statics -Wno-error=narrowing -flto \
                 -DDECIMAL_DIG=__DECIMAL_DIG__
CORE_SFLAGS   := -c -g -x assembler-with-cpp -flto
CORE_C   := $(notdir $(wildcard $(CORE_SRC)/*.c))
CORE_CPP := $(notdir $(wildcard $(CORE_SRC)/*.cpp))
CORE_S   := $(notdir $(wildcard $(CORE_SRC)/*.S))
CORE_OBJ := $(addprefix $(CORE_DIR)/,$(CORE_C:.c=.c.o) $(CORE_CPP:.cpp=.cpp.o) $(CORE_S:.S=.S.o))
SKETCH_CXXFLAGS := -c -g -Os -Wall -Wextra -Werror -std=gnu++11 -fno-exceptions \
                   -ffunction-sections -fdata-sections -fno-threadsafe-statics -flto

MOTION_H := mkalpha/mkalpha_config.h mkalpha/mkalpha_motion.h

.PHONY: all header main sketch size sim harness expr-check arduino-cli arduino-builder clean FORCE

all: main sketch size

header: $(HEADER)
main: $(BUILD)/main.elf
sketch: $(BUILD)/mkalpha.elf

# ---- the controller header: `mkalpha export-c`, re-run when its arguments change
ifndef CONTROLLER_H
ifneq ($(strip $(CONTROLLER)),)
EXPORT_ARGS := '$(CONTROLLER)'
EXPORT_DEPS := $(CONTROLLER)
else
EXPORT_ARGS := --expr '$(EXPR)' --layout '$(LAYOUT)'
EXPORT_DEPS :=
endif
$(BUILD)/gen/export.args: FORCE
	@mkdir -p $(@D)
	@echo "$(EXPORT_ARGS)" | cmp -s - $@ || echo "$(EXPORT_ARGS)" > $@

$(HEADER): $(BUILD)/gen/export.args $(EXPORT_DEPS) ../mkalpha_mj/export/controller.py ../mkalpha_mj/export/header.py
	$(PYTHON) -m mkalpha_mj.cli export-c $(EXPORT_ARGS) -o $(@D)
endif

# ---- plain C, direct register I/O
$(BUILD)/main.elf: main.c $(HEADER) $(MOTION_H)
	@mkdir -p $(@D)
	$(CC_AVR) $(C_FLAGS) $(EXTRA_FLAGS) $(INCLUDES) $(LD_FLAGS) -o $@ main.c

# ---- the Arduino sketch
$(CORE_DIR)/%.c.o: $(CORE_SRC)/%.c
	@mkdir -p $(@D)
	$(CC_AVR) $(CORE_CFLAGS) $(CORE_DEFS) $(CORE_INC) $< -o $@
$(CORE_DIR)/%.cpp.o: $(CORE_SRC)/%.cpp
	@mkdir -p $(@D)
	$(CXX_AVR) $(CORE_CXXFLAGS) $(CORE_DEFS) $(CORE_INC) $< -o $@
$(CORE_DIR)/%.S.o: $(CORE_SRC)/%.S
	@mkdir -p $(@D)
	$(CC_AVR) $(CORE_SFLAGS) $(CORE_DEFS) $(CORE_INC) $< -o $@
$(CORE_DIR)/core.a: $(CORE_OBJ)
	@test -f $(CORE_SRC)/Arduino.h || { echo "Arduino AVR core not found in $(ARDUINO_AVR): apt-get install arduino-core-avr" >&2; exit 1; }
	rm -f $@
	$(AR_AVR) rcs $@ $^

$(BUILD)/sketch/mkalpha.ino.cpp: mkalpha/mkalpha.ino
	@mkdir -p $(@D)
	printf '#include <Arduino.h>\n#line 1 "%s"\n' "$(abspath $<)" > $@
	cat $< >> $@

$(BUILD)/sketch/mkalpha.ino.o: $(BUILD)/sketch/mkalpha.ino.cpp $(HEADER) $(MOTION_H) $(CORE_DIR)/core.a
	$(CXX_AVR) $(SKETCH_CXXFLAGS) $(EXTRA_FLAGS) $(CORE_DEFS) $(CORE_INC) -I$(HEADER_DIR) -Imkalpha $< -o $@

$(BUILD)/mkalpha.elf: $(BUILD)/sketch/mkalpha.ino.o $(CORE_DIR)/core.a
	$(CC_AVR) -w -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections $(MCU_FLAGS) -o $@ $^ -lm

# ---- the same sketch through Arduino's own tools: the board's platform.txt recipes (the
# flags above are copied from them), the generated header on the include path.
ARDUINO_CLI      ?= arduino-cli
ARDUINO_BUILDER  ?= arduino-builder
FQBN             ?= arduino:avr:uno
ARDUINO_HARDWARE ?= $(patsubst %/,%,$(dir $(patsubst %/,%,$(dir $(ARDUINO_AVR)))))
BUILDER_PLATFORM ?= /usr/share/arduino-builder
ARDUINO_INCLUDES := -I$(abspath $(HEADER_DIR)) $(EXTRA_FLAGS)

arduino-cli: $(HEADER) $(MOTION_H)
	@mkdir -p $(BUILD)/arduino-cli
	$(ARDUINO_CLI) compile --fqbn $(FQBN) --warnings all \
	  --build-property "compiler.cpp.extra_flags=$(ARDUINO_INCLUDES)" \
	  --build-path $(abspath $(BUILD)/arduino-cli) mkalpha

# Debian's core needs DECIMAL_DIG spelled out (its avr-libc lacks it), as in the core build above.
arduino-builder: $(HEADER) $(MOTION_H)
	@mkdir -p $(BUILD)/arduino-builder $(BUILD)/arduino-tools
	$(ARDUINO_BUILDER) -compile -hardware $(ARDUINO_HARDWARE) -hardware $(BUILDER_PLATFORM) \
	  -tools $(abspath $(BUILD)/arduino-tools) -fqbn $(FQBN) -warnings all \
	  -prefs runtime.ide.version=$(ARDUINO_VERSION) \
	  -prefs "compiler.cpp.extra_flags=$(ARDUINO_INCLUDES) -DDECIMAL_DIG=__DECIMAL_DIG__" \
	  -build-path $(abspath $(BUILD)/arduino-builder) mkalpha/mkalpha.ino

# ---- flash and SRAM use: flash = .text + .data, static SRAM = .data + .bss + .noinit
# (the stack comes on top: a few bytes here, see -fstack-usage)
size: $(BUILD)/main.elf $(BUILD)/mkalpha.elf
	@for elf in $^; do \
	  $(SIZE) -A $$elf | awk -v elf=$$elf -v fmax=$(FLASH_MAX) -v smax=$(SRAM_MAX) ' \
	    $$1 == ".text" { t = $$2 } $$1 == ".data" { d = $$2 } \
	    $$1 == ".bss" { b = $$2 } $$1 == ".noinit" { n = $$2 } \
	    END { f = t + d; s = d + b + n; \
	          printf "SIZE %s flash=%d/%d sram=%d/%d\n", elf, f, fmax, s, smax; \
	          if (f > fmax || s > smax) { print "over the ATmega328P limits" > "/dev/stderr"; exit 1 } }' \
	  || exit 1; \
	done

# ---- simavr: the libsimavr harness, and a run of both firmwares over all 16 percepts
$(BUILD)/sim_harness: test/sim_harness.c $(MOTION_H)
	@mkdir -p $(@D)
	$(HOST_CC) -std=gnu99 -O2 -Wall -Wextra -Werror -I/usr/include/simavr -I. $(EXTRA_FLAGS) \
	  -include mkalpha/mkalpha_config.h -o $@ $< -lsimavr
harness: $(BUILD)/sim_harness

sim: $(BUILD)/sim_harness $(BUILD)/main.elf $(BUILD)/mkalpha.elf
	@for elf in $(BUILD)/main.elf $(BUILD)/mkalpha.elf; do \
	  echo "== $$elf"; \
	  timeout 60 $(BUILD)/sim_harness robot $$elf $(SIM_CYCLES) 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 || exit 1; \
	done

# ---- test firmware: K controllers over all percepts, results left in RAM
ifdef CHECKLIST
$(BUILD)/expr_check.elf: test/expr_check.c $(CHECKLIST) FORCE
	@mkdir -p $(@D)
	$(CC_AVR) $(C_FLAGS) $(EXTRA_FLAGS) -I$(patsubst %/,%,$(dir $(CHECKLIST))) -I. $(LD_FLAGS) -o $@ $<
expr-check: $(BUILD)/expr_check.elf
else
expr-check:
	$(error expr-check needs CHECKLIST=dir/mkalpha_checklist.h)
endif

clean:
	rm -rf $(BUILD)

FORCE:
