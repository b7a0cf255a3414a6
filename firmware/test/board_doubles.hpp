// Test doubles of the board's I/O (core/hal.hpp) and the line helpers the firmware tests share.
#pragma once

#include <cstdint>
#include <cstdio>
#include <deque>
#include <string>
#include <vector>

#include "bus_stream.hpp"
#include "crc16.hpp"
#include "hal.hpp"

namespace pp::test {

// The host's side of the link: bytes the test queues for the board, and what the board wrote back.
struct HostFifo : ByteStream {
  std::deque<uint8_t> in;
  std::string out;
  int available() override { return static_cast<int>(in.size()); }
  int read() override {
    if (in.empty()) return -1;
    const int c = in.front();
    in.pop_front();
    return c;
  }
  size_t write(const uint8_t* d, size_t n) override {
    out.append(reinterpret_cast<const char*>(d), n);
    return n;
  }
};

// The knife's MOSFET gate; with `bus` set it also keeps the bus bytes written at its last low (the stop's
// knife-first order is judged by that count).
struct Gate : DigitalOut {
  bool high = false;
  const emu::EmuBusStream* bus = nullptr;
  uint64_t bus_bytes_at_low = 0;
  void write(bool h) override {
    high = h;
    if (!h && bus) bus_bytes_at_low = bus->bytes_on_wire();
  }
};

// A PWM servo's pulse (the LDX-335MG twist and gripper).
struct Pwm : PwmOut {
  uint16_t us = 0;
  void pulse_us(uint16_t v) override { us = v; }
};

// A line body with its "*CRC" (docs/protocol.md, "Lines").
inline std::string with_crc(const std::string& body) {
  char tail[8];
  std::snprintf(tail, sizeof(tail), "*%04X",
                crc16_ccitt(reinterpret_cast<const uint8_t*>(body.data()), body.size()));
  return body + tail;
}

// A reply's space-separated tokens.
inline std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> t;
  size_t i = 0;
  while (i < s.size()) {
    size_t j = s.find(' ', i);
    if (j == std::string::npos) j = s.size();
    t.push_back(s.substr(i, j - i));
    i = j + 1;
  }
  return t;
}

}  // namespace pp::test
