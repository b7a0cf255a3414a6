#include "dxl_bus.hpp"

namespace pp {

DxlBus::DxlBus(ByteStream& port, Clock& clock, DigitalOut* dir, uint32_t baud)
    : port_(port), clock_(clock), dir_(dir), baud_(baud ? baud : 1000000u) {}

void DxlBus::send(const uint8_t* data, size_t len) {
  while (port_.available() > 0) port_.read();  // a late reply from a timed-out request must not be taken
  parser_.reset();
  if (dir_) dir_->write(true);
  port_.write(data, len);
  port_.flush();  // the 485 transceiver must stay in TX until the last stop bit is out
  if (dir_) dir_->write(false);
}

BusResult DxlBus::receive(uint8_t id, uint8_t expect_params, dxl::Packet* out) {
  // Return Delay Time is at most 508 us (254 x 2 us); then the reply's own wire time; plus slack for the
  // servo's processing and the USB/host scheduling the emulator runs under.
  const uint32_t budget_us =
      1500u + 508u + byte_time_us() * static_cast<uint32_t>(dxl::packet_size(expect_params));
  const uint32_t start = clock_.micros();
  for (;;) {
    // Check the clock before draining: bytes that arrived while this loop was held up (an interrupt, the
    // emulator's process being descheduled) still count; only an empty buffer after the deadline times out.
    const bool late = static_cast<uint32_t>(clock_.micros() - start) >= budget_us;
    while (port_.available() > 0) {
      const int c = port_.read();
      if (c < 0) break;
      const auto r = parser_.feed(static_cast<uint8_t>(c));
      if (r == dxl::Parser::kPacket) {
        const dxl::Packet& p = parser_.packet();
        if (p.id != id) {
          ++bad_replies_;
          return BusResult::kWrongId;
        }
        if (p.n != expect_params) {
          ++bad_replies_;
          return BusResult::kBadReply;
        }
        *out = p;
        return BusResult::kOk;
      }
      if (r == dxl::Parser::kBadChecksum || r == dxl::Parser::kBadLength) {
        ++bad_replies_;
        return BusResult::kBadChecksum;
      }
    }
    if (late) break;
  }
  ++timeouts_;
  return BusResult::kTimeout;
}

BusResult DxlBus::ping(uint8_t id, uint16_t* model_number, uint8_t* error) {
  if (id > dxl::kMaxId) return BusResult::kBadRequest;
  size_t n = dxl::encode_ping(id, tx_, sizeof(tx_));
  send(tx_, n);
  dxl::Packet p;
  BusResult r = receive(id, 0, &p);
  if (r != BusResult::kOk) return r;
  if (error) *error = p.code;
  if (model_number) {
    // Protocol 1.0 PING carries no model number: read it (addr 0, 2 bytes).
    uint8_t buf[2];
    r = read(id, 0, 2, buf, error);
    if (r != BusResult::kOk) return r;
    *model_number = dxl::le16(buf);
  }
  return BusResult::kOk;
}

BusResult DxlBus::read(uint8_t id, uint8_t address, uint8_t len, uint8_t* out, uint8_t* error) {
  if (id > dxl::kMaxId || len == 0 || len > dxl::kMaxParams) return BusResult::kBadRequest;
  size_t n = dxl::encode_read(id, address, len, tx_, sizeof(tx_));
  send(tx_, n);
  dxl::Packet p;
  const BusResult r = receive(id, len, &p);
  if (r != BusResult::kOk) return r;
  for (uint8_t i = 0; i < len; ++i) out[i] = p.params[i];
  if (error) *error = p.code;
  return BusResult::kOk;
}

BusResult DxlBus::write(uint8_t id, uint8_t address, const uint8_t* data, uint8_t len, uint8_t* error) {
  if (len == 0) return BusResult::kBadRequest;
  size_t n = dxl::encode_write(id, address, data, len, tx_, sizeof(tx_));
  if (n == 0) return BusResult::kBadRequest;
  send(tx_, n);
  if (id == dxl::kBroadcastId) return BusResult::kOk;  // broadcast: no status packet
  dxl::Packet p;
  const BusResult r = receive(id, 0, &p);
  if (r == BusResult::kOk && error) *error = p.code;
  return r;
}

BusResult DxlBus::write16(uint8_t id, uint8_t address, uint16_t value, uint8_t* error) {
  uint8_t b[2];
  dxl::put_le16(b, value);
  return write(id, address, b, 2, error);
}

BusResult DxlBus::write8(uint8_t id, uint8_t address, uint8_t value, uint8_t* error) {
  return write(id, address, &value, 1, error);
}

BusResult DxlBus::sync_write(uint8_t address, uint8_t len, const uint8_t* ids, const uint8_t* data,
                             uint8_t count) {
  size_t n = dxl::encode_sync_write(address, len, ids, data, count, tx_, sizeof(tx_));
  if (n == 0) return BusResult::kBadRequest;
  send(tx_, n);
  return BusResult::kOk;
}

}  // namespace pp
