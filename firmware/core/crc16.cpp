#include "crc16.hpp"

namespace pp {

uint16_t crc16_ccitt(const uint8_t* data, size_t len, uint16_t crc) {
  // Bitwise rather than a 512-byte table: flash matters more than speed on a 96-byte line.
  for (size_t i = 0; i < len; ++i) {
    crc ^= static_cast<uint16_t>(data[i]) << 8;
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021) : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

}  // namespace pp
