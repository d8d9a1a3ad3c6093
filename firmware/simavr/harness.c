// fsr_harness: the fsr_stream firmware on a cycle-accurate ATmega328P (libsimavr), wired like
// the rig's Arduino Nano: five FSR dividers on A0..A4, an HX711 on D2 (DOUT) / D3 (PD_SCK), and
// the UART bridged to a pty, which the host opens like /dev/ttyUSB0 (firmware/README.md).
//
// Inputs come from a schedule file written by Python (tests/firmware/chip.py): one line per
// breakpoint, "t_s v_a0 v_a1 v_a2 v_a3 v_a4 hx_raw", volts and HX711 counts, linearly
// interpolated in time and held after the last line. Schedule time runs from the chip's first
// start and goes on across resets (the world does not reset with the chip).
//
// - ADC: when the firmware starts a conversion (simavr's ADC_IRQ_OUT_TRIGGER, which names the
//   channel), the pin's voltage at that cycle is applied, in whole millivolts: the sample and
//   hold of a real conversion, which simavr otherwise reads when ADCL is read.
// - HX711 (Avia datasheet, "Serial Interface"): a conversion every 12.5 ms (RATE high, 80 Hz),
//   the first 50 ms after power-up (output settling); DOUT goes low when one is ready; each
//   PD_SCK rising edge shifts out the next bit, MSB first, of 24-bit two's complement; the 25th,
//   26th or 27th pulse pulls DOUT high and picks the next gain (A/128, B/32, A/64). The value is
//   the schedule's at the middle of the conversion period (the converter integrates over it).
//   Checked: SCK high >= 0.2 us and <= 50 us (60 us powers the chip down), low >= 0.2 us, no
//   read before DOUT is low, 25..27 pulses per read.
// - UART: every byte the firmware writes to UDR0 goes to the pty master (a host that does not
//   read fills the pty: the bytes are dropped and counted, as the Nano's USB bridge drops them;
//   the AVR's UART has no flow control) and, with --log-dir, to tx.bin.
// - Reset: opening the pty is the Nano's DTR auto-reset (--wait-open holds the chip until the
//   first open, and every open resets it); --reset-at S resets it once, in the middle of the
//   first frame sent after S (a brown-out while the UART is busy).
// - CPU load: cycles the core runs (not asleep), per frame (between 0x00 delimiters) and in all.
// - Real time: paced to the wall clock unless --fast; simavr's own sleep (usleep) is replaced.
//
// Events (--log-dir DIR/events.tsv), one per line, cycles at 16 MHz since the first start:
//   A cycle channel mV        ADC conversion started on `channel` with `mV` applied
//   H cycle value             HX711 conversion ready (DOUT low), `value` latched
//   R cycle value pulses      HX711 read finished (logged at the next conversion)
//   F cycle busy_cycles       frame delimiter written; CPU cycles used since the previous one
//   X cycle open|scheduled    chip reset
//   E cycle text              HX711 protocol violation
// At exit (--seconds reached, SIGTERM, or --exit-on-close and the host closed the port) the
// totals go to --stats FILE as "key value" lines.
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_adc.h"
#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"

#define F_CPU 16000000u
#define N_PADS 5
#define TICK_CYCLES (F_CPU / 1000u)      // 1 ms housekeeping tick
#define HX_PERIOD_CYCLES (F_CPU / 80u)   // 12.5 ms: RATE high
#define HX_SETTLE_CYCLES (F_CPU / 20u)   // 50 ms output settling at 80 Hz
#define HX_POWERDOWN_CYCLES (F_CPU / 1000000u * 60u)
#define HX_SCK_HIGH_MAX_CYCLES (F_CPU / 1000000u * 50u)
#define HX_SCK_MIN_CYCLES 4u  // 0.2 us rounds up to 4 cycles (0.25 us)

typedef struct {
  double t, v[N_PADS], hx;
} breakpoint_t;

static breakpoint_t *sched;
static size_t n_sched;

static avr_t *avr;
static avr_irq_t *dout_irq;
static FILE *events;
static FILE *tx_log;
static int pty_master = -1;
static int slave_open;
static int ever_opened;
static volatile sig_atomic_t stop_requested;

