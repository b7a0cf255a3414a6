// Host stand-in for the parts of ROBOTIS' Dynamixel2Arduino the sketch uses: the port handler seam (the
// global DXLPortHandler of utility/port_handler.h and DYNAMIXEL::SerialPortHandler) and the master's
// constructor, begin, setPortProtocolVersion and getPort. Same signatures as the real library
// (tests/test_firmware_shim.py checks each one against its headers).
#pragma once

#include "Arduino.h"

class DXLPortHandler {
 public:
  virtual void begin() = 0;
  virtual void end() = 0;
  virtual int available(void) = 0;
  virtual int read() = 0;
  virtual size_t write(uint8_t) = 0;
  virtual size_t write(uint8_t* buf, size_t len) = 0;
};

namespace DYNAMIXEL {

class SerialPortHandler : public DXLPortHandler {
 public:
  SerialPortHandler(HardwareSerial& port, const int dir_pin = -1) : port_(port), dir_pin_(dir_pin) {}
  void begin() override { begin(baud_); }
  void end() override {}
  virtual void begin(unsigned long baud) {
    baud_ = baud;
    port_.begin(baud);
  }
  virtual unsigned long getBaud() const { return baud_; }
  int available(void) override { return port_.available(); }
  int read() override { return port_.read(); }
  size_t write(uint8_t c) override { return write(&c, 1); }
  size_t write(uint8_t* buf, size_t len) override {
    // The real handler raises the 485 direction pin, writes, flushes, lowers it.
    if (dir_pin_ >= 0) digitalWrite(static_cast<uint32_t>(dir_pin_), HIGH);
    const size_t n = port_.write(buf, len);
    port_.flush();
    if (dir_pin_ >= 0) digitalWrite(static_cast<uint32_t>(dir_pin_), LOW);
    return n;
  }

 private:
  HardwareSerial& port_;
  const int dir_pin_;
  unsigned long baud_ = 57600;
};

class Master {
 public:
  bool setPortProtocolVersion(float version) { return version == 1.0f || version == 2.0f; }
  DXLPortHandler* getPort() const { return port_; }

 protected:
  DXLPortHandler* port_ = nullptr;
};

}  // namespace DYNAMIXEL

class Dynamixel2Arduino : public DYNAMIXEL::Master {
 public:
  Dynamixel2Arduino(HardwareSerial& port, int dir_pin = -1) : handler_(port, dir_pin) { port_ = &handler_; }
  void begin(unsigned long baud = 57600) { handler_.begin(baud); }

 private:
  DYNAMIXEL::SerialPortHandler handler_;
};
