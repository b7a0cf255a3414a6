// The hardware seams of the lower computer. The core sees the board only through these small interfaces, so
// the same code runs on the OpenCM 9.04 (platform/opencm904) and inside the host emulator (emulator/).
#pragma once

#include <cstddef>
#include <cstdint>

namespace pp {

// A byte stream: USB CDC to the host, or the half-duplex Dynamixel UART.
class ByteStream {
 public:
  virtual ~ByteStream() = default;
  virtual int available() = 0;  // bytes ready to read now
  virtual int read() = 0;       // next byte, or -1 when none
  virtual size_t write(const uint8_t* data, size_t len) = 0;
  virtual void flush() {}  // returns once every written byte has left the wire
};

// A monotonic clock. Wraps like Arduino's millis()/micros(); compare with unsigned subtraction.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual uint32_t millis() = 0;
  virtual uint32_t micros() = 0;
};

// A digital output: the knife MOSFET gate (NTR4503N), the 485 direction pin.
class DigitalOut {
 public:
  virtual ~DigitalOut() = default;
  virtual void write(bool high) = 0;
};

// A hobby-servo PWM output (LDX-335MG: 0.5-2.5 ms pulses at 50 Hz, paper 2.1).
class PwmOut {
 public:
  virtual ~PwmOut() = default;
  virtual void pulse_us(uint16_t us) = 0;
};

}  // namespace pp
