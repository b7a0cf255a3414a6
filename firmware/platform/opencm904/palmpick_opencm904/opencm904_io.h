// The OpenCM 9.04's hardware behind the core's interfaces (core/hal.hpp).
#pragma once

#include <Arduino.h>
#include <Dynamixel2Arduino.h>
#include <Servo.h>

#include "src/palmpick/hal.hpp"

namespace pp::board {

// USB CDC (`Serial`) to the host.
class UsbStream : public ByteStream {
 public:
  explicit UsbStream(USBSerial& s) : s_(s) {}
  int available() override { return s_.available(); }
  int read() override { return s_.read(); }
  size_t write(const uint8_t* data, size_t len) override { return s_.write(data, len); }

 private:
  USBSerial& s_;
};

// Dynamixel2Arduino's port handler (DYNAMIXEL::SerialPortHandler on Serial3) drives the 485 EXP's DIR pin
// itself on every write. Its base class DXLPortHandler is global (Dynamixel2Arduino utility/port_handler.h).
class DxlPortStream : public ByteStream {
 public:
  explicit DxlPortStream(DXLPortHandler& p) : p_(p) {}
  int available() override { return p_.available(); }
  int read() override { return p_.read(); }
  size_t write(const uint8_t* data, size_t len) override { return p_.write(const_cast<uint8_t*>(data), len); }

 private:
  DXLPortHandler& p_;
};

class ArduinoClock : public Clock {
 public:
  uint32_t millis() override { return ::millis(); }
  uint32_t micros() override { return ::micros(); }
};

class PinOut : public DigitalOut {
 public:
  explicit PinOut(int pin) : pin_(pin) {
    pinMode(pin_, OUTPUT);
    digitalWrite(pin_, LOW);
  }
  void write(bool high) override { digitalWrite(pin_, high ? HIGH : LOW); }

 private:
  int pin_;
};

// LDX-335MG hobby servo: 50 Hz, 0.5-2.5 ms (paper 2.1).
class ServoPwm : public PwmOut {
 public:
  explicit ServoPwm(int pin) : pin_(pin) {}
  void begin() { servo_.attach(pin_, 500, 2500); }
  void pulse_us(uint16_t us) override { servo_.writeMicroseconds(us); }

 private:
  int pin_;
  Servo servo_;
};

}  // namespace pp::board