// cycles counted from the first start; avr->cycle restarts at... it does not (simavr keeps it)
static avr_cycle_count_t cycle_origin;
static uint64_t busy_cycles, busy_since_frame, frames, max_frame_busy, frame_busy_sum;
static uint64_t frames_measured, bytes_out, bytes_dropped, resets, hx_reads, hx_errors;
static int pending_reset;  // 1 open, 2 scheduled
static double reset_at_s = -1;
static int hx_absent;

// HX711 state
static int32_t hx_value;       // latched conversion
static int hx_ready;           // DOUT low
static int hx_pulses;          // pulses of the current read
static int hx_reading;         // a read started since the last conversion
static int32_t hx_read_value;
static avr_cycle_count_t hx_sck_rise, hx_sck_fall;
static int hx_sck;
static int hx_gain_pulses = 25;

static double now_s(void) { return (double)(avr->cycle - cycle_origin) / F_CPU; }

static double wall_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void load_schedule(const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) {
    fprintf(stderr, "fsr_harness: cannot read schedule %s: %s\n", path, strerror(errno));
    exit(2);
  }
  size_t cap = 1024;
  sched = malloc(cap * sizeof *sched);
  char line[512];
  while (fgets(line, sizeof line, f)) {
    if (line[0] == '#' || line[0] == '\n') continue;
    breakpoint_t b;
    if (sscanf(line, "%lf %lf %lf %lf %lf %lf %lf", &b.t, &b.v[0], &b.v[1], &b.v[2], &b.v[3],
               &b.v[4], &b.hx) != 7) {
      fprintf(stderr, "fsr_harness: %s: bad line (want t_s v0..v4 hx_raw): %s", path, line);
      exit(2);
    }
    if (n_sched && b.t <= sched[n_sched - 1].t) {
      fprintf(stderr, "fsr_harness: %s: times must increase (%g after %g)\n", path, b.t,
              sched[n_sched - 1].t);
      exit(2);
    }
    if (n_sched == cap) sched = realloc(sched, (cap *= 2) * sizeof *sched);
    sched[n_sched++] = b;
  }
  fclose(f);
  if (!n_sched) {
    fprintf(stderr, "fsr_harness: %s: no breakpoints\n", path);
    exit(2);
  }
}

// Value of column col (0..4 pads, 5 hx) at schedule time t; breakpoints are searched from the
// last hit (time only moves forward), so this is O(1) per call.
static double sched_at(double t, int col) {
  static size_t i;
  if (i >= n_sched || sched[i].t > t) i = 0;
  while (i + 1 < n_sched && sched[i + 1].t <= t) i++;
  const breakpoint_t *a = &sched[i];
  double va = col < N_PADS ? a->v[col] : a->hx;
  if (t <= a->t || i + 1 >= n_sched) return va;
  const breakpoint_t *b = &sched[i + 1];
  double vb = col < N_PADS ? b->v[col] : b->hx;
  return va + (vb - va) * (t - a->t) / (b->t - a->t);
}

static void event(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void event(const char *fmt, ...) {
  if (!events) return;
  va_list ap;
  va_start(ap, fmt);
  vfprintf(events, fmt, ap);
  va_end(ap);
}

static void hx_error(const char *what) {
  hx_errors++;
  event("E %llu %s\n", (unsigned long long)(avr->cycle - cycle_origin), what);
}

static void set_dout(int level) { avr_raise_irq(dout_irq, level ? 1 : 0); }

// ---------------------------------------------------------------------------- ADC ---

static void adc_trigger(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  union {
    avr_adc_mux_t mux;
    uint32_t v;
  } e = {.v = value};
  if (e.mux.kind != ADC_MUX_SINGLE || e.mux.src >= N_PADS) return;
  double v = sched_at(now_s(), (int)e.mux.src);
  if (v < 0) v = 0;
  if (v > 5.0) v = 5.0;
  uint32_t mv = (uint32_t)lround(v * 1000.0);
  avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + e.mux.src), mv);
  event("A %llu %u %u\n", (unsigned long long)(avr->cycle - cycle_origin), (unsigned)e.mux.src,
        mv);
}

// ------------------------------------------------------------------------- HX711 ---

