// fsr_stream: five FSR pads (A0..A4) and an HX711 load cell, streamed as framed binary at 1 kHz.
//
// Board: Arduino Nano (ATmega328P, 16 MHz, 5 V). Wire protocol: PROTOCOL.md in this folder
// (COBS-framed 22-byte frames: seq, 5 x FSR counts, HX711 raw, micros, flags, CRC-8).
// Build, flash and simulate: ../README.md (avr-gcc + avrdude, or the Arduino IDE).
//
// Plain avr-libc, no Arduino API: the sketch defines its own main(), so the Arduino core
// (init(), Timer0's millis, HardwareSerial) is never linked. That keeps one source for both
// builds: the Arduino IDE compiles this .ino as it is, and firmware/Makefile compiles it with
// Debian's avr-gcc 5.4, under which the Arduino core itself does not build (WString.cpp wants
// DECIMAL_DIG). It is also what lets the CPU sleep between conversions (below).
//
// Wiring
//   A0..A4  FSR pads ff, mf, rf, lf, th: FSR from 5 V to the pin, 10 kOhm from the pin to GND
//           (Interlink FSR 400 guide, voltage divider). 10 kOhm also keeps the source impedance
//           at or under the 10 kOhm the ATmega328P ADC wants (datasheet 24.6.1), so switching the
//           multiplexer between pads needs no settling read.
//   D2      HX711 DOUT (internal pull-up: an unwired HX711 reads "not ready", so HX_ABSENT)
//   D3      HX711 PD_SCK      HX711 RATE pin high (80 samples/s).
//
// Timing per 1 ms slot (Timer1 compare, crystal-exact): 5 conversions at ADC prescaler 128
// (125 kHz, 13 ADC clocks = 104 us each; pad i is sampled ~107 us after pad i-1) with the CPU
// asleep (idle) while each converts; an HX711 read (only when DOUT is low, 80 times/s; ~37 us,
// interrupts off); the frame is COBS-encoded into a buffer that the UART's data-register-empty
// interrupt sends (24 bytes = 240 us at 1 Mbaud) while the next slot samples. Measured on the
// simulated chip (benchmarks/bench_firmware.py): ~3,100 of the slot's 16,000 cycles busy on
// average, ~3,700 on a frame with an HX711 read: ~77 % headroom.
//
// Baud 1,000,000: exact on a 16 MHz AVR (U2X, UBRR = 1: 0 % error; 115200 is +2.1 % off and
// carries only 480 such frames/s), and within what the Nano's USB bridge does (FT232RL: 3 MBd;
// CH340G: 2 MBd). 1000 frames/s x 24 bytes x 10 bits = 240 kbit/s: 24 % of the line.

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <util/atomic.h>
#include <util/crc16.h>  // _crc8_ccitt_update: CRC-8, polynomial 0x07, no reflection

#ifndef FSR_SEQ_START
#define FSR_SEQ_START 0  // test builds start just below the 16-bit wrap (firmware/Makefile)
#endif

#define N_PADS 5
#define SLOT_TICKS 2000u     // Timer1 at F_CPU / 8 = 2 MHz: 2000 ticks = 1 ms
#define HX_ABSENT_MS 200u    // no conversion for 200 ms: the HX711 is absent
#define PROTOCOL_VERSION 1
#define FLAG_HX_FRESH 0x01
#define FLAG_HX_ABSENT 0x02
#define FLAG_OVERRUN 0x04

#define HX_DOUT_BIT PD2  // D2
#define HX_SCK_BIT PD3   // D3

// ------------------------------------------------------------------------ clock ---
// Timer1 in CTC mode interrupts every 1 ms; clock_ms counts them and slots_due says how many
// slots the main loop has not served yet (more than one: an overrun).

static volatile uint32_t clock_ms;
static volatile uint8_t slots_due;

ISR(TIMER1_COMPA_vect) {
  clock_ms++;
  if (slots_due < 255) slots_due++;
}

// Microseconds since boot (wraps every 2^32 us = 71.6 min), 0.5 us resolution.
static uint32_t micros_now(void) {
  uint32_t ms;
  uint16_t ticks;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    ms = clock_ms;
    ticks = TCNT1;
    // The compare matched (TCNT1 restarted) but its interrupt has not run yet.
    if ((TIFR1 & _BV(OCF1A)) && ticks < SLOT_TICKS / 2) ms++;
  }
  return ms * 1000u + ticks / 2u;
}

