/* main.c: the MKalpha robot in plain C with direct register I/O (paper sections 2 and 4).
 *
 * The same behaviour as the Arduino sketch mkalpha/mkalpha.ino without the
 * Arduino core: every MKALPHA_DECISION_PERIOD_MS it reads the IR sensors
 * (bit k = sensor k, in layout order), asks the exported controller
 * (mkalpha_controller.h, `mkalpha export-c`) for a command, drives the two
 * motors through the H-bridge for one step or one 10-20 degree turn, then
 * stops them until the next period. Timer1 gives a 1 ms tick; the CPU idles
 * in sleep mode between ticks.
 *
 * Pins are Arduino Uno pin numbers (mkalpha/mkalpha_config.h): 0-7 are PD0-7,
 * 8-13 PB0-5, 14-19 (A0-A5) PC0-5. The register and bit of each pin are
 * compile-time constants, so every access is a single sbi/cbi/sbic.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <util/atomic.h>

#include "mkalpha/mkalpha_config.h"
#include "mkalpha_controller.h"
#include "mkalpha/mkalpha_motion.h"

#ifndef F_CPU
#error "F_CPU must be defined (16000000UL on an Arduino Uno)"
#endif
#if MKALPHA_N_SENSORS > 8
#error "the firmware wires 8 sensors (a uint8_t percept); the controller wants more"
#endif

/* Arduino Uno pin number -> AVR register and bit. */
#define MK_PINREG(pin) ((pin) < 8 ? &PIND : (pin) < 14 ? &PINB : &PINC)
#define MK_DDRREG(pin) ((pin) < 8 ? &DDRD : (pin) < 14 ? &DDRB : &DDRC)
#define MK_PORTREG(pin) ((pin) < 8 ? &PORTD : (pin) < 14 ? &PORTB : &PORTC)
#define MK_MASK(pin) ((uint8_t)(1u << ((pin) < 8 ? (pin) : (pin) < 14 ? (pin) - 8 : (pin) - 14)))
#define MK_HIGH(pin) (*MK_PORTREG(pin) |= MK_MASK(pin))
#define MK_LOW(pin) (*MK_PORTREG(pin) &= (uint8_t)~MK_MASK(pin))
#define MK_OUTPUT(pin) (*MK_DDRREG(pin) |= MK_MASK(pin))
#define MK_INPUT(pin) (*MK_DDRREG(pin) &= (uint8_t)~MK_MASK(pin))
#define MK_LEVEL(pin) ((*MK_PINREG(pin) & MK_MASK(pin)) != 0)
#if MKALPHA_SENSOR_ACTIVE_LOW
#define MK_SEES(pin) (!MK_LEVEL(pin))
#else
#define MK_SEES(pin) (MK_LEVEL(pin))
#endif

static volatile uint16_t mk_ticks; /* ms since start, wraps every 65.5 s */

ISR(TIMER1_COMPA_vect) { mk_ticks++; }

static uint16_t mk_now(void)
{
    uint16_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { t = mk_ticks; }
    return t;
}

/* Sleep until the tick count reaches `when` (wrap-safe; at most 1 ms late). */
static void mk_wait_until(uint16_t when)
{
    while ((uint16_t)(mk_now() - when) >= 0x8000u) {
        sleep_mode();
    }
}

static void mk_setup_sensor(void)
{
    /* inputs; pull-ups for active-low modules so a missing sensor reads "nothing" */
#define MK_SENSOR_PIN(pin) do { MK_INPUT(pin); \
        if (MKALPHA_SENSOR_ACTIVE_LOW) MK_HIGH(pin); else MK_LOW(pin); } while (0)
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR0);
#if MKALPHA_N_SENSORS > 1
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR1);
#endif
#if MKALPHA_N_SENSORS > 2
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR2);
#endif
#if MKALPHA_N_SENSORS > 3
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR3);
#endif
#if MKALPHA_N_SENSORS > 4
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR4);
#endif
#if MKALPHA_N_SENSORS > 5
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR5);
#endif
#if MKALPHA_N_SENSORS > 6
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR6);
#endif
#if MKALPHA_N_SENSORS > 7
    MK_SENSOR_PIN(MKALPHA_PIN_SENSOR7);
#endif
#undef MK_SENSOR_PIN
}

