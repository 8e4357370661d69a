// avoidctl distance sensors: up to four HC-SR04s on an Arduino UNO, fired in turn.
//
// Wiring (sensor k = 1..4): VCC -> 5V, GND -> GND, TRIG -> TRIG_PINS[k-1],
// ECHO -> ECHO_PINS[k-1]: sensor 1 on D2/D3, 2 on D4/D5, 3 on D6/D7, 4 on D8/D9.
// Set SENSOR_COUNT to the number wired (1..4), here or with -DSENSOR_COUNT=N
// (firmware/build.sh -D SENSOR_COUNT=N).
//
// The sensors are pinged one after the other, PING_GAP_US apart, never together: an echo
// of one sensor's ping must not be heard by another (as NewPing's multi-sensor examples
// do it); and each sensor PING_PERIOD_US after its own last ping at the soonest, what an
// HC-SR04 needs, however few sensors there are. Each ping waits ECHO_TIMEOUT_US at most
// (450 cm), inside the gap.
//
// Serial: 115200 baud, one line per frame once every sensor has been pinged: one value
// per sensor, in sensor order, separated by commas, each the distance in cm with one
// decimal or "none" when no echo came back ("23.4,none,87.0") -- never 0, which would
// read as a hand touching the sensor. With one or two sensors a frame takes 60 ms
// (16.7 Hz), with three 90 ms (11 Hz), with four 120 ms.
//
// It streams frames by default. Send 'p' to get one frame at once (poll mode), 's' to
// stop streaming, 'r' to resume it.

#ifndef SENSOR_COUNT
#define SENSOR_COUNT 3
#endif
const uint8_t TRIG_PINS[4] = {2, 4, 6, 8};
const uint8_t ECHO_PINS[4] = {3, 5, 7, 9};
const unsigned long PING_GAP_US = 30000;     // between two pings, of any two sensors
const unsigned long PING_PERIOD_US = 60000;  // between two pings of one sensor
const unsigned long ECHO_TIMEOUT_US = 28000; // 450 cm: ~0.25 ms, then 26.1 ms of echo
const float US_PER_CM = 58.0;                // round trip at the speed of sound

bool streaming = true;
unsigned long lastPing = 0;              // of any sensor, micros()
unsigned long lastPingOf[SENSOR_COUNT];  // of each

void setup() {
  for (uint8_t k = 0; k < SENSOR_COUNT; k++) {
    pinMode(TRIG_PINS[k], OUTPUT);
    pinMode(ECHO_PINS[k], INPUT);
    digitalWrite(TRIG_PINS[k], LOW);
  }
  Serial.begin(115200);
}

// One measurement of sensor k, PING_GAP_US after the last ping of any sensor and
// PING_PERIOD_US after its own; the echo time in microseconds, or 0 for no echo. Timed
// with micros(): millis() steps by 2 now and then, and its 30 counts were at times
// 29.7 ms. The echo too (pulseInLong): pulseIn counts loop turns, and the Timer0
// interrupt that keeps millis() steals some of them, so it read ~0.6 % short.
unsigned long ping(uint8_t k) {
  while (micros() - lastPing < PING_GAP_US || micros() - lastPingOf[k] < PING_PERIOD_US) {
  }
  lastPing = lastPingOf[k] = micros();
  digitalWrite(TRIG_PINS[k], LOW);
  delayMicroseconds(2);
  digitalWrite(TRIG_PINS[k], HIGH);
  delayMicroseconds(10);
  digitalWrite(TRIG_PINS[k], LOW);
  return pulseInLong(ECHO_PINS[k], HIGH, ECHO_TIMEOUT_US);
}

// Every sensor in turn, then the frame's line (printed at the end, so that printing
// does not delay a ping).
void report() {
  unsigned long echo[4];
  for (uint8_t k = 0; k < SENSOR_COUNT; k++) {
    echo[k] = ping(k);
  }
  for (uint8_t k = 0; k < SENSOR_COUNT; k++) {
    if (k > 0) {
      Serial.print(',');
    }
    if (echo[k] == 0) {
      Serial.print("none");
    } else {
      Serial.print(echo[k] / US_PER_CM, 1);
    }
  }
  Serial.println();
}

void loop() {
  while (Serial.available() > 0) {
    char c = Serial.read();
    if (c == 'p') {
      report();
    } else if (c == 's') {
      streaming = false;
    } else if (c == 'r') {
      streaming = true;
    }
  }
  if (streaming) {
    report();
  }
}
