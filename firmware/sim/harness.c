/*
 * The real firmware in the loop: runs a sketch's build (.elf or .hex) on a simulated
 * ATmega328P at 16 MHz (simavr) and plays the sensors wired to it.
 *
 *   harness [--fast] [--events] [--sonar TRIG:ECHO]... [--ir] FIRMWARE
 *
 * --sonar TRIG:ECHO  an HC-SR04 on those Arduino pins (D0-D13 as 0-13), one per option,
 *                    in sensor order. It raises ECHO ECHO_DELAY_US after TRIG falls (after
 *                    a TRIG pulse of at least TRIG_MIN_US) and holds it distance x 58 us;
 *                    with nothing in range (or farther than it waits for) it holds it
 *                    NO_ECHO_US, its own timeout; while it is busy with a ping it
 *                    ignores TRIG; a dead module never raises it.
 * --ir               a Sharp GP2Y0A21 on A0: the voltage of d = 27.7 * V^-1.15 (the
 *                    sketch's curve), IR_NONE_MV (below its IR_MIN_VOLTS) for nothing in
 *                    range, 0 V when dead. It comes after the sonars in the sensor order.
 * --fast             as fast as the host can; by default the simulation keeps to the
 *                    wall clock, as the board would.
 * --events           print each TRIG and ECHO edge, each line the sketch prints, each byte
 *                    its UART receives and each change of distances, with its simulated
 *                    time in microseconds.
 *
 * The UART is on a pseudo-terminal; the first line on stdout is "pty PATH". Each line on
 * stdin sets what every sensor sees from then on, one value per sensor separated by
 * commas: a distance in cm, "none" (nothing in range) or "dead" (unplugged); an empty
 * line changes nothing. With --events each is answered by "set TIME LINE". The
 * simulation ends when stdin closes.
 *
 * Events (with --events), one per line:
 *   trig TIME SENSOR 0|1   echo TIME SENSOR 0|1   line TIME TEXT   rx TIME BYTE   set TIME LINE
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <avr_adc.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_hex.h>
#include <sim_time.h>

#define FREQUENCY 16000000
#define MAX_SONARS 4
#define ECHO_DELAY_US 250    /* the module's 8-cycle 40 kHz burst, then ECHO rises */
#define US_PER_CM 58.0       /* the round trip at 343 m/s */
#define NO_ECHO_US 38000     /* nothing came back: the module's own timeout */
#define TRIG_MIN_US 10       /* the shortest TRIG pulse the module answers */
#define IR_K 27.7            /* firmware/hcsr04_ir: d = IR_K * V^IR_P */
#define IR_P (-1.15)
#define IR_NONE_MV 250       /* a GP2Y0A21 with nothing in range: below IR_MIN_VOLTS */
#define VCC_MV 5000          /* the UNO's AVCC, analogRead's DEFAULT reference */
#define POLL_US 1000         /* stdin and the pty are read every millisecond (simulated) */
#define LATE_NS 100000000LL  /* behind the wall clock by more: let the lost time go */

enum state { SEEN, NOTHING, DEAD };

struct sensor {
    enum state state;
    double cm;
};

struct sonar {
    int index;
    avr_irq_t *trig, *echo;
    int trig_level, busy;
    avr_cycle_count_t trig_rose;
    struct sensor seen;
};

static avr_t *avr;
static struct sonar sonars[MAX_SONARS];
static int n_sonars, has_ir, events, fast;
static struct sensor ir_seen = {NOTHING, 0};
static avr_irq_t *uart_in, *adc0;
static int master = -1, xon;
static unsigned char rx[4096];
static size_t rx_len;
static char tx_line[256];
static size_t tx_len;
static char in_line[512];
static size_t in_len;

static double now_us(void) {
    return avr_cycles_to_nsec(avr, avr->cycle) / 1000.0;
}

