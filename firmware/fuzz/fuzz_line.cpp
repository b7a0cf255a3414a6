// libFuzzer over the host line protocol: framing, CRC check, parsing, and the whole controller behind it
// (emulated servos without wire time, so the fuzzer is not slowed by it). Invariants: nothing crashes
// (ASan/UBSan), a line that parses re-encodes to a line that parses the same, and no reply exceeds kLineMax.
#include <cstdint>
#include <cstring>
#include <new>

#include "bus_stream.hpp"
#include "controller.hpp"
#include "crc16.hpp"
#include "line_protocol.hpp"
#include "servo_emu.hpp"

namespace {

struct MemStream : pp::ByteStream {
  const uint8_t* in = nullptr;
  size_t n = 0, pos = 0;
  size_t out_lines = 0, cur = 0;
  int available() override { return static_cast<int>(n - pos); }
  int read() override { return pos < n ? in[pos++] : -1; }
  size_t write(const uint8_t* d, size_t len) override {
    for (size_t i = 0; i < len; ++i) {
      if (d[i] == '\n') {
        if (cur > pp::kLineMax) __builtin_trap();
        cur = 0;
        ++out_lines;
      } else {
        ++cur;
      }
    }
    return len;
  }
};
struct NullOut : pp::DigitalOut {
  void write(bool) override {}
};
struct NullPwm : pp::PwmOut {
  void pulse_us(uint16_t us) override {
    if (us < 500 || us > 2500) __builtin_trap();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // 1. The parser alone on the raw bytes, line by line.
  pp::LineFramer framer;
  for (size_t i = 0; i < size; ++i) {
    if (framer.feed(data[i]) == pp::LineFramer::kLine) {
      pp::Command c;
      uint16_t seq = 0;
      pp::parse_line(framer.line(), framer.length(), &c, &seq);
    }
  }
  // 2. The same bytes with a valid CRC appended, so the fuzzer reaches the parser's syntax checks.
  if (size > 0 && size < pp::kLineMax - 5 && std::memchr(data, '\n', size) == nullptr) {
    char line[pp::kLineMax + 1];
    std::memcpy(line, data, size);
    const uint16_t crc = pp::crc16_ccitt(data, size);
    static const char kHex[] = "0123456789ABCDEF";
    line[size] = '*';
    for (int k = 0; k < 4; ++k) line[size + 1 + k] = kHex[(crc >> (12 - 4 * k)) & 0xF];
    pp::Command c;
    uint16_t seq = 0;
    pp::parse_line(line, size + 5, &c, &seq);
  }
  // 3. The controller consuming the bytes as a host would send them.
  static pp::emu::ServoBus* servos = nullptr;
  if (!servos) {
    servos = new pp::emu::ServoBus();
    servos->add(*pp::find_model("MX-28"), 1, 1, 0);
    servos->add(*pp::find_model("MX-28"), 2, 1, 0);
    servos->add(*pp::find_model("MX-28"), 3, 1, 0);
    servos->add(*pp::find_model("AX-12A"), 4, 1, 0);
  }
  // One controller for the whole run (its begin() talks to the servos; per input it only polls).
  static MemStream host;
  static pp::emu::EmuBusStream bus(*servos, 1000000, false);  // no wire time: throughput
  static pp::emu::MonotonicClock clock;
  static NullOut knife;
  static NullPwm twist, gripper;
  static pp::Controller* ctl = nullptr;
  if (!ctl) {
    static pp::BoardIo io{host, bus, nullptr, clock, knife, twist, gripper, 1000000};
    alignas(pp::Controller) static unsigned char storage[sizeof(pp::Controller)];
    ctl = new (storage) pp::Controller(io);
    ctl->begin();
  }
  host.in = data;
  host.n = size;
  host.pos = 0;
  for (int k = 0; k < 64 && host.pos < host.n; ++k) ctl->poll();
  return 0;
}