// Sleep in idle mode (timers, ADC and UART keep running) until cond holds. Interrupts are off
// between the test and the sleep, and sei() takes effect only after the next instruction, so a
// wake-up interrupt cannot slip in between and leave the CPU asleep for a whole slot.
#define SLEEP_UNTIL(cond)                                                                        \
  do {                                                                                           \
    cli();                                                                                       \
    while (!(cond)) {                                                                            \
      sleep_enable();                                                                            \
      sei();                                                                                     \
      sleep_cpu();                                                                               \
      sleep_disable();                                                                           \
      cli();                                                                                     \
    }                                                                                            \
    sei();                                                                                       \
  } while (0)

// -------------------------------------------------------------------------- ADC ---

EMPTY_INTERRUPT(ADC_vect)  // only wakes the CPU: the result is read from ADC below

static uint16_t adc_read(uint8_t channel) {
  ADMUX = _BV(REFS0) | channel;  // AVcc reference: ratiometric with the dividers' 5 V
  ADCSRA |= _BV(ADSC);
  SLEEP_UNTIL(!(ADCSRA & _BV(ADSC)));
  return ADC;
}

// ------------------------------------------------------------------------- UART ---
// The frame is COBS-encoded straight into wire[] and sent from there by the UART's
// data-register-empty interrupt, one byte per interrupt, while the next slot samples. The UART
// has no flow control (the Nano's USB bridge drops what its host does not read), so a frame
// always leaves in 24 x 10 us; the next one is built ~530 us into the next slot.

static uint8_t wire[24];
static volatile uint8_t tx_pos, tx_len;

ISR(USART_UDRE_vect) {
  uint8_t p = tx_pos;
  UDR0 = wire[p++];
  tx_pos = p;
  if (p == tx_len) UCSR0B &= ~_BV(UDRIE0);  // frame sent: quiet until the next one
}

static void uart_start(uint8_t n) {
  tx_len = n;
  tx_pos = 0;
  UCSR0B |= _BV(UDRIE0);
}

// ------------------------------------------------------------------------ HX711 ---
// Read one conversion (datasheet "Serial Interface"): 24 PD_SCK pulses shift the result out
// MSB first; a 25th pulse selects channel A, gain 128 for the next conversion. PD_SCK high for
// more than 60 us powers the chip down, so the pulses run with interrupts off (~20 us). High
// and low times are >= 0.25 us (datasheet T3, T4 >= 0.2 us); DOUT is valid 0.1 us after the
// rising edge (T2), well before it is sampled.

static int32_t hx711_read(void) {
  uint32_t v = 0;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    for (uint8_t i = 0; i < 24; i++) {
      PORTD |= _BV(HX_SCK_BIT);
      __builtin_avr_delay_cycles(4);
      v = (v << 1) | ((PIND & _BV(HX_DOUT_BIT)) ? 1u : 0u);
      PORTD &= ~_BV(HX_SCK_BIT);
      __builtin_avr_delay_cycles(4);
    }
    PORTD |= _BV(HX_SCK_BIT);  // 25th pulse: channel A, gain 128
    __builtin_avr_delay_cycles(4);
    PORTD &= ~_BV(HX_SCK_BIT);
  }
  if (v & 0x800000UL) v |= 0xFF000000UL;  // sign-extend 24 -> 32 bits (two's complement)
  return (int32_t)v;
}

// ------------------------------------------------------------------------ frame ---

// CRC-8 (poly 0x07) a byte at a time from a table made at boot with avr-libc's bitwise
// _crc8_ccitt_update: one lookup instead of eight shift-and-xor steps per byte (~850 of the
// frame's ~1900 instructions before; 256 B of the 2 KB RAM).
static uint8_t crc8_table[256];

static void crc8_init(void) {
  for (uint16_t i = 0; i < 256; i++) crc8_table[i] = _crc8_ccitt_update(0, (uint8_t)i);
}

