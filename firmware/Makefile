# fsr_stream for the Arduino Nano (ATmega328P, 16 MHz) with Debian's avr-gcc, and the simavr
# harness that runs it (firmware/README.md).
#
#   make            firmware (build/fsr_stream.elf, .hex), its size check, the harness
#   make size       flash and RAM use against the chip's 32 KB / 2 KB (fails if over)
#   make flash PORT=/dev/ttyUSB0 [BOOT_BAUD=57600]   write it to a Nano with avrdude
#   make sim        run it in the simulator for 3 s on a pty (prints the pty's path)

MCU      := atmega328p
F_CPU    := 16000000UL
BUILD    := build
SKETCH   := fsr_stream/fsr_stream.ino
CXX_AVR  := avr-g++
# Warnings are errors. The sketch is compiled as C++, as the Arduino IDE compiles a .ino.
AVRFLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu++11 -Wall -Wextra -Werror -pedantic \
            -ffunction-sections -fdata-sections -fno-exceptions -Wl,--gc-sections
FLASH_MAX := 32768
RAM_MAX   := 2048
# The Nano's bootloader takes the top of flash: 2 KB (old ATmegaBOOT, 57600 baud) or 512 B
# (Optiboot, "new bootloader", 115200 baud). The check uses the larger.
BOOT_BYTES := 2048
PORT      ?= /dev/ttyUSB0
BOOT_BAUD ?= 115200

SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
SIMAVR_LIBS   := $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf -lutil -lm

.PHONY: all size flash sim clean
all: $(BUILD)/fsr_stream.hex $(BUILD)/fsr_stream_seqwrap.elf $(BUILD)/fsr_harness size

$(BUILD):
	mkdir -p $@

$(BUILD)/fsr_stream.elf: $(SKETCH) | $(BUILD)
	$(CXX_AVR) $(AVRFLAGS) -x c++ $< -o $@

# Test build: seq starts at 65000, so a few simulated seconds cross the 16-bit wrap.
$(BUILD)/fsr_stream_seqwrap.elf: $(SKETCH) | $(BUILD)
	$(CXX_AVR) $(AVRFLAGS) -DFSR_SEQ_START=65000 -x c++ $< -o $@

$(BUILD)/fsr_stream.hex: $(BUILD)/fsr_stream.elf
	avr-objcopy -O ihex -R .eeprom $< $@

# Flash = .text + .data (initial values live in flash); RAM = .data + .bss, static use (the
# stack comes on top: the check keeps 512 B for it).
size: $(BUILD)/fsr_stream.elf
	@avr-size --format=berkeley $< | awk -v fmax=$(FLASH_MAX) -v rmax=$(RAM_MAX) \
	  -v boot=$(BOOT_BYTES) 'NR == 2 { flash = $$1 + $$2; ram = $$2 + $$3; \
	  printf "firmware size: flash %d B of %d (%.1f %%), RAM %d B of %d (%.1f %%) static\n", \
	    flash, fmax, 100 * flash / fmax, ram, rmax, 100 * ram / rmax; \
	  if (flash > fmax - boot) { print "flash over the limit (bootloader included)"; exit 1 } \
	  if (ram > rmax - 512) { print "RAM over the limit (512 B kept for the stack)"; exit 1 } }'

$(BUILD)/fsr_harness: simavr/harness.c | $(BUILD)
	$(CC) -O2 -std=gnu11 -Wall -Wextra -Werror $(SIMAVR_CFLAGS) $< -o $@ $(SIMAVR_LIBS)

flash: $(BUILD)/fsr_stream.hex
	avrdude -p $(MCU) -c arduino -P $(PORT) -b $(BOOT_BAUD) -D -U flash:w:$<:i

# Three simulated seconds, every pad at 2.5 V, the load cell at 100000 counts.
sim: $(BUILD)/fsr_stream.elf $(BUILD)/fsr_harness
	printf '0 2.5 2.5 2.5 2.5 2.5 100000\n' > $(BUILD)/flat.sched
	$(BUILD)/fsr_harness --firmware $(BUILD)/fsr_stream.elf --schedule $(BUILD)/flat.sched \
	  --seconds 3 --link $(BUILD)/nano.pty --stats $(BUILD)/sim.stats
	cat $(BUILD)/sim.stats

clean:
	rm -rf $(BUILD)
