// Host stand-in for the OpenCM 9.04 board package's Servo library (libraries/Servo/src/Servo.h): attach
// with pulse bounds, writeMicroseconds, readMicroseconds; same signatures (tests/test_firmware_shim.py).
#pragma once

#include <cstdint>

class Servo {
 public:
  uint8_t attach(int pin, int min, int max) {
    pin_ = pin;
    (void)min;
    (void)max;
    return 0;
  }
  void writeMicroseconds(int value) { us_ = value; }
  int readMicroseconds() { return us_; }

 private:
  int pin_ = -1;
  int us_ = 1500;
};
