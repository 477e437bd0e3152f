/* mkalpha_config.h: wiring and motion constants of the MKalpha firmware.
 *
 * Shared by the Arduino sketch (mkalpha.ino), the plain-C firmware (../main.c)
 * and the simavr test harness (../test/sim_harness.c). Every value can be
 * overridden with -D on the compiler command line (see ../Makefile).
 *
 * Paper section 2: an Arduino (ATmega328) with four digital infrared sensors
 * (range 2 to 10 cm) and two 5 V DC motors for in-place turns; section 4:
 * one decision per percept evaluation, 10 to 20 degree turns.
 */
#ifndef MKALPHA_CONFIG_H
#define MKALPHA_CONFIG_H

/* ---- sensors ---------------------------------------------------------
 * Arduino Uno digital pin of sensor k. Sensor k is bit k of the percept
 * number, in the layout's sensor order (ascending slot index, docs/design.md
 * "Angles"); with the paper's genome 101000010000010: sensor 0 at 0 deg
 * (ahead), 1 at 48 deg, 2 at 168 deg, 3 at 312 deg (counter-clockwise seen
 * from above). Only the first MKALPHA_N_SENSORS (from the controller
 * header) are read; sensors 4-7, for robots of more sensors (up to 8: the
 * percept is one uint8_t; docs/robots.md), are on A0-A3. */
#ifndef MKALPHA_PIN_SENSOR0
#define MKALPHA_PIN_SENSOR0 2   /* PD2 */
#endif
#ifndef MKALPHA_PIN_SENSOR1
#define MKALPHA_PIN_SENSOR1 3   /* PD3 */
#endif
#ifndef MKALPHA_PIN_SENSOR2
#define MKALPHA_PIN_SENSOR2 4   /* PD4 */
#endif
#ifndef MKALPHA_PIN_SENSOR3
#define MKALPHA_PIN_SENSOR3 5   /* PD5 */
#endif
#ifndef MKALPHA_PIN_SENSOR4
#define MKALPHA_PIN_SENSOR4 14  /* A0, PC0 */
#endif
#ifndef MKALPHA_PIN_SENSOR5
#define MKALPHA_PIN_SENSOR5 15  /* A1, PC1 */
#endif
#ifndef MKALPHA_PIN_SENSOR6
#define MKALPHA_PIN_SENSOR6 16  /* A2, PC2 */
#endif
#ifndef MKALPHA_PIN_SENSOR7
#define MKALPHA_PIN_SENSOR7 17  /* A3, PC3 */
#endif

/* Polarity. Most IR obstacle modules (comparator boards such as FC-51 or
 * TCRT5000 breakouts) pull their output LOW when they see something: 1 here.
 * Set 0 for sensors whose output goes HIGH on an obstacle. Active-low inputs
 * get the internal pull-up, so an unplugged sensor reads "nothing seen". */
#ifndef MKALPHA_SENSOR_ACTIVE_LOW
#define MKALPHA_SENSOR_ACTIVE_LOW 1
#endif

/* ---- motors through an H-bridge (L298N / L293D) ------------------------
 * Left motor: IN1 (forward) and IN2 (reverse); right motor: IN3 and IN4;
 * ENA/ENB are driven high (full speed; the simulator's steps have a fixed
 * length). Both direction pins low = motor off (coasting). */
#ifndef MKALPHA_PIN_LEFT_FWD
#define MKALPHA_PIN_LEFT_FWD 6     /* IN1, PD6 */
#endif
#ifndef MKALPHA_PIN_LEFT_REV
#define MKALPHA_PIN_LEFT_REV 7     /* IN2, PD7 */
#endif
#ifndef MKALPHA_PIN_RIGHT_FWD
#define MKALPHA_PIN_RIGHT_FWD 8    /* IN3, PB0 */
#endif
#ifndef MKALPHA_PIN_RIGHT_REV
#define MKALPHA_PIN_RIGHT_REV 9    /* IN4, PB1 */
#endif
#ifndef MKALPHA_PIN_LEFT_ENABLE
#define MKALPHA_PIN_LEFT_ENABLE 10   /* ENA, PB2 */
#endif
#ifndef MKALPHA_PIN_RIGHT_ENABLE
#define MKALPHA_PIN_RIGHT_ENABLE 11  /* ENB, PB3 */
#endif

/* ---- motion primitives: these mirror the simulator's settings -----------
 * Keep them equal to the simulator's defaults, the Python dataclass
 * TaskConfig in mkalpha_mj/sim/episode.py (each line names its field;
 * tests/test_firmware.py checks that they agree).
 * Commands: 0 forward step, 1 turn right, 2 turn left (in place, by an
 * angle drawn uniformly from [MIN, MAX] degrees at each decision), 3 back
 * step. One decision per period. */
#ifndef MKALPHA_DECISION_PERIOD_MS
#define MKALPHA_DECISION_PERIOD_MS 250  /* TaskConfig.decision_period_s = 0.25 */
#endif
#ifndef MKALPHA_STEP_MM
#define MKALPHA_STEP_MM 20              /* TaskConfig.step_m = 0.02 (forward and back) */
#endif
#ifndef MKALPHA_TURN_DEG_MIN
#define MKALPHA_TURN_DEG_MIN 10         /* TaskConfig.turn_deg_min = 10 */
#endif
#ifndef MKALPHA_TURN_DEG_MAX
#define MKALPHA_TURN_DEG_MAX 20         /* TaskConfig.turn_deg_max = 20 */
#endif

/* ---- calibration of the real robot -------------------------------------
 * Measure on the robot at full H-bridge drive: distance covered in one
 * second driving straight, and angle turned in one second spinning in place.
 * The step and turn times below follow from them. */
#ifndef MKALPHA_SPEED_MM_PER_S
#define MKALPHA_SPEED_MM_PER_S 400
#endif
#ifndef MKALPHA_SPIN_DEG_PER_S
#define MKALPHA_SPIN_DEG_PER_S 400
#endif

/* Seed of the firmware's turn-angle generator (16-bit xorshift, never 0). */
#ifndef MKALPHA_RANDOM_SEED
#define MKALPHA_RANDOM_SEED 0xACE1u
#endif

/* ---- derived ---------------------------------------------------------- */
#define MKALPHA_STEP_MS ((MKALPHA_STEP_MM * 1000L) / MKALPHA_SPEED_MM_PER_S)
#define MKALPHA_TURN_MS_MAX ((MKALPHA_TURN_DEG_MAX * 1000L) / MKALPHA_SPIN_DEG_PER_S)

#if MKALPHA_TURN_DEG_MIN < 1 || MKALPHA_TURN_DEG_MAX < MKALPHA_TURN_DEG_MIN
#error "need 1 <= MKALPHA_TURN_DEG_MIN <= MKALPHA_TURN_DEG_MAX"
#endif
#if MKALPHA_STEP_MS < 1 || MKALPHA_STEP_MS >= MKALPHA_DECISION_PERIOD_MS
#error "a step must take at least 1 ms and less than the decision period: check the calibration"
#endif
#if MKALPHA_TURN_MS_MAX >= MKALPHA_DECISION_PERIOD_MS
#error "the largest turn must take less than the decision period: check the calibration"
#endif
#if MKALPHA_RANDOM_SEED == 0
#error "MKALPHA_RANDOM_SEED must not be 0"
#endif

#endif /* MKALPHA_CONFIG_H */