/* The percept number: bit k is 1 when sensor k sees something (paper section 4). */
static uint8_t mk_read_percepts(void)
{
    uint8_t p = 0;
    if (MK_SEES(MKALPHA_PIN_SENSOR0)) p |= 1u;
#if MKALPHA_N_SENSORS > 1
    if (MK_SEES(MKALPHA_PIN_SENSOR1)) p |= 2u;
#endif
#if MKALPHA_N_SENSORS > 2
    if (MK_SEES(MKALPHA_PIN_SENSOR2)) p |= 4u;
#endif
#if MKALPHA_N_SENSORS > 3
    if (MK_SEES(MKALPHA_PIN_SENSOR3)) p |= 8u;
#endif
#if MKALPHA_N_SENSORS > 4
    if (MK_SEES(MKALPHA_PIN_SENSOR4)) p |= 16u;
#endif
#if MKALPHA_N_SENSORS > 5
    if (MK_SEES(MKALPHA_PIN_SENSOR5)) p |= 32u;
#endif
#if MKALPHA_N_SENSORS > 6
    if (MK_SEES(MKALPHA_PIN_SENSOR6)) p |= 64u;
#endif
#if MKALPHA_N_SENSORS > 7
    if (MK_SEES(MKALPHA_PIN_SENSOR7)) p |= 128u;
#endif
    return p;
}

/* Set the H-bridge inputs: lows first, then highs (never both inputs of a motor high). */
static void mk_drive(uint8_t wheels)
{
    if (!(wheels & MKALPHA_WHEEL_LEFT_FWD)) MK_LOW(MKALPHA_PIN_LEFT_FWD);
    if (!(wheels & MKALPHA_WHEEL_LEFT_REV)) MK_LOW(MKALPHA_PIN_LEFT_REV);
    if (!(wheels & MKALPHA_WHEEL_RIGHT_FWD)) MK_LOW(MKALPHA_PIN_RIGHT_FWD);
    if (!(wheels & MKALPHA_WHEEL_RIGHT_REV)) MK_LOW(MKALPHA_PIN_RIGHT_REV);
    if (wheels & MKALPHA_WHEEL_LEFT_FWD) MK_HIGH(MKALPHA_PIN_LEFT_FWD);
    if (wheels & MKALPHA_WHEEL_LEFT_REV) MK_HIGH(MKALPHA_PIN_LEFT_REV);
    if (wheels & MKALPHA_WHEEL_RIGHT_FWD) MK_HIGH(MKALPHA_PIN_RIGHT_FWD);
    if (wheels & MKALPHA_WHEEL_RIGHT_REV) MK_HIGH(MKALPHA_PIN_RIGHT_REV);
}

int main(void)
{
    uint16_t rng = MKALPHA_RANDOM_SEED;
    uint16_t due;

    mk_setup_sensor();
    mk_drive(0);
    MK_OUTPUT(MKALPHA_PIN_LEFT_FWD);
    MK_OUTPUT(MKALPHA_PIN_LEFT_REV);
    MK_OUTPUT(MKALPHA_PIN_RIGHT_FWD);
    MK_OUTPUT(MKALPHA_PIN_RIGHT_REV);
    MK_HIGH(MKALPHA_PIN_LEFT_ENABLE);
    MK_HIGH(MKALPHA_PIN_RIGHT_ENABLE);
    MK_OUTPUT(MKALPHA_PIN_LEFT_ENABLE);
    MK_OUTPUT(MKALPHA_PIN_RIGHT_ENABLE);

    /* Timer1, CTC mode, clk/64: a compare match every 1 ms. */
    TCCR1A = 0;
    TCCR1B = (uint8_t)((1u << WGM12) | (1u << CS11) | (1u << CS10));
    OCR1A = (uint16_t)(F_CPU / 64u / 1000u - 1u);
    TIMSK1 = (uint8_t)(1u << OCIE1A);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();

    due = mk_now();
    for (;;) {
        const uint8_t percepts = mk_read_percepts();
        const uint8_t command = mkalpha_decide(percepts);
        const uint16_t drive_ms = mkalpha_action_ms(command, &rng);
        mk_drive(mkalpha_wheels(command));
        mk_wait_until((uint16_t)(due + drive_ms));
        mk_drive(0);
        due = (uint16_t)(due + MKALPHA_DECISION_PERIOD_MS);
        mk_wait_until(due);
    }
}
