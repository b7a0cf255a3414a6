// A minimal Arduino API for the host build: just enough of what the OpenCM 9.04 sketch uses that it
// compiles on every `make test` and cannot rot. Not an emulator: the emulator runs the core directly.
// Every declaration here exists with the same signature in the OpenCM 9.04 board package's cores/arduino
// and variants/OpenCM904 (tests/test_firmware_shim.py compiles a check of each against the real headers).
#pragma once

#include <cstddef>
#include <cstdint>

#define HIGH 0x1
#define LOW 0x0
#define INPUT 0x0
#define OUTPUT 0x1

uint32_t millis(void);
uint32_t micros(void);
void delay(uint32_t dwMs);
void pinMode(uint32_t dwPin, uint32_t dwMode);
void digitalWrite(uint32_t dwPin, uint32_t dwVal);

class Print {
 public:
  virtual size_t write(uint8_t) = 0;
  virtual size_t write(const uint8_t* buffer, size_t size) {
    (void)buffer;
    return size;
  }
};

class Stream : public Print {
 public:
  virtual int available() = 0;
  virtual int read() = 0;
  virtual int peek() = 0;
  virtual void flush() = 0;
};

// Inert ports: nothing arrives, everything written is accepted.
class HardwareSerial : public Stream {
 public:
  virtual void begin(unsigned long) {}
  int available() override { return 0; }
  int read() override { return -1; }
  int peek() override { return -1; }
  void flush() override {}
  size_t write(uint8_t) override { return 1; }
  using Print::write;
};

class UARTClass : public HardwareSerial {};

class USBSerial : public Stream {
 public:
  void begin(uint32_t baud_count) { (void)baud_count; }
  int available() override { return 0; }
  int read() override { return -1; }
  int peek() override { return -1; }
  void flush() override {}
  size_t write(uint8_t) override { return 1; }
  size_t write(const uint8_t* buffer, size_t size) override {
    (void)buffer;
    return size;
  }
};

extern USBSerial Serial;   // USB CDC to the host
extern UARTClass Serial3;  // the OpenCM 485 EXP bus
