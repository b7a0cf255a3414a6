// Host stand-in for the Arduino Servo library's API (attach with pulse bounds, writeMicroseconds).
#pragma once

class Servo {
 public:
  int attach(int pin, int min_us, int max_us) {
    pin_ = pin;
    (void)min_us;
    (void)max_us;
    return 0;
  }
  void writeMicroseconds(int us) { us_ = us; }
  int readMicroseconds() const { return us_; }

 private:
  int pin_ = -1;
  int us_ = 1500;
};
