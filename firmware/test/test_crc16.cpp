#include <gtest/gtest.h>

#include <cstring>

#include "crc16.hpp"

TEST(Crc16, CcittFalseCheckValue) {
  // CRC-16/CCITT-FALSE catalogue check value.
  const char* s = "123456789";
  EXPECT_EQ(pp::crc16_ccitt(reinterpret_cast<const uint8_t*>(s), std::strlen(s)), 0x29B1);
}

TEST(Crc16, EmptyIsInit) {
  EXPECT_EQ(pp::crc16_ccitt(nullptr, 0), 0xFFFF);
}

TEST(Crc16, DetectsEveryTwoBitErrorInALine) {
  const char* s = "c 17 9000 9000 -4500 0 6000";
  const size_t n = std::strlen(s);
  const uint16_t good = pp::crc16_ccitt(reinterpret_cast<const uint8_t*>(s), n);
  uint8_t buf[64];
  for (size_t a = 0; a < n * 8; ++a) {
    for (size_t b = a + 1; b < n * 8; ++b) {
      std::memcpy(buf, s, n);
      buf[a / 8] ^= static_cast<uint8_t>(1u << (a % 8));
      buf[b / 8] ^= static_cast<uint8_t>(1u << (b % 8));
      ASSERT_NE(pp::crc16_ccitt(buf, n), good) << a << " " << b;
    }
  }
}