static void event(const char *kind, const char *format, ...) {
    if (!events)
        return;
    va_list args;
    va_start(args, format);
    printf("%s %.3f ", kind, now_us());
    vprintf(format, args);
    putchar('\n');
    va_end(args);
}

static void fail(const char *format, ...) {
    va_list args;
    va_start(args, format);
    fputs("harness: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(2);
}

/* simavr's messages go to stderr: stdout carries only the pty's path and the events. */
static void to_stderr(avr_t *a, const int level, const char *format, va_list args) {
    (void)a;
    if (level <= LOG_WARNING)
        vfprintf(stderr, format, args);
}

static avr_cycle_count_t echo_falls(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)a, (void)when;
    struct sonar *s = param;
    avr_raise_irq(s->echo, 0);
    s->busy = 0;
    event("echo", "%d 0", s->index);
    return 0;
}

static avr_cycle_count_t echo_rises(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)when;
    struct sonar *s = param;
    /* an echo later than the module waits for is no echo */
    double width_us = s->seen.state == SEEN ? s->seen.cm * US_PER_CM : NO_ECHO_US;
    if (width_us > NO_ECHO_US)
        width_us = NO_ECHO_US;
    avr_raise_irq(s->echo, 1);
    event("echo", "%d 1", s->index);
    avr_cycle_timer_register(a, avr_usec_to_cycles(a, (uint32_t)(width_us + 0.5)), echo_falls, s);
    return 0;
}

/* A TRIG pin changed (or its port was written: only edges count). The distance is the
 * one seen when TRIG falls, when the module sends its burst. */
static void trig_changed(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct sonar *s = param;
    int level = value & 1;
    if (level == s->trig_level)
        return;
    s->trig_level = level;
    event("trig", "%d %d", s->index, level);
    if (level) {
        s->trig_rose = avr->cycle;
        return;
    }
    if (s->busy || s->seen.state == DEAD)
        return;
    if (avr->cycle - s->trig_rose < avr_usec_to_cycles(avr, TRIG_MIN_US))
        return;
    s->busy = 1;
    avr_cycle_timer_register_usec(avr, ECHO_DELAY_US, echo_rises, s);
}

static void set_ir(void) {
    uint32_t mv = 0;
    if (ir_seen.state == NOTHING)
        mv = IR_NONE_MV;
    else if (ir_seen.state == SEEN)
        mv = (uint32_t)(1000.0 * pow(ir_seen.cm / IR_K, 1.0 / IR_P) + 0.5);
    avr_raise_irq(adc0, mv > VCC_MV ? VCC_MV : mv);
}

/* One line of distances from the caller; a bad line is reported and changes nothing. */
static void apply(char *line) {
    int count = n_sonars + has_ir;
    struct sensor seen[MAX_SONARS + 1];
    int n = 0;
    if (line[0] == '\0') {
        event("set", "%s", line);
        return;
    }
    for (char *save = NULL, *token = strtok_r(line, ",", &save); token;
         token = strtok_r(NULL, ",", &save)) {
        char *end;
        if (n == count) {
            n++;
            break;
        }
        if (!strcmp(token, "none")) {
            seen[n++] = (struct sensor){NOTHING, 0};
        } else if (!strcmp(token, "dead")) {
            seen[n++] = (struct sensor){DEAD, 0};
        } else {
            double cm = strtod(token, &end);
            if (end == token || *end != '\0' || !(cm >= 0) || isinf(cm)) {
                fprintf(stderr, "harness: '%s' is not a distance in cm, none or dead\n", token);
                return;
            }
            seen[n++] = (struct sensor){SEEN, cm};
        }
    }
    if (n != count) {
        fprintf(stderr, "harness: expected %d values separated by commas\n", count);
        return;
    }
    char text[512] = "";
    for (int k = 0; k < count; k++) {
        char value[32];
        if (k < n_sonars)
            sonars[k].seen = seen[k];
        else
            ir_seen = seen[k];
        if (seen[k].state == SEEN)
            snprintf(value, sizeof value, "%s%g", k ? "," : "", seen[k].cm);
        else
            snprintf(value, sizeof value, "%s%s", k ? "," : "", seen[k].state == DEAD ? "dead" : "none");
        strncat(text, value, sizeof text - strlen(text) - 1);
    }
    if (has_ir)
        set_ir();
    event("set", "%s", text);
}

