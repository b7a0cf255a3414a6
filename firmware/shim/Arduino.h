// A minimal Arduino API for the host build: just enough of what the OpenCM 9.04 sketch uses that it
// compiles on every `make test` and cannot rot. Not an emulator: the emulator runs the core directly.
#pragma once

#include <cstddef>
#include <cstdint>

#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define INPUT 0

uint32_t millis();
uint32_t micros();
void delay(uint32_t ms);
void pinMode(int pin, int mode);
void digitalWrite(int pin, int value);

class Stream {
 public:
  virtual ~Stream() = default;
  virtual void begin(unsigned long baud) { (void)baud; }
  virtual int available() { return 0; }
  virtual int read() { return -1; }
  virtual size_t write(uint8_t b) {
    (void)b;
    return 1;
  }
  virtual size_t write(const uint8_t* buf, size_t len) {
    (void)buf;
    return len;
  }
  virtual void flush() {}
  explicit operator bool() const { return true; }
};

class HardwareSerial : public Stream {};
class USBSerial : public Stream {};

extern USBSerial Serial;        // USB CDC to the host
extern HardwareSerial Serial3;  // the OpenCM 485 EXP bus