static avr_cycle_count_t hx_convert(avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a;
  (void)param;
  if (hx_absent) return 0;
  if (hx_reading) {
    hx_reads++;
    event("R %llu %ld %d\n", (unsigned long long)(hx_sck_fall - cycle_origin),
          (long)hx_read_value, hx_pulses);
    if (hx_pulses < 25 || hx_pulses > 27) hx_error("read_with_wrong_pulse_count");
    else hx_gain_pulses = hx_pulses;
    hx_reading = 0;
  }
  if (hx_gain_pulses != 25) hx_error("gain_not_A128");
  // The converter integrates over its period: the mean of a linear ramp is its middle value.
  double raw = sched_at(now_s() - 0.5 * HX_PERIOD_CYCLES / (double)F_CPU, N_PADS);
  if (raw > 8388607.0) raw = 8388607.0;  // saturates at 0x7FFFFF / 0x800000 (datasheet)
  if (raw < -8388608.0) raw = -8388608.0;
  hx_value = (int32_t)lround(raw);
  hx_ready = 1;
  hx_pulses = 0;
  set_dout(0);
  event("H %llu %ld\n", (unsigned long long)(avr->cycle - cycle_origin), (long)hx_value);
  return when + HX_PERIOD_CYCLES;
}

static void hx_sck_changed(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  int level = value ? 1 : 0;
  if (level == hx_sck) return;
  hx_sck = level;
  avr_cycle_count_t c = avr->cycle;
  if (level) {  // rising edge: shift the next bit out
    if (hx_sck_fall && c - hx_sck_fall < HX_SCK_MIN_CYCLES) hx_error("sck_low_under_0.2us");
    hx_sck_rise = c;
    if (!hx_reading) {
      if (!hx_ready) {
        hx_error("read_before_dout_low");
        return;
      }
      hx_reading = 1;
      hx_read_value = hx_value;
    }
    hx_pulses++;
    if (hx_pulses <= 24) {
      set_dout((((uint32_t)hx_value) >> (24 - hx_pulses)) & 1u);
    } else {
      set_dout(1);  // 25th..27th pulse: DOUT back high until the next conversion
      hx_ready = 0;
    }
  } else {
    hx_sck_fall = c;
    uint64_t high = c - hx_sck_rise;
    if (high < HX_SCK_MIN_CYCLES) hx_error("sck_high_under_0.2us");
    if (high > HX_POWERDOWN_CYCLES) hx_error("sck_high_over_60us_power_down");
    else if (high > HX_SCK_HIGH_MAX_CYCLES) hx_error("sck_high_over_50us");
  }
}

// -------------------------------------------------------------------------- UART ---

static void uart_byte(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  uint8_t b = (uint8_t)value;
  bytes_out++;
  if (tx_log) fputc(b, tx_log);
  // --reset-at: the first frame after that time is cut in its middle (12 bytes sent).
  static unsigned in_frame;
  in_frame = b == 0 ? 0 : in_frame + 1;
  if (reset_at_s >= 0 && in_frame == 12 && now_s() >= reset_at_s) {
    reset_at_s = -1;
    pending_reset = 2;
  }
  if (slave_open) {
    ssize_t w = write(pty_master, &b, 1);
    if (w != 1) bytes_dropped++;
  }
  if (b == 0) {
    frames++;
    if (frames > 1) {  // the first delimiter is the boot one: no frame before it
      frames_measured++;
      frame_busy_sum += busy_since_frame;
      if (busy_since_frame > max_frame_busy) max_frame_busy = busy_since_frame;
    }
    event("F %llu %llu\n", (unsigned long long)(avr->cycle - cycle_origin),
          (unsigned long long)busy_since_frame);
    busy_since_frame = 0;
  }
}

// -------------------------------------------------------------------- pty, ticks ---

static void open_pty(const char *link) {
  int slave;
  char name[256];
  if (openpty(&pty_master, &slave, name, NULL, NULL) < 0) {
    perror("fsr_harness: openpty");
    exit(2);
  }
  struct termios t;
  tcgetattr(slave, &t);
  cfmakeraw(&t);  // no echo, no CR/LF translation before the host's own tcsetattr
  tcsetattr(slave, TCSANOW, &t);
  close(slave);  // from now on POLLHUP on the master says "nobody has the port open"
  fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
  if (link) {
    unlink(link);
    if (symlink(name, link) < 0) {
      perror("fsr_harness: symlink");
      exit(2);
    }
  }
  printf("pty %s\n", name);
  fflush(stdout);
}