static void read_stdin(void) {
    char buffer[512];
    ssize_t got = read(STDIN_FILENO, buffer, sizeof buffer);
    if (got == 0) {
        avr_terminate(avr);
        exit(0);
    }
    for (ssize_t i = 0; i < got; i++) {
        if (buffer[i] == '\n') {
            in_line[in_len] = '\0';
            if (in_len && in_line[in_len - 1] == '\r')
                in_line[in_len - 1] = '\0';
            apply(in_line);
            in_len = 0;
        } else if (in_len < sizeof in_line - 1) {
            in_line[in_len++] = buffer[i];
        }
    }
}

/* Bytes from the pty go to the UART while its receive buffer has room (XON). */
static void feed_uart(void) {
    size_t sent = 0;
    while (xon && sent < rx_len) {
        event("rx", "%d", rx[sent]);
        avr_raise_irq(uart_in, rx[sent++]);
    }
    memmove(rx, rx + sent, rx_len - sent);
    rx_len -= sent;
}

static void uart_xon(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)value, (void)param;
    xon = 1;
    feed_uart();
}

static void uart_xoff(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    if (value)
        xon = 0;
}

/* A byte the sketch sent: to the pty (dropped when nobody reads it, as a USB serial
 * port drops it), and a whole line as an event. */
static void uart_out(avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    unsigned char byte = value & 0xff;
    if (write(master, &byte, 1) < 0 && errno != EAGAIN && errno != EIO)
        fail("writing the pty: %s", strerror(errno));
    if (byte == '\n') {
        if (tx_len && tx_line[tx_len - 1] == '\r')
            tx_len--;
        tx_line[tx_len] = '\0';
        event("line", "%s", tx_line);
        tx_len = 0;
    } else if (tx_len < sizeof tx_line - 1) {
        tx_line[tx_len++] = byte;
    }
}

static long long wall_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1000000000LL + t.tv_nsec;
}

/* Every POLL_US of simulated time: what the caller and the pty sent, and (unless
 * --fast) a sleep while the simulation is ahead of the wall clock. */
static long long started_ns;

static void poll_outside(void) {
    struct pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {master, POLLIN, 0}};
    fflush(stdout);
    if (poll(fds, 2, 0) > 0) {
        if (fds[0].revents & (POLLIN | POLLHUP))
            read_stdin();
        if ((fds[1].revents & POLLIN) && rx_len < sizeof rx) {
            ssize_t got = read(master, rx + rx_len, sizeof rx - rx_len);
            if (got > 0)
                rx_len += got;
        }
    }
    feed_uart();
    if (fast)
        return;
    long long ahead = (long long)avr_cycles_to_nsec(avr, avr->cycle) - (wall_ns() - started_ns);
    if (ahead > 0) {
        struct timespec pause = {ahead / 1000000000LL, ahead % 1000000000LL};
        nanosleep(&pause, NULL);
    } else if (ahead < -LATE_NS) {
        started_ns += -ahead - LATE_NS;
    }
}

static avr_irq_t *pin_irq(int pin) {
    char port = pin < 8 ? 'D' : 'B';
    if (pin < 0 || pin > 13)
        fail("pin %d is not one of the UNO's D0-D13", pin);
    return avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin < 8 ? pin : pin - 8);
}

