// libFuzzer over the Dynamixel Protocol 1.0 codec: the incremental parser on arbitrary bytes, re-encoding of
// every packet it accepts (must reproduce the bytes it consumed), and the emulated servos answering them.
#include <cstdint>
#include <cstring>
#include <vector>

#include "dxl_protocol1.hpp"
#include "servo_emu.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pp::dxl::Parser parser;
  static pp::emu::ServoBus* servos = nullptr;
  if (!servos) {
    servos = new pp::emu::ServoBus();
    servos->add(*pp::find_model("MX-28"), 1, 1, 0);
    servos->add(*pp::find_model("AX-12A"), 4, 1, 0);
  }
  std::vector<uint8_t> out;
  for (size_t i = 0; i < size; ++i) {
    const auto r = parser.feed(data[i]);
    if (r != pp::dxl::Parser::kPacket) continue;
    const pp::dxl::Packet& p = parser.packet();
    uint8_t buf[pp::dxl::packet_size(pp::dxl::kMaxParams)];
    const size_t n = pp::dxl::encode(p.id, p.code, p.params, p.n, buf, sizeof(buf));
    if (n != pp::dxl::packet_size(p.n) || i + 1 < n) __builtin_trap();
    if (std::memcmp(buf + 2, data + i + 1 - (n - 2), n - 2) != 0) __builtin_trap();
    // Never let the fuzzer re-address or re-baud the emulated servos: that only loses coverage.
    if (p.code == pp::dxl::kWrite && p.n >= 1 && p.params[0] <= 5) continue;
    if (p.code == pp::dxl::kFactoryReset || p.code == pp::dxl::kSyncWrite) continue;
    out.clear();
    servos->process(p, 1000000, &out);
    // Every reply the servos produce must itself parse as one valid status packet each.
    pp::dxl::Parser check;
    for (uint8_t b : out) {
      const auto rr = check.feed(b);
      if (rr == pp::dxl::Parser::kBadChecksum || rr == pp::dxl::Parser::kBadLength) __builtin_trap();
    }
  }
  return 0;
}
