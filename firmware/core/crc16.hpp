// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor): the check value of
// "123456789" is 0x29B1. Detects every 1-, 2- and 3-bit error and every burst up to 16 bits in a line.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pp {

uint16_t crc16_ccitt(const uint8_t* data, size_t len, uint16_t crc = 0xFFFF);

}  // namespace pp
