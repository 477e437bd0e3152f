/* sim_harness.c: run MKalpha firmware in simavr and watch its pins or RAM (docs/decisions.md D15.3).
 *
 * Built for the host against libsimavr, with the firmware's own pin map
 * (-include mkalpha/mkalpha_config.h, see ../Makefile `harness`).
 *
 *   sim_harness robot FW.elf MAX_CYCLES P1 P2 ...
 *       Drives the sensor pins with each percept number in turn and reads the
 *       H-bridge pins. One line per percept:
 *         decision PERCEPT COMMAND START_CYCLE DRIVE_CYCLES
 *       (COMMAND decoded from the motor directions, 0 forward 1 right 2 left
 *       3 back; DRIVE_CYCLES how long the motors ran). The firmware's first
 *       decision, taken before the harness can be sure its pin levels were
 *       seen, is reported as "warmup" and not counted.
 *   sim_harness ram FW.elf MAX_CYCLES ADDR LEN
 *       Runs until the firmware stops (cli + sleep) and prints LEN bytes of
 *       data memory from ADDR (a data-space address, as avr-nm gives it less
 *       0x800000) as hex, then "cycles N".
 *
 * Every run is bounded by MAX_CYCLES; exit status 0 ok, 2 usage, 3 cycle limit
 * reached, 4 firmware crashed or stopped early, 5 invalid motor state.
 * The harness never sleeps in real time (simavr's sleep hook is replaced), so
 * an idle firmware costs no wall-clock time.
 */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_ioport.h"
#include "sim_avr.h"
#include "sim_elf.h"

#include "mkalpha/mkalpha_motion.h"

#define EXIT_USAGE 2
#define EXIT_LIMIT 3
#define EXIT_CRASH 4
#define EXIT_MOTOR 5

/* the settle time after a motor pin changes, before its state is read (about 125 us) */
#define SETTLE_CYCLES 2000u

typedef struct {
    char port;     /* 'B', 'C' or 'D' */
    uint8_t bit;
} pin_t;

/* Arduino Uno pin number -> port and bit (0-7 PD, 8-13 PB, 14-19 PC). */
static pin_t uno_pin(int pin)
{
    pin_t p;
    if (pin < 0 || pin > 19) {
        fprintf(stderr, "sim_harness: pin %d is not an Arduino Uno pin\n", pin);
        exit(EXIT_USAGE);
    }
    if (pin < 8) { p.port = 'D'; p.bit = (uint8_t)pin; }
    else if (pin < 14) { p.port = 'B'; p.bit = (uint8_t)(pin - 8); }
    else { p.port = 'C'; p.bit = (uint8_t)(pin - 14); }
    return p;
}

/* PORTx data-space addresses on the ATmega328P; DDRx is one below. */
static uint16_t port_addr(char port)
{
    return port == 'B' ? 0x25 : port == 'C' ? 0x28 : 0x2B;
}

static int out_level(avr_t *avr, pin_t p)
{
    const uint16_t a = port_addr(p.port);
    const int is_output = (avr->data[a - 1] >> p.bit) & 1;
    return is_output && ((avr->data[a] >> p.bit) & 1);
}

static void set_input(avr_t *avr, pin_t p, int level)
{
    avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(p.port), p.bit);
    avr_raise_irq(irq, (uint32_t)(level ? 1 : 0));
}

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    (void)how_long;
}

static unsigned long long max_cycles;

/* One instruction; stop the whole run on a crash, an early stop or the cycle limit. */
static void step(avr_t *avr)
{
    const int state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) {
        fprintf(stderr, "sim_harness: firmware stopped (%s) at cycle %llu\n",
                state == cpu_Done ? "done" : "crashed", (unsigned long long)avr->cycle);
        exit(EXIT_CRASH);
    }
    if (avr->cycle > max_cycles) {
        fprintf(stderr, "sim_harness: cycle limit %llu reached\n", max_cycles);
        exit(EXIT_LIMIT);
    }
}

static avr_t *load(const char *path)
{
    static elf_firmware_t fw;
    avr_t *avr;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(path, &fw) != 0) {
        fprintf(stderr, "sim_harness: cannot read %s\n", path);
        exit(EXIT_USAGE);
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "sim_harness: simavr has no atmega328p\n");
        exit(EXIT_USAGE);
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000u;
    avr->sleep = no_sleep;
    avr->gdb_port = 0;
    avr->log = 0;
    return avr;
}

static pin_t sensors[8]; /* all 8 are driven; the firmware reads its MKALPHA_N_SENSORS */
static pin_t motors[4]; /* left fwd, left rev, right fwd, right rev */
static pin_t enables[2];

static unsigned wheels_now(avr_t *avr)
{
    unsigned w = 0;
    if (out_level(avr, motors[0])) w |= MKALPHA_WHEEL_LEFT_FWD;
    if (out_level(avr, motors[1])) w |= MKALPHA_WHEEL_LEFT_REV;
    if (out_level(avr, motors[2])) w |= MKALPHA_WHEEL_RIGHT_FWD;
    if (out_level(avr, motors[3])) w |= MKALPHA_WHEEL_RIGHT_REV;
    return w;
}

static void drive_sensors(avr_t *avr, unsigned percept)
{
    for (unsigned k = 0; k < 8; k++) {
        const int seen = (percept >> k) & 1u;
        set_input(avr, sensors[k], MKALPHA_SENSOR_ACTIVE_LOW ? !seen : seen);
    }
}