// COBS-encode n (< 254) bytes from in[] into out[] (n + 1 bytes); the caller adds the 0x00.
static uint8_t cobs_encode(const uint8_t *in, uint8_t n, uint8_t *out) {
  uint8_t code_at = 0, code = 1, o = 1;
  for (uint8_t i = 0; i < n; i++) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      code++;
    }
  }
  out[code_at] = code;
  return o;
}

static inline void put16(uint8_t *p, uint16_t v) {
  p[0] = v & 0xFF;
  p[1] = v >> 8;
}

static inline void put32(uint8_t *p, uint32_t v) {
  p[0] = v & 0xFF;
  p[1] = (v >> 8) & 0xFF;
  p[2] = (v >> 16) & 0xFF;
  p[3] = v >> 24;
}

static uint16_t seq = FSR_SEQ_START;
static int32_t hx_raw;
static uint32_t hx_last_ms;

void setup(void) {
  DDRD |= _BV(HX_SCK_BIT);
  PORTD &= ~_BV(HX_SCK_BIT);  // SCK low wakes the HX711 and keeps it running
  PORTD |= _BV(HX_DOUT_BIT);  // pull-up on DOUT (input)

  // ADC: AVcc reference, prescaler 128 (125 kHz at 16 MHz: inside the 50-200 kHz the datasheet
  // asks for full 10-bit resolution), interrupt on completion (wakes the CPU from idle).
  ADMUX = _BV(REFS0);
  ADCSRA = _BV(ADEN) | _BV(ADIE) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
  DIDR0 = 0x1F;  // A0..A4 digital input buffers off: less current, less noise

  // UART: 1 Mbaud 8N1, U2X (16e6 / (8 * (1 + 1)) = 1e6 exactly).
  UCSR0A = _BV(U2X0);
  UBRR0 = 1;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
  UCSR0B = _BV(TXEN0);

  // Timer1: CTC on OCR1A, prescaler 8: a compare every 2000 ticks = 1 ms.
  TCCR1A = 0;
  TCCR1B = _BV(WGM12) | _BV(CS11);
  OCR1A = SLOT_TICKS - 1;
  TIMSK1 = _BV(OCIE1A);
  set_sleep_mode(SLEEP_MODE_IDLE);
  crc8_init();
  sei();

  // A delimiter first: after a reset mid-frame the host holds a cut frame; without this 0x00
  // the first frame after the reset would be glued to it and lost as well.
  wire[0] = 0x00;
  uart_start(1);
}

void loop(void) {
  // Wait for the slot: frames are clocked by Timer1, so their stamps are evenly spaced.
  uint8_t flags = PROTOCOL_VERSION << 5;
  SLEEP_UNTIL(slots_due);
  uint8_t due;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    due = slots_due;
    slots_due = 0;
  }
  if (due > 1) flags |= FLAG_OVERRUN;  // a whole slot was missed: say so, carry on

  uint8_t frame[22];
  uint32_t t_us = micros_now();
  for (uint8_t i = 0; i < N_PADS; i++) put16(&frame[2 + 2 * i], adc_read(i));  // A0..A4

  // HX711: DOUT low means a conversion is ready (80 Hz: about one frame in 12 carries it).
  uint32_t now_ms;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { now_ms = clock_ms; }  // 4 bytes: not atomic by itself
  if (!(PIND & _BV(HX_DOUT_BIT))) {
    hx_raw = hx711_read();
    hx_last_ms = now_ms;
    flags |= FLAG_HX_FRESH;
  } else if ((uint32_t)(now_ms - hx_last_ms) > HX_ABSENT_MS) {
    flags |= FLAG_HX_ABSENT;
  }

  put16(&frame[0], seq++);
  put32(&frame[12], (uint32_t)hx_raw);
  put32(&frame[16], t_us);
  frame[20] = flags;
  uint8_t crc = 0;
  for (uint8_t i = 0; i < 21; i++) crc = crc8_table[crc ^ frame[i]];
  frame[21] = crc;

  SLEEP_UNTIL(tx_pos == tx_len);  // the previous frame left ~0.7 ms ago: never waits
  uint8_t n = cobs_encode(frame, 22, wire);
  wire[n++] = 0x00;
  uart_start(n);
}

int main(void) {
  setup();
  for (;;) loop();
}