// Returns 1 when the host has the port open. Drains what the host wrote (the sketch reads
// nothing).
static int poll_slave(void) {
  struct pollfd p = {.fd = pty_master, .events = POLLIN};
  if (poll(&p, 1, 0) < 0) return slave_open;
  if (p.revents & POLLIN) {
    char buf[256];
    while (read(pty_master, buf, sizeof buf) > 0) {
    }
  }
  return !(p.revents & POLLHUP);
}

static int wait_open, exit_on_close, realtime = 1;
static double run_seconds;
static double wall_origin, wall_held;

static avr_cycle_count_t tick(avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a;
  (void)param;
  int open_now = poll_slave();
  if (open_now && !slave_open) {
    ever_opened = 1;
    if (wait_open) pending_reset = 1;  // DTR: opening the port resets the Nano
  }
  slave_open = open_now;
  if (!open_now && ever_opened && exit_on_close) stop_requested = 1;
  double t = now_s();
  if (run_seconds > 0 && t >= run_seconds) stop_requested = 1;
  if (realtime) {
    double ahead = t - (wall_s() - wall_origin - wall_held);
    if (ahead > 0.002) {
      struct timespec ts = {0, (long)(ahead * 1e9)};
      nanosleep(&ts, NULL);
    }
  }
  return when + TICK_CYCLES;
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long) {
  (void)a;
  (void)how_long;  // pacing is done by tick()
}

static void arm_timers(int first) {
  // D2/D3 are also INT0/INT1. simavr emulates their low-level trigger by polling the pin every
  // cycle while it is low, enabled or not (SCK is low nearly always): 5x slower for nothing,
  // as the firmware never enables them. avr_reset turns the polling back on, so this is here.
  avr_extint_set_strict_lvl_trig(avr, EXTINT_IRQ_OUT_INT0, 0);
  avr_extint_set_strict_lvl_trig(avr, EXTINT_IRQ_OUT_INT1, 0);
  avr_cycle_timer_register(avr, TICK_CYCLES, tick, NULL);
  if (!hx_absent) {
    // The HX711 is its own chip: an AVR reset does not restart its conversions. Re-arm the
    // timer (avr_reset clears simavr's timers) at the next conversion of the running cadence.
    avr_cycle_count_t since = avr->cycle - cycle_origin;
    avr_cycle_count_t next = HX_SETTLE_CYCLES;
    if (!first && since >= HX_SETTLE_CYCLES)
      next = HX_SETTLE_CYCLES +
             ((since - HX_SETTLE_CYCLES) / HX_PERIOD_CYCLES + 1) * HX_PERIOD_CYCLES;
    avr_cycle_timer_register(avr, next - since, hx_convert, NULL);
  }
  // avr_reset zeroes PIND: put DOUT back where the HX711 holds it (twice: irqs are filtered).
  int level = hx_absent ? 1 : !hx_ready;
  set_dout(!level);
  set_dout(level);
}

static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

static void usage(void) {
  fprintf(stderr,
          "usage: fsr_harness --firmware ELF --schedule FILE [--seconds S] [--wait-open]\n"
          "       [--exit-on-close] [--reset-at S] [--hx-absent] [--fast] [--link PATH]\n"
          "       [--log-dir DIR] [--stats FILE]\n");
  exit(2);
}

