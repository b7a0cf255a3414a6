// Protocol 1.0 bus master over a half-duplex UART (the OpenCM 485 EXP's Serial3 on the board, the emulated
// bus on the host). Blocking calls with a timeout derived from the baud rate, as Dynamixel2Arduino does.
#pragma once

#include <cstdint>

#include "dxl_protocol1.hpp"
#include "hal.hpp"

namespace pp {

enum class BusResult : uint8_t { kOk, kTimeout, kBadChecksum, kWrongId, kBadReply, kBadRequest };

class DxlBus {
 public:
  // dir may be null where the port handler drives the direction pin itself (Dynamixel2Arduino).
  DxlBus(ByteStream& port, Clock& clock, DigitalOut* dir, uint32_t baud);

  BusResult ping(uint8_t id, uint16_t* model_number, uint8_t* error);
  BusResult read(uint8_t id, uint8_t address, uint8_t len, uint8_t* out, uint8_t* error);
  BusResult write(uint8_t id, uint8_t address, const uint8_t* data, uint8_t len, uint8_t* error);
  BusResult write16(uint8_t id, uint8_t address, uint16_t value, uint8_t* error);
  BusResult write8(uint8_t id, uint8_t address, uint8_t value, uint8_t* error);
  // Broadcast, no status packet (e-manual: SYNC_WRITE never answers).
  BusResult sync_write(uint8_t address, uint8_t len, const uint8_t* ids, const uint8_t* data, uint8_t count);

  uint32_t baud() const { return baud_; }
  uint32_t timeouts() const { return timeouts_; }
  uint32_t bad_replies() const { return bad_replies_; }

 private:
  void send(const uint8_t* data, size_t len);
  BusResult receive(uint8_t id, uint8_t expect_params, dxl::Packet* out);
  uint32_t byte_time_us() const { return (10000000u + baud_ - 1) / baud_; }

  ByteStream& port_;
  Clock& clock_;
  DigitalOut* dir_;
  uint32_t baud_;
  dxl::Parser parser_;
  uint8_t tx_[dxl::packet_size(dxl::kMaxParams)];
  uint32_t timeouts_ = 0;
  uint32_t bad_replies_ = 0;
};

}  // namespace pp
