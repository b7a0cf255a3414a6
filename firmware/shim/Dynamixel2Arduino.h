// Host stand-in for the parts of ROBOTIS' Dynamixel2Arduino the sketch uses: the port handler seam
// (DXLPortHandler: begin/available/read/write) and the master's begin/setPortProtocolVersion/getPort.
#pragma once

#include "Arduino.h"

namespace DYNAMIXEL {

class DXLPortHandler {
 public:
  virtual ~DXLPortHandler() = default;
  virtual void begin() {}
  virtual void end() {}
  virtual int available() = 0;
  virtual int read() = 0;
  virtual size_t write(uint8_t c) = 0;
  virtual size_t write(uint8_t* buf, size_t len) = 0;
};

class SerialPortHandler : public DXLPortHandler {
 public:
  SerialPortHandler(HardwareSerial& port, const int dir_pin = -1) : port_(port), dir_pin_(dir_pin) {}
  void begin(unsigned long baud) { port_.begin(baud); }
  int available() override { return port_.available(); }
  int read() override { return port_.read(); }
  size_t write(uint8_t c) override { return write(&c, 1); }
  size_t write(uint8_t* buf, size_t len) override {
    // The real handler raises the 485 direction pin, writes, flushes, lowers it.
    if (dir_pin_ >= 0) digitalWrite(dir_pin_, HIGH);
    const size_t n = port_.write(buf, len);
    port_.flush();
    if (dir_pin_ >= 0) digitalWrite(dir_pin_, LOW);
    return n;
  }

 private:
  HardwareSerial& port_;
  int dir_pin_;
};

}  // namespace DYNAMIXEL

class Dynamixel2Arduino {
 public:
  Dynamixel2Arduino(HardwareSerial& port, int dir_pin = -1) : handler_(port, dir_pin) {}
  void begin(unsigned long baud) { handler_.begin(baud); }
  bool setPortProtocolVersion(float version) { return version == 1.0f || version == 2.0f; }
  DYNAMIXEL::DXLPortHandler* getPort() { return &handler_; }

 private:
  DYNAMIXEL::SerialPortHandler handler_;
};
