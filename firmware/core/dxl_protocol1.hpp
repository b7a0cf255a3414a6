// Dynamixel Protocol 1.0 packets (ROBOTIS e-manual, "Protocol 1.0"):
//   instruction  FF FF ID LEN INST P1..PN CHK     LEN = N + 2
//   status       FF FF ID LEN ERR  P1..PN CHK
//   CHK = low byte of ~(ID + LEN + INST/ERR + P1 + ... + PN)
// Instructions used here: PING, READ, WRITE, SYNC_WRITE (and BULK_READ, MX only). There is no SYNC_READ in
// Protocol 1.0: reading N servos costs N round trips.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pp::dxl {

constexpr uint8_t kBroadcastId = 0xFE;
constexpr uint8_t kMaxId = 253;
constexpr size_t kMaxParams = 250;  // LEN is one byte: N <= 253

enum Instruction : uint8_t {
  kPing = 0x01,
  kRead = 0x02,
  kWrite = 0x03,
  kRegWrite = 0x04,
  kAction = 0x05,
  kFactoryReset = 0x06,
  kSyncWrite = 0x83,
  kBulkRead = 0x92,
};

// Status error byte (e-manual Protocol 1.0, "Status Packet").
enum ErrorBit : uint8_t {
  kErrInputVoltage = 1 << 0,
  kErrAngleLimit = 1 << 1,
  kErrOverheating = 1 << 2,
  kErrRange = 1 << 3,
  kErrChecksum = 1 << 4,
  kErrOverload = 1 << 5,
  kErrInstruction = 1 << 6,
};

uint8_t checksum(uint8_t id, uint8_t len, uint8_t inst, const uint8_t* params, size_t n);

// Writes a packet (instruction or status: same layout) into out; returns its size, 0 if it does not fit.
size_t encode(uint8_t id, uint8_t inst_or_err, const uint8_t* params, size_t n, uint8_t* out, size_t cap);

size_t encode_ping(uint8_t id, uint8_t* out, size_t cap);
size_t encode_read(uint8_t id, uint8_t addr, uint8_t len, uint8_t* out, size_t cap);
size_t encode_write(uint8_t id, uint8_t addr, const uint8_t* data, size_t n, uint8_t* out, size_t cap);
// SYNC_WRITE: ID FE; params addr, L, then [id, L bytes] per servo; LEN = (L + 1) * count + 4.
size_t encode_sync_write(uint8_t addr, uint8_t data_len, const uint8_t* ids, const uint8_t* data,
                         size_t count, uint8_t* out, size_t cap);

struct Packet {
  uint8_t id = 0;
  uint8_t code = 0;  // instruction (host -> servo) or error byte (servo -> host)
  uint8_t n = 0;     // parameter count
  uint8_t params[kMaxParams] = {};
};

// Incremental parser: feed bytes as they arrive. Resynchronises on the FF FF header after any garbage.
class Parser {
 public:
  enum Result { kNeedMore, kPacket, kBadChecksum, kBadLength };
  Result feed(uint8_t byte);
  const Packet& packet() const { return pkt_; }
  void reset() { state_ = kHeader1; }

 private:
  enum State { kHeader1, kHeader2, kId, kLen, kCode, kParams, kChecksum };
  State state_ = kHeader1;
  uint8_t len_ = 0;
  uint8_t sum_ = 0;
  Packet pkt_;
};

// Bytes on the wire for a packet with n parameters.
constexpr size_t packet_size(size_t n) {
  return n + 6;
}

inline uint16_t le16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (p[1] << 8));
}
inline void put_le16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFF);
  p[1] = static_cast<uint8_t>(v >> 8);
}

}  // namespace pp::dxl
