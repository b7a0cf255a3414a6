// The lower computer's view of the emulated Dynamixel bus: the firmware core's DxlBus writes instruction
// bytes here exactly as it writes them to Serial3 on the board. Each write blocks for the time the bytes
// take on the wire at the bus baud, and a servo's status packet becomes readable only after its Return Delay
// Time and its own wire time, so latency measured through the emulator is the latency of a real bus.
#pragma once

#include <cstdint>
#include <vector>

#include "dxl_protocol1.hpp"
#include "hal.hpp"
#include "servo_emu.hpp"

namespace pp::emu {

class EmuBusStream : public ByteStream {
 public:
  // realtime = false: no wire time at all (the fuzz targets, which want throughput, not timing)
  EmuBusStream(ServoBus& servos, uint32_t baud, bool realtime = true)
      : servos_(servos), baud_(baud), realtime_(realtime) {}
  int available() override;
  int read() override;
  size_t write(const uint8_t* data, size_t len) override;
  void flush() override {}
  uint64_t bytes_on_wire() const { return wire_bytes_; }

 private:
  ServoBus& servos_;
  uint32_t baud_;
  dxl::Parser parser_;
  std::vector<uint8_t> rx_;
  size_t rx_pos_ = 0;
  uint64_t ready_at_us_ = 0;  // replies are readable from this time on
  uint64_t wire_bytes_ = 0;
  bool awaiting_ = false;
  bool realtime_ = true;
};

class MonotonicClock : public Clock {
 public:
  uint32_t millis() override { return static_cast<uint32_t>(now_us() / 1000ull); }
  uint32_t micros() override { return static_cast<uint32_t>(now_us()); }
};

}  // namespace pp::emu
