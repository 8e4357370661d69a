// avoidctl distance sensor: an HC-SR04 on an Arduino UNO.
//
// Wiring: HC-SR04 VCC -> 5V, GND -> GND, TRIG -> D9, ECHO -> D10.
// Serial: 115200 baud, one line per reading: the distance in cm with one decimal
// ("23.4"), or "none" when no echo came back (nothing in range) -- never 0, which
// would read as a hand touching the sensor.
//
// It streams a reading every PING_PERIOD_US by default. Send 'p' to get one reading
// at once (poll mode), 's' to stop streaming, 'r' to resume it.

const uint8_t TRIG_PIN = 9;
const uint8_t ECHO_PIN = 10;
const unsigned long PING_PERIOD_US = 60000;  // the HC-SR04 needs >= 60 ms between pings
const unsigned long ECHO_TIMEOUT_US = 30000; // ~5 m round trip (the default is 1 s)
const float US_PER_CM = 58.0;                // round trip at the speed of sound

bool streaming = true;
unsigned long lastPing = 0;

void setup() {
  pinMode(TRIG_PIN, OUTPUT);
  pinMode(ECHO_PIN, INPUT);
  digitalWrite(TRIG_PIN, LOW);
  Serial.begin(115200);
}

// One measurement; returns the echo time in microseconds, or 0 for no echo. The echo is
// timed with micros() (pulseInLong): pulseIn counts loop turns, and the Timer0 interrupt
// that keeps millis() steals some of them, so it read every distance ~0.6 % short.
unsigned long ping() {
  digitalWrite(TRIG_PIN, LOW);
  delayMicroseconds(2);
  digitalWrite(TRIG_PIN, HIGH);
  delayMicroseconds(10);
  digitalWrite(TRIG_PIN, LOW);
  return pulseInLong(ECHO_PIN, HIGH, ECHO_TIMEOUT_US);
}

void report() {
  // Never ping sooner than PING_PERIOD_US after the last one: a late echo of the
  // previous ping would be taken for this one. Timed in microseconds: millis() steps by
  // 2 now and then, and 60 of its counts were at times only 59.4 ms.
  while (micros() - lastPing < PING_PERIOD_US) {
  }
  lastPing = micros();
  unsigned long echo = ping();
  if (echo == 0) {
    Serial.println("none");
  } else {
    Serial.println(echo / US_PER_CM, 1);
  }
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
  if (streaming && micros() - lastPing >= PING_PERIOD_US) {
    report();
  }
}