int main(int argc, char **argv) {
  const char *fw = NULL, *schedule = NULL, *link = NULL, *log_dir = NULL, *stats = NULL;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
    if (!strcmp(a, "--firmware") && v) fw = argv[++i];
    else if (!strcmp(a, "--schedule") && v) schedule = argv[++i];
    else if (!strcmp(a, "--seconds") && v) run_seconds = atof(argv[++i]);
    else if (!strcmp(a, "--reset-at") && v) reset_at_s = atof(argv[++i]);
    else if (!strcmp(a, "--link") && v) link = argv[++i];
    else if (!strcmp(a, "--log-dir") && v) log_dir = argv[++i];
    else if (!strcmp(a, "--stats") && v) stats = argv[++i];
    else if (!strcmp(a, "--wait-open")) wait_open = 1;
    else if (!strcmp(a, "--exit-on-close")) exit_on_close = 1;
    else if (!strcmp(a, "--hx-absent")) hx_absent = 1;
    else if (!strcmp(a, "--fast")) realtime = 0;
    else usage();
  }
  if (!fw || !schedule) usage();
  load_schedule(schedule);

  elf_firmware_t f;
  memset(&f, 0, sizeof f);
  if (elf_read_firmware(fw, &f) != 0) {
    fprintf(stderr, "fsr_harness: cannot load firmware %s\n", fw);
    return 2;
  }
  avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) return 2;
  avr_init(avr);
  avr->log = LOG_ERROR;  // simavr traces (e.g. "Loaded N .text") would mix with our stdout
  avr->frequency = F_CPU;
  avr->vcc = avr->avcc = 5000;  // the Nano's 5 V rail, also the ADC reference (AVcc)
  avr->sleep = no_sleep;
  avr_load_firmware(avr, &f);
  avr->frequency = F_CPU;  // the ELF carries no .mmcu section: keep 16 MHz

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~AVR_UART_FLAG_STDIO;  // binary frames, not console lines
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          uart_byte, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_OUT_TRIGGER),
                          adc_trigger, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), IOPORT_IRQ_PIN3),
                          hx_sck_changed, NULL);
  dout_irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), IOPORT_IRQ_PIN2);

  if (log_dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s/events.tsv", log_dir);
    events = fopen(path, "w");
    snprintf(path, sizeof path, "%s/tx.bin", log_dir);
    tx_log = fopen(path, "wb");
    if (!events || !tx_log) {
      fprintf(stderr, "fsr_harness: cannot write in %s\n", log_dir);
      return 2;
    }
  }
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  signal(SIGPIPE, SIG_IGN);
  open_pty(link);

  if (wait_open) {  // the chip is held in reset until the host opens the port
    while (!stop_requested && !poll_slave()) usleep(1000);
    slave_open = ever_opened = 1;
  }
  wall_origin = wall_s();
  double wall_start = wall_origin;
  cycle_origin = avr->cycle;
  arm_timers(1);

  while (!stop_requested) {
    int was_running = avr->state == cpu_Running;
    avr_cycle_count_t c0 = avr->cycle;
    int state = avr_run(avr);
    if (was_running) {
      // A SLEEP instruction takes 1 cycle; simavr then skips to the next timer in the same call.
      avr_cycle_count_t used = state == cpu_Sleeping ? 1 : avr->cycle - c0;
      busy_cycles += used;
      busy_since_frame += used;
    }
    if (state == cpu_Done || state == cpu_Crashed) {
      fprintf(stderr, "fsr_harness: the firmware stopped (state %d) at %.6f s\n", state,
              now_s());
      break;
    }
    if (pending_reset) {
      event("X %llu %s\n", (unsigned long long)(avr->cycle - cycle_origin),
            pending_reset == 1 ? "open" : "scheduled");
      pending_reset = 0;
      resets++;
      avr_cycle_count_t keep = avr->cycle;  // avr_reset leaves the cycle counter alone
      avr_reset(avr);
      avr->cycle = keep;
      arm_timers(0);
    }
  }

  double sim_s = now_s();
  double wall = wall_s() - wall_start;
  if (events) fclose(events);
  if (tx_log) fclose(tx_log);
  if (stats) {
    FILE *s = fopen(stats, "w");
    if (s) {
      fprintf(s, "sim_seconds %.6f\n", sim_s);
      fprintf(s, "wall_seconds %.6f\n", wall);
      fprintf(s, "cycles %llu\n", (unsigned long long)(avr->cycle - cycle_origin));
      fprintf(s, "busy_cycles %llu\n", (unsigned long long)busy_cycles);
      fprintf(s, "frames %llu\n", (unsigned long long)frames);
      fprintf(s, "frames_measured %llu\n", (unsigned long long)frames_measured);
      fprintf(s, "frame_busy_mean %.1f\n",
              frames_measured ? (double)frame_busy_sum / frames_measured : 0.0);
      fprintf(s, "frame_busy_max %llu\n", (unsigned long long)max_frame_busy);
      fprintf(s, "bytes_out %llu\n", (unsigned long long)bytes_out);
      fprintf(s, "bytes_dropped %llu\n", (unsigned long long)bytes_dropped);
      fprintf(s, "resets %llu\n", (unsigned long long)resets);
      fprintf(s, "hx_reads %llu\n", (unsigned long long)hx_reads);
      fprintf(s, "hx_errors %llu\n", (unsigned long long)hx_errors);
      fclose(s);
    }
  }
  if (link) unlink(link);
  return 0;
}
