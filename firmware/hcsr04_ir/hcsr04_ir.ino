// avoidctl distance sensors: an HC-SR04 and a Sharp analog IR distance sensor
// (GP2Y0A21YK0F, 10-80 cm, or GP2Y0A02YK0F, 20-150 cm) on an Arduino UNO.
//
// Wiring: HC-SR04 VCC -> 5V, GND -> GND, TRIG -> D9, ECHO -> D10 (as firmware/hcsr04);
// Sharp red -> 5V, black -> GND, yellow (Vo) -> A0, with 10 uF across 5V and GND near the
// Sharp (it draws its current in bursts).
//
// The Sharp's output voltage falls with distance as a power law, d = IR_K * V^IR_P, past
// its nearest distance (closer than that the curve folds back: mount it so that nothing
// comes that close). IR_K and IR_P are the GP2Y0A21's datasheet curve; for a GP2Y0A02
// use 60.4 and -1.10, and for the best fit use the ones `avoidctl calibrate sensor --ir`
// prints for your sensor (from true distances and the volts this sketch prints after
// 'v'). A voltage below IR_MIN_VOLTS is nothing in range.
//
// Serial: 115200 baud, one line per frame: the HC-SR04's distance, a comma, the Sharp's,
// each in cm with one decimal or "none" ("23.4,25.1", "none,31.0") -- never 0.
// It streams a frame every PING_PERIOD_US by default. Send 'p' to get one frame at once
// (poll mode), 's' to stop streaming, 'r' to resume it; 'v' to print the Sharp's output
// in volts instead ("23.4,1.234", for calibration), 'd' to print its distance again.

const uint8_t TRIG_PIN = 9;
const uint8_t ECHO_PIN = 10;
const uint8_t IR_PIN = A0;
const unsigned long PING_PERIOD_US = 60000;  // the HC-SR04 needs >= 60 ms between pings
const unsigned long ECHO_TIMEOUT_US = 30000; // ~5 m round trip (the default is 1 s)
const float US_PER_CM = 58.0;                // round trip at the speed of sound
const float IR_K = 27.7;                     // d = IR_K * V^IR_P, in cm (GP2Y0A21)
const float IR_P = -1.15;
const float IR_MIN_VOLTS = 0.4;  // the GP2Y0A21's output at ~80 cm (GP2Y0A02: 0.45)
const uint8_t IR_SAMPLES = 8;    // its output steps every ~40 ms, with spikes: averaged

bool streaming = true;
bool voltsMode = false;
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

// The Sharp's output in volts, averaged over IR_SAMPLES readings.
float irVolts() {
  unsigned long sum = 0;
  for (uint8_t i = 0; i < IR_SAMPLES; i++) {
    sum += analogRead(IR_PIN);
  }
  return sum * (5.0 / 1023.0) / IR_SAMPLES;
}

void report() {
  // Never ping sooner than PING_PERIOD_US after the last one: a late echo of the
  // previous ping would be taken for this one. Timed in microseconds: millis() steps by
  // 2 now and then, and 60 of its counts were at times only 59.4 ms.
  while (micros() - lastPing < PING_PERIOD_US) {
  }
  lastPing = micros();
  unsigned long echo = ping();
  float volts = irVolts();
  if (echo == 0) {
    Serial.print("none");
  } else {
    Serial.print(echo / US_PER_CM, 1);
  }
  Serial.print(',');
  if (voltsMode) {
    Serial.println(volts, 3);
  } else if (volts < IR_MIN_VOLTS) {
    Serial.println("none");
  } else {
    Serial.println(IR_K * pow(volts, IR_P), 1);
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
    } else if (c == 'v') {
      voltsMode = true;
    } else if (c == 'd') {
      voltsMode = false;
    }
  }
  if (streaming && micros() - lastPing >= PING_PERIOD_US) {
    report();
  }
}
