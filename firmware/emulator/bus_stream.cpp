#include "bus_stream.hpp"

namespace pp::emu {

int EmuBusStream::available() {
  if (rx_pos_ >= rx_.size()) {
    // Nothing will come (no servo answered): let the master's timeout run without spinning a host core.
    if (awaiting_ && realtime_) sleep_until_us(now_us() + 100);
    return 0;
  }
  awaiting_ = false;
  // A reply is on its way: it is readable once its last byte would have arrived.
  if (realtime_ && now_us() < ready_at_us_) sleep_until_us(ready_at_us_);
  return static_cast<int>(rx_.size() - rx_pos_);
}

int EmuBusStream::read() {
  if (rx_pos_ >= rx_.size() || (realtime_ && now_us() < ready_at_us_)) return -1;
  return rx_[rx_pos_++];
}

size_t EmuBusStream::write(const uint8_t* data, size_t len) {
  // The master transmits: the UART is busy for the bytes' wire time (blocking, like Serial3.flush()).
  const uint64_t start = now_us();
  const uint64_t tx_end = start + wire_us(len, baud_);
  wire_bytes_ += len;
  if (rx_pos_ >= rx_.size()) {
    rx_.clear();
    rx_pos_ = 0;
  }
  uint64_t reply_time = 0;
  for (size_t i = 0; i < len; ++i) {
    const auto r = parser_.feed(data[i]);
    if (r == dxl::Parser::kPacket) {
      reply_time += servos_.process(parser_.packet(), baud_, &rx_);
    } else if (r == dxl::Parser::kBadChecksum) {
      reply_time += servos_.process_bad_checksum(parser_.packet().id, baud_, &rx_);
    }
  }
  wire_bytes_ += rx_.size() - rx_pos_;
  if (realtime_) sleep_until_us(tx_end);
  // The status packet arrives after Return Delay Time plus its own bytes on the wire; the master's read loop
  // polls until then, as it would poll Serial3.
  ready_at_us_ = tx_end + reply_time;
  // A unicast instruction expects a status packet: while it is due, an empty bus is waited on, not spun on.
  awaiting_ = len >= 3 && data[2] != dxl::kBroadcastId;
  return len;
}

}  // namespace pp::emu
