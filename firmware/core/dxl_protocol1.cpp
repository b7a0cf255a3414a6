#include "dxl_protocol1.hpp"

namespace pp::dxl {

uint8_t checksum(uint8_t id, uint8_t len, uint8_t inst, const uint8_t* params, size_t n) {
  unsigned sum = id + len + inst;
  for (size_t i = 0; i < n; ++i) sum += params[i];
  return static_cast<uint8_t>(~sum & 0xFF);
}

size_t encode(uint8_t id, uint8_t inst_or_err, const uint8_t* params, size_t n, uint8_t* out, size_t cap) {
  if (n > kMaxParams || packet_size(n) > cap) return 0;
  const uint8_t len = static_cast<uint8_t>(n + 2);
  out[0] = 0xFF;
  out[1] = 0xFF;
  out[2] = id;
  out[3] = len;
  out[4] = inst_or_err;
  for (size_t i = 0; i < n; ++i) out[5 + i] = params[i];
  out[5 + n] = checksum(id, len, inst_or_err, params, n);
  return packet_size(n);
}

size_t encode_ping(uint8_t id, uint8_t* out, size_t cap) {
  return encode(id, kPing, nullptr, 0, out, cap);
}

size_t encode_read(uint8_t id, uint8_t addr, uint8_t len, uint8_t* out, size_t cap) {
  const uint8_t p[2] = {addr, len};
  return encode(id, kRead, p, 2, out, cap);
}

size_t encode_write(uint8_t id, uint8_t addr, const uint8_t* data, size_t n, uint8_t* out, size_t cap) {
  uint8_t p[kMaxParams];
  if (n + 1 > kMaxParams) return 0;
  p[0] = addr;
  for (size_t i = 0; i < n; ++i) p[1 + i] = data[i];
  return encode(id, kWrite, p, n + 1, out, cap);
}

size_t encode_sync_write(uint8_t addr, uint8_t data_len, const uint8_t* ids, const uint8_t* data,
                         size_t count, uint8_t* out, size_t cap) {
  const size_t n = 2 + (static_cast<size_t>(data_len) + 1) * count;
  if (n > kMaxParams) return 0;
  uint8_t p[kMaxParams];
  p[0] = addr;
  p[1] = data_len;
  size_t k = 2;
  for (size_t i = 0; i < count; ++i) {
    p[k++] = ids[i];
    for (size_t j = 0; j < data_len; ++j) p[k++] = data[i * data_len + j];
  }
  return encode(kBroadcastId, kSyncWrite, p, n, out, cap);
}

Parser::Result Parser::feed(uint8_t b) {
  switch (state_) {
    case kHeader1:
      if (b == 0xFF) state_ = kHeader2;
      return kNeedMore;
    case kHeader2:
      state_ = (b == 0xFF) ? kId : kHeader1;
      return kNeedMore;
    case kId:
      if (b == 0xFF) return kNeedMore;  // a third FF: still in the header
      pkt_.id = b;
      state_ = kLen;
      return kNeedMore;
    case kLen:
      if (b < 2 || b - 2 > static_cast<int>(kMaxParams)) {
        state_ = kHeader1;
        return kBadLength;
      }
      len_ = b;
      pkt_.n = 0;
      state_ = kCode;
      return kNeedMore;
    case kCode:
      pkt_.code = b;
      sum_ = static_cast<uint8_t>(pkt_.id + len_ + b);
      state_ = (len_ == 2) ? kChecksum : kParams;
      return kNeedMore;
    case kParams:
      pkt_.params[pkt_.n++] = b;
      sum_ = static_cast<uint8_t>(sum_ + b);
      if (pkt_.n == len_ - 2) state_ = kChecksum;
      return kNeedMore;
    case kChecksum:
      state_ = kHeader1;
      return (static_cast<uint8_t>(~sum_) == b) ? kPacket : kBadChecksum;
  }
  state_ = kHeader1;
  return kNeedMore;
}

}  // namespace pp::dxl
