// fsr_stream: five FSR pads (A0..A4) and an HX711 load cell, streamed as framed binary at 1 kHz.
//
// Board: Arduino Nano (ATmega328P, 16 MHz, 5 V). Wire protocol: PROTOCOL.md in this folder
// (COBS-framed 22-byte frames: seq, 5 x FSR counts, HX711 raw, micros, flags, CRC-8).
//
// Wiring
//   A0..A4  FSR pads ff, mf, rf, lf, th: FSR from 5 V to the pin, 10 kOhm from the pin to GND
//           (Interlink FSR 400 guide, voltage divider). 10 kOhm also keeps the source impedance
//           at or under the 10 kOhm the ATmega328P ADC wants (datasheet 24.6.1), so switching the
//           multiplexer between pads needs no settling read.
//   D2      HX711 DOUT      D3  HX711 PD_SCK      HX711 RATE pin high (80 samples/s).
//
// Timing per 1 ms slot: 5 x analogRead at the default prescaler 128 (125 kHz ADC clock, 13
// cycles = 104 us + call overhead ~ 112 us each) = ~560 us; an HX711 read (only when DOUT is low,
// 80 times/s) ~ 30 us with direct port access; the frame goes into HardwareSerial's 64-byte
// buffer and is sent by the UART interrupt (24 bytes = 240 us at 1 Mbaud) while the next slot
// samples. Worst case ~ 620 us of work in 1000 us.
//
// Baud 1,000,000: exact on a 16 MHz AVR (U2X, UBRR = 1: 0 % error; 115200 is +2.1 % off and
// carries only 480 such frames/s), and within what the Nano's USB bridge does (FT232RL: 3 MBd;
// CH340G: 2 MBd). 1000 frames/s x 24 bytes x 10 bits = 240 kbit/s: 24 % of the line.

#include <util/crc16.h>  // _crc8_ccitt_update: CRC-8, polynomial 0x07, no reflection

static const uint8_t FSR_PINS[5] = {A0, A1, A2, A3, A4};
static const uint8_t HX_DOUT = 2;  // PD2
static const uint8_t HX_SCK = 3;   // PD3
static const uint32_t SLOT_US = 1000;         // 1 kHz frames
static const uint32_t HX_ABSENT_US = 200000;  // no conversion for 200 ms: HX711 absent
static const uint8_t VERSION = 1;

static const uint8_t FLAG_HX_FRESH = 0x01;
static const uint8_t FLAG_HX_ABSENT = 0x02;
static const uint8_t FLAG_OVERRUN = 0x04;

static uint16_t seq = 0;
static int32_t hx_raw = 0;
static uint32_t hx_last_us = 0;
static uint32_t next_us = 0;

// Read one HX711 conversion (datasheet "Serial Interface"): 24 PD_SCK pulses shift the result
// out MSB first; a 25th pulse selects channel A, gain 128 for the next conversion. PD_SCK high
// for more than 60 us powers the chip down, so the pulses run with interrupts off (~15 us).
static int32_t hx711_read() {
  uint32_t v = 0;
  uint8_t sreg = SREG;
  cli();
  for (uint8_t i = 0; i < 24; i++) {
    PORTD |= _BV(PD3);
    delayMicroseconds(1);  // T3 >= 0.2 us
    v = (v << 1) | ((PIND & _BV(PD2)) ? 1 : 0);
    PORTD &= ~_BV(PD3);
    delayMicroseconds(1);  // T4 >= 0.2 us
  }
  PORTD |= _BV(PD3);  // 25th pulse: channel A, gain 128
  delayMicroseconds(1);
  PORTD &= ~_BV(PD3);
  SREG = sreg;
  if (v & 0x800000UL) v |= 0xFF000000UL;  // sign-extend 24 -> 32 bits (two's complement)
  return (int32_t)v;
}

// COBS-encode n (< 254) bytes from in[] into out[] (n + 1 bytes), then the caller adds 0x00.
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

static inline void put16(uint8_t *p, uint16_t v) { p[0] = v & 0xFF; p[1] = v >> 8; }
static inline void put32(uint8_t *p, uint32_t v) {
  p[0] = v & 0xFF; p[1] = (v >> 8) & 0xFF; p[2] = (v >> 16) & 0xFF; p[3] = v >> 24;
}

void setup() {
  pinMode(HX_DOUT, INPUT);
  pinMode(HX_SCK, OUTPUT);
  digitalWrite(HX_SCK, LOW);  // SCK low wakes the HX711 and keeps it running
  Serial.begin(1000000);
  hx_last_us = micros();
  next_us = micros() + SLOT_US;
}

void loop() {
  // Wait for the slot: frames are clocked, so the host's stamps are evenly spaced.
  uint8_t flags = VERSION << 5;
  uint32_t now = micros();
  if ((int32_t)(now - next_us) > (int32_t)SLOT_US) {
    flags |= FLAG_OVERRUN;  // a whole slot was missed: resynchronise, say so
    next_us = now;
  }
  while ((int32_t)(micros() - next_us) < 0) {
  }
  next_us += SLOT_US;

  uint8_t frame[22];
  uint32_t t_us = micros();
  for (uint8_t i = 0; i < 5; i++) put16(&frame[2 + 2 * i], (uint16_t)analogRead(FSR_PINS[i]));

  // HX711: DOUT low means a conversion is ready (80 Hz: about one frame in 12 carries it).
  if (!(PIND & _BV(PD2))) {
    hx_raw = hx711_read();
    hx_last_us = micros();
    flags |= FLAG_HX_FRESH;
  } else if ((uint32_t)(micros() - hx_last_us) > HX_ABSENT_US) {
    flags |= FLAG_HX_ABSENT;
  }

  put16(&frame[0], seq++);
  put32(&frame[12], (uint32_t)hx_raw);
  put32(&frame[16], t_us);
  frame[20] = flags;
  uint8_t crc = 0;
  for (uint8_t i = 0; i < 21; i++) crc = _crc8_ccitt_update(crc, frame[i]);
  frame[21] = crc;

  uint8_t wire[24];
  uint8_t n = cobs_encode(frame, 22, wire);
  wire[n++] = 0x00;
  // If the host stops reading, USB back-pressure fills the 64-byte buffer and write() blocks:
  // the slot overruns, the next frame carries FLAG_OVERRUN, and seq still counts every slot.
  Serial.write(wire, n);
}
