// The frictionlab rig firmware for an Arduino Uno (ATmega328P, 16 MHz): the board layer.
//
// Everything the protocol needs is in the portable core (firmware/core); this file only
// counts the quadrature encoder on interrupts, drives PWM + direction to an H-bridge, reads
// the e-stop input and runs the sample clock. Pin-out and wiring: firmware/README.md.
#include "rig_board.h"
#include "rig_core.h"

// -- pin-out ----------------------------------------------------------------------------
const uint8_t PIN_ENCODER_A = 2;    // INT0, encoder channel A
const uint8_t PIN_ENCODER_B = 3;    // INT1, encoder channel B
const uint8_t PIN_ESTOP = 4;        // e-stop NC contact to GND; input pull-up: HIGH = stop
const uint8_t PIN_ENABLE = 7;       // H-bridge enable, HIGH = on
const uint8_t PIN_DIRECTION = 8;    // H-bridge direction, HIGH = forward (positive volts)
const uint8_t PIN_PWM = 9;          // OC1A, 10-bit phase-correct PWM at 7.8 kHz

// -- the rig's constants (the handshake reports them) -------------------------------------
const int32_t COUNTS_PER_REV = 8000;    // a 2000-line encoder, x4 decoding
const int32_t PERIOD_US = 4000;         // the sample period
const int32_t VMAX_UV = 10000000;       // full PWM = the bridge supply, 10 V here
const long BAUD = 115200;
const uint16_t PWM_TOP = 1023;

static rig_core core;
static volatile int32_t encoder_count;
static volatile uint8_t encoder_state;
static int32_t encoder_zero;
static uint32_t next_tick;

// x4 quadrature decoding: index (previous AB << 2 | current AB) -> step
static const int8_t QUADRATURE[16] = {0, -1, 1, 0, 1, 0, 0, -1, -1, 0, 0, 1, 0, 1, -1, 0};

static void encoder_edge()
{
    uint8_t ab = (PIND >> 2) & 3;           // pins 2 and 3 are PD2 and PD3
    encoder_count += QUADRATURE[(encoder_state << 2) | ab];
    encoder_state = ab;
}

void rig_board_send(const char *line, size_t n) { Serial.write((const uint8_t *)line, n); }

void rig_board_output(int32_t microvolts)
{
    uint32_t magnitude = microvolts < 0 ? (uint32_t)(-microvolts) : (uint32_t)microvolts;
    uint32_t duty = magnitude / (uint32_t)(VMAX_UV / PWM_TOP);
    if (duty > PWM_TOP)
        duty = PWM_TOP;
    if (microvolts == 0) {
        digitalWrite(PIN_ENABLE, LOW);      // 0 V: the bridge is disabled, not just at 0 %
        OCR1A = 0;
        return;
    }
    digitalWrite(PIN_DIRECTION, microvolts > 0 ? HIGH : LOW);
    OCR1A = (uint16_t)duty;
    digitalWrite(PIN_ENABLE, HIGH);
}

int32_t rig_board_encoder(void)
{
    noInterrupts();
    int32_t count = encoder_count;
    interrupts();
    return count - encoder_zero;
}

void rig_board_encoder_zero(void)
{
    noInterrupts();
    encoder_zero = encoder_count;
    interrupts();
}

int rig_board_estop(void) { return digitalRead(PIN_ESTOP) == HIGH; }

void setup()
{
    pinMode(PIN_ENABLE, OUTPUT);
    digitalWrite(PIN_ENABLE, LOW);
    pinMode(PIN_DIRECTION, OUTPUT);
    pinMode(PIN_PWM, OUTPUT);
    pinMode(PIN_ESTOP, INPUT_PULLUP);
    pinMode(PIN_ENCODER_A, INPUT_PULLUP);
    pinMode(PIN_ENCODER_B, INPUT_PULLUP);
    TCCR1A = _BV(COM1A1) | _BV(WGM11) | _BV(WGM10);   // phase-correct PWM, TOP = 1023
    TCCR1B = _BV(CS10);                                // no prescaler: 16 MHz / 2046
    OCR1A = 0;
    encoder_state = (PIND >> 2) & 3;
    attachInterrupt(digitalPinToInterrupt(PIN_ENCODER_A), encoder_edge, CHANGE);
    attachInterrupt(digitalPinToInterrupt(PIN_ENCODER_B), encoder_edge, CHANGE);
    Serial.begin(BAUD);
    rig_core_init(&core, COUNTS_PER_REV, PERIOD_US, VMAX_UV);
    next_tick = micros() + PERIOD_US;
}

void loop()
{
    while (Serial.available() > 0)
        rig_core_feed(&core, (char)Serial.read());
    if (core.rephase) {                     // a stream started: sample 0 was sent just now
        core.rephase = 0;
        next_tick = micros() + PERIOD_US;
    }
    rig_core_poll(&core);
    uint32_t late = micros() - next_tick;
    if ((int32_t)late >= 0) {
        uint32_t elapsed = 1 + late / PERIOD_US;    // > 1 after an overrun: lost ticks
        next_tick += elapsed * PERIOD_US;
        rig_core_tick(&core, elapsed);
    }
}