static void load(const char *path) {
    size_t length = strlen(path);
    if (length > 4 && !strcmp(path + length - 4, ".hex")) {
        uint32_t size, base;
        uint8_t *code = read_ihex_file(path, &size, &base);
        if (!code)
            fail("cannot read %s", path);
        memcpy(avr->flash + base, code, size);
        free(code);
        avr->codeend = size;
        avr->pc = base;
    } else {
        elf_firmware_t firmware;
        memset(&firmware, 0, sizeof firmware);
        if (elf_read_firmware(path, &firmware))
            fail("cannot read %s", path);
        avr_load_firmware(avr, &firmware);
    }
}

static void open_pty(void) {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) || unlockpt(master))
        fail("cannot open a pseudo-terminal: %s", strerror(errno));
    /* the slave stays open here too, so that a client closing its port ends nothing */
    int slave = open(ptsname(master), O_RDWR | O_NOCTTY);
    struct termios raw;
    if (slave < 0 || tcgetattr(slave, &raw))
        fail("cannot open %s: %s", ptsname(master), strerror(errno));
    cfmakeraw(&raw);
    tcsetattr(slave, TCSANOW, &raw);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
}

int main(int argc, char *argv[]) {
    const char *firmware = NULL;
    int wiring[MAX_SONARS][2];
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--fast")) {
            fast = 1;
        } else if (!strcmp(argv[i], "--events")) {
            events = 1;
        } else if (!strcmp(argv[i], "--ir")) {
            has_ir = 1;
        } else if (!strcmp(argv[i], "--sonar") && i + 1 < argc) {
            if (n_sonars == MAX_SONARS)
                fail("at most %d sonars", MAX_SONARS);
            if (sscanf(argv[++i], "%d:%d", &wiring[n_sonars][0], &wiring[n_sonars][1]) != 2)
                fail("--sonar takes TRIG:ECHO, e.g. 9:10");
            n_sonars++;
        } else if (argv[i][0] != '-' && !firmware) {
            firmware = argv[i];
        } else {
            fail("usage: %s [--fast] [--events] [--sonar TRIG:ECHO]... [--ir] FIRMWARE", argv[0]);
        }
    }
    if (!firmware)
        fail("no firmware (.elf or .hex) given");

    avr_global_logger_set(to_stderr);
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr)
        fail("simavr has no atmega328p");
    avr_init(avr);
    avr->frequency = FREQUENCY;
    avr->vcc = avr->avcc = avr->aref = VCC_MV;
    load(firmware);
    avr->frequency = FREQUENCY;
    avr->log = LOG_WARNING;

    /* simavr polls INT0/INT1's pins (D2, D3) every cycle while they are low, in case a
     * low-level interrupt is enabled; the sketches enable none, and hcsr04_multi's
     * sensor 1 on D2/D3 made that poll a third of the simulation's speed */
    avr_extint_set_strict_lvl_trig(avr, 0, 0);
    avr_extint_set_strict_lvl_trig(avr, 1, 0);
    uint32_t flags = 0; /* no console echo of the UART, no sleeping in its polls */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            uart_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            uart_xoff, NULL);
    for (int k = 0; k < n_sonars; k++) {
        struct sonar *s = &sonars[k];
        s->index = k + 1;
        s->seen = (struct sensor){NOTHING, 0};
        s->trig = pin_irq(wiring[k][0]);
        s->echo = pin_irq(wiring[k][1]);
        avr_irq_register_notify(s->trig, trig_changed, s);
    }
    if (has_ir) {
        adc0 = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0);
        set_ir();
    }
    open_pty();
    printf("pty %s\n", ptsname(master));
    fflush(stdout);

    started_ns = wall_ns();
    avr_cycle_count_t next_poll = 0, poll_cycles = avr_usec_to_cycles(avr, POLL_US);
    for (;;) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed)
            fail("the sketch stopped (simavr state %d) at %.3f us", state, now_us());
        if (avr->cycle >= next_poll) {
            next_poll = avr->cycle + poll_cycles;
            poll_outside();
        }
    }
}