/* Wait for the motors to start, let the pins settle, decode the command. */
static int next_decision(avr_t *avr, unsigned long long *start, unsigned long long *drive)
{
    unsigned w;
    int command = -1;
    avr_cycle_count_t settle;
    while (wheels_now(avr) == 0) step(avr);
    *start = avr->cycle;
    settle = avr->cycle + SETTLE_CYCLES;
    while (avr->cycle < settle) step(avr);
    w = wheels_now(avr);
    for (uint8_t c = 0; c < 4; c++) {
        if (mkalpha_wheels(c) == w) command = c;
    }
    if (command < 0 || !out_level(avr, enables[0]) || !out_level(avr, enables[1])) {
        fprintf(stderr, "sim_harness: invalid H-bridge state: inputs 0x%x, enables %d %d\n",
                w, out_level(avr, enables[0]), out_level(avr, enables[1]));
        exit(EXIT_MOTOR);
    }
    while (wheels_now(avr) == w) step(avr);
    *drive = avr->cycle - *start;
    settle = avr->cycle + SETTLE_CYCLES;
    while (avr->cycle < settle) step(avr);
    if (wheels_now(avr) != 0) {
        fprintf(stderr, "sim_harness: motors changed from 0x%x to 0x%x without stopping\n",
                w, wheels_now(avr));
        exit(EXIT_MOTOR);
    }
    return command;
}

static unsigned long long parse_number(const char *text, const char *what)
{
    char *end;
    unsigned long long v;
    errno = 0;
    v = strtoull(text, &end, 0);
    if (errno || *end || end == text) {
        fprintf(stderr, "sim_harness: bad %s %s\n", what, text);
        exit(EXIT_USAGE);
    }
    return v;
}

static int run_robot(avr_t *avr, int n, char **percepts)
{
    unsigned long long start, drive;
    int command;
    sensors[0] = uno_pin(MKALPHA_PIN_SENSOR0);
    sensors[1] = uno_pin(MKALPHA_PIN_SENSOR1);
    sensors[2] = uno_pin(MKALPHA_PIN_SENSOR2);
    sensors[3] = uno_pin(MKALPHA_PIN_SENSOR3);
    sensors[4] = uno_pin(MKALPHA_PIN_SENSOR4);
    sensors[5] = uno_pin(MKALPHA_PIN_SENSOR5);
    sensors[6] = uno_pin(MKALPHA_PIN_SENSOR6);
    sensors[7] = uno_pin(MKALPHA_PIN_SENSOR7);
    motors[0] = uno_pin(MKALPHA_PIN_LEFT_FWD);
    motors[1] = uno_pin(MKALPHA_PIN_LEFT_REV);
    motors[2] = uno_pin(MKALPHA_PIN_RIGHT_FWD);
    motors[3] = uno_pin(MKALPHA_PIN_RIGHT_REV);
    enables[0] = uno_pin(MKALPHA_PIN_LEFT_ENABLE);
    enables[1] = uno_pin(MKALPHA_PIN_RIGHT_ENABLE);

    drive_sensors(avr, 0);
    command = next_decision(avr, &start, &drive);
    printf("warmup %d %llu %llu\n", command, start, drive);
    for (int i = 0; i < n; i++) {
        const unsigned long long p = parse_number(percepts[i], "percept");
        if (p > 255) {
            fprintf(stderr, "sim_harness: percept %llu is outside 0..255\n", p);
            return EXIT_USAGE;
        }
        /* the motors just stopped: the period's idle part, before the next reading */
        drive_sensors(avr, (unsigned)p);
        command = next_decision(avr, &start, &drive);
        printf("decision %llu %d %llu %llu\n", p, command, start, drive);
    }
    return 0;
}

static int run_ram(avr_t *avr, unsigned long long addr, unsigned long long len)
{
    int state;
    if (addr + len > (unsigned long long)avr->ramend + 1u) {
        fprintf(stderr, "sim_harness: RAM range 0x%llx+%llu is outside the data space\n", addr, len);
        return EXIT_USAGE;
    }
    for (;;) {
        state = avr_run(avr);
        if (state == cpu_Done) break;
        if (state == cpu_Crashed) {
            fprintf(stderr, "sim_harness: firmware crashed at cycle %llu\n",
                    (unsigned long long)avr->cycle);
            return EXIT_CRASH;
        }
        if (avr->cycle > max_cycles) {
            fprintf(stderr, "sim_harness: cycle limit %llu reached\n", max_cycles);
            return EXIT_LIMIT;
        }
    }
    for (unsigned long long i = 0; i < len; i++) {
        printf("%02x%s", avr->data[addr + i], (i + 1) % 32 == 0 || i + 1 == len ? "\n" : "");
    }
    printf("cycles %llu\n", (unsigned long long)avr->cycle);
    return 0;
}

int main(int argc, char **argv)
{
    avr_t *avr;
    int rc;
    if (argc < 4 || (strcmp(argv[1], "robot") != 0 && strcmp(argv[1], "ram") != 0)
        || (strcmp(argv[1], "ram") == 0 && argc != 6)) {
        fprintf(stderr, "usage: sim_harness robot FW.elf MAX_CYCLES P1 P2 ...\n"
                        "       sim_harness ram FW.elf MAX_CYCLES ADDR LEN\n");
        return EXIT_USAGE;
    }
    max_cycles = parse_number(argv[3], "cycle limit");
    avr = load(argv[2]);
    if (strcmp(argv[1], "robot") == 0) {
        rc = run_robot(avr, argc - 4, argv + 4);
    } else {
        rc = run_ram(avr, parse_number(argv[4], "address"), parse_number(argv[5], "length"));
    }
    fflush(stdout);
    avr_terminate(avr);
    return rc;
}
