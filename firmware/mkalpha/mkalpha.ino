/* mkalpha.ino: the MKalpha robot as an Arduino sketch (paper sections 2 and 4).
 *
 * Every MKALPHA_DECISION_PERIOD_MS the robot reads its IR sensors (bit k of
 * the percept number = sensor k, in the layout's order), asks the evolved
 * controller for a command and carries it out with the simulator's motion
 * primitives (mkalpha_motion.h): a forward step, a 10-20 degree turn in place,
 * or a back step; then the motors stop until the next period. Wiring,
 * polarity and timing are in mkalpha_config.h.
 *
 * mkalpha_controller.h is generated: `mkalpha export-c CONTROLLER.json -o
 * firmware/mkalpha` puts it next to this sketch for the Arduino IDE;
 * `make -C firmware` generates it under firmware/build/ and builds this
 * sketch and the plain-C firmware (../main.c) for the ATmega328P.
 */
#include "mkalpha_config.h"
#include "mkalpha_controller.h"
#include "mkalpha_motion.h"

#if MKALPHA_N_SENSORS > 8
#error "the sketch wires 8 sensors (a uint8_t percept); the controller wants more"
#endif

static const uint8_t kSensorPins[MKALPHA_N_SENSORS] = {
    MKALPHA_PIN_SENSOR0
#if MKALPHA_N_SENSORS > 1
    , MKALPHA_PIN_SENSOR1
#endif
#if MKALPHA_N_SENSORS > 2
    , MKALPHA_PIN_SENSOR2
#endif
#if MKALPHA_N_SENSORS > 3
    , MKALPHA_PIN_SENSOR3
#endif
#if MKALPHA_N_SENSORS > 4
    , MKALPHA_PIN_SENSOR4
#endif
#if MKALPHA_N_SENSORS > 5
    , MKALPHA_PIN_SENSOR5
#endif
#if MKALPHA_N_SENSORS > 6
    , MKALPHA_PIN_SENSOR6
#endif
#if MKALPHA_N_SENSORS > 7
    , MKALPHA_PIN_SENSOR7
#endif
};

static uint16_t turnRandom = MKALPHA_RANDOM_SEED;
static unsigned long periodStart;

/* The percept number: bit k is 1 when sensor k sees something. */
static uint8_t readPercepts() {
  uint8_t percepts = 0;
  for (uint8_t k = 0; k < MKALPHA_N_SENSORS; k++) {
    const int level = digitalRead(kSensorPins[k]);
    const bool seen = MKALPHA_SENSOR_ACTIVE_LOW ? (level == LOW) : (level == HIGH);
    if (seen) percepts |= (uint8_t)(1u << k);
  }
  return percepts;
}

/* Set the H-bridge inputs: lows first, then highs. */
static void drive(uint8_t wheels) {
  if (!(wheels & MKALPHA_WHEEL_LEFT_FWD)) digitalWrite(MKALPHA_PIN_LEFT_FWD, LOW);
  if (!(wheels & MKALPHA_WHEEL_LEFT_REV)) digitalWrite(MKALPHA_PIN_LEFT_REV, LOW);
  if (!(wheels & MKALPHA_WHEEL_RIGHT_FWD)) digitalWrite(MKALPHA_PIN_RIGHT_FWD, LOW);
  if (!(wheels & MKALPHA_WHEEL_RIGHT_REV)) digitalWrite(MKALPHA_PIN_RIGHT_REV, LOW);
  if (wheels & MKALPHA_WHEEL_LEFT_FWD) digitalWrite(MKALPHA_PIN_LEFT_FWD, HIGH);
  if (wheels & MKALPHA_WHEEL_LEFT_REV) digitalWrite(MKALPHA_PIN_LEFT_REV, HIGH);
  if (wheels & MKALPHA_WHEEL_RIGHT_FWD) digitalWrite(MKALPHA_PIN_RIGHT_FWD, HIGH);
  if (wheels & MKALPHA_WHEEL_RIGHT_REV) digitalWrite(MKALPHA_PIN_RIGHT_REV, HIGH);
}

void setup() {
  for (uint8_t k = 0; k < MKALPHA_N_SENSORS; k++) {
    pinMode(kSensorPins[k], MKALPHA_SENSOR_ACTIVE_LOW ? INPUT_PULLUP : INPUT);
  }
  drive(0);
  pinMode(MKALPHA_PIN_LEFT_FWD, OUTPUT);
  pinMode(MKALPHA_PIN_LEFT_REV, OUTPUT);
  pinMode(MKALPHA_PIN_RIGHT_FWD, OUTPUT);
  pinMode(MKALPHA_PIN_RIGHT_REV, OUTPUT);
  digitalWrite(MKALPHA_PIN_LEFT_ENABLE, HIGH);
  digitalWrite(MKALPHA_PIN_RIGHT_ENABLE, HIGH);
  pinMode(MKALPHA_PIN_LEFT_ENABLE, OUTPUT);
  pinMode(MKALPHA_PIN_RIGHT_ENABLE, OUTPUT);
  periodStart = millis();
}

/* One decision per period (paper section 4: each percept evaluation is a step). */
void loop() {
  const uint8_t command = mkalpha_decide(readPercepts());
  const uint16_t driveMs = mkalpha_action_ms(command, &turnRandom);
  drive(mkalpha_wheels(command));
  while (millis() - periodStart < driveMs) {
  }
  drive(0);
  periodStart += MKALPHA_DECISION_PERIOD_MS;
  while ((long)(millis() - periodStart) < 0) {
  }
}
