#include <gtest/gtest.h>

#include <vector>

#include "dxl_protocol1.hpp"

using namespace pp::dxl;

namespace {
std::vector<uint8_t> bytes(const uint8_t* p, size_t n) {
  return std::vector<uint8_t>(p, p + n);
}
}  // namespace

TEST(Protocol1, WriteExampleFromEmanual) {
  // e-manual Protocol 1.0 WRITE example: FF FF 01 05 03 0C 64 AA DC
  uint8_t out[32];
  const uint8_t data[2] = {0x64, 0xAA};
  const size_t n = encode_write(1, 0x0C, data, 2, out, sizeof(out));
  EXPECT_EQ(bytes(out, n), (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x05, 0x03, 0x0C, 0x64, 0xAA, 0xDC}));
}

TEST(Protocol1, PingAndItsStatus) {
  uint8_t out[16];
  size_t n = encode_ping(1, out, sizeof(out));
  EXPECT_EQ(bytes(out, n), (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB}));
  n = encode(1, 0x00, nullptr, 0, out, sizeof(out));  // status, no error
  EXPECT_EQ(bytes(out, n), (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC}));
}

TEST(Protocol1, ReadPacket) {
  // READ present position (36, 2 bytes) of id 1: FF FF 01 04 02 24 02 D2
  uint8_t out[16];
  const size_t n = encode_read(1, 36, 2, out, sizeof(out));
  EXPECT_EQ(bytes(out, n), (std::vector<uint8_t>{0xFF, 0xFF, 0x01, 0x04, 0x02, 0x24, 0x02, 0xD2}));
}

TEST(Protocol1, SyncWriteLayout) {
  // Goal position + moving speed for two servos: LEN = (L + 1) * N + 4 = 14.
  const uint8_t ids[2] = {1, 2};
  const uint8_t data[8] = {0x10, 0x00, 0x50, 0x01, 0x20, 0x02, 0x60, 0x03};
  uint8_t out[64];
  const size_t n = encode_sync_write(30, 4, ids, data, 2, out, sizeof(out));
  ASSERT_EQ(n, 18u);
  EXPECT_EQ(out[2], kBroadcastId);
  EXPECT_EQ(out[3], 14);
  EXPECT_EQ(out[4], kSyncWrite);
  EXPECT_EQ(out[5], 30);
  EXPECT_EQ(out[6], 4);
  EXPECT_EQ(out[7], 1);
  EXPECT_EQ(out[12], 2);
  EXPECT_EQ(out[n - 1], checksum(out[2], out[3], out[4], out + 5, n - 6));
}

TEST(Protocol1, ParserResynchronisesAfterGarbage) {
  Parser p;
  const std::vector<uint8_t> stream = {0x00, 0xFF, 0x13, 0xFF, 0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC};
  int packets = 0;
  for (uint8_t b : stream)
    if (p.feed(b) == Parser::kPacket) ++packets;
  EXPECT_EQ(packets, 1);
  EXPECT_EQ(p.packet().id, 1);
  EXPECT_EQ(p.packet().code, 0);
  EXPECT_EQ(p.packet().n, 0);
}

TEST(Protocol1, EverySingleBitErrorIsRejected) {
  uint8_t good[16];
  const uint8_t data[2] = {0x00, 0x08};
  const size_t n = encode(3, 0x20, data, 2, good, sizeof(good));  // a status with overload, 2 params
  for (size_t bit = 16; bit < n * 8; ++bit) {                     // everything after the FF FF header
    uint8_t buf[16];
    std::copy(good, good + n, buf);
    buf[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    Parser p;
    bool accepted_same_length = false;
    for (size_t i = 0; i < n; ++i)
      if (p.feed(buf[i]) == Parser::kPacket) accepted_same_length = true;
    EXPECT_FALSE(accepted_same_length) << "bit " << bit;
  }
}

TEST(Protocol1, RejectsImpossibleLength) {
  Parser p;
  p.feed(0xFF);
  p.feed(0xFF);
  p.feed(0x01);
  EXPECT_EQ(p.feed(0x01), Parser::kBadLength);  // LEN < 2
}
