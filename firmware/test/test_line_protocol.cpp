#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "crc16.hpp"
#include "line_protocol.hpp"

using namespace pp;

namespace {
std::string with_crc(const std::string& body) {
  char tail[8];
  std::snprintf(tail, sizeof(tail), "*%04X",
                pp::crc16_ccitt(reinterpret_cast<const uint8_t*>(body.data()), body.size()));
  return body + tail;
}
LineError parse(const std::string& s, Command* c, uint16_t* seq) {
  return parse_line(s.data(), s.size(), c, seq);
}
}  // namespace

TEST(LineProtocol, ParsesMotionControl) {
  Command c;
  uint16_t seq = 0;
  ASSERT_EQ(parse(with_crc("c 17 9000 -4500 -12000 300 6000"), &c, &seq), LineError::kNone);
  EXPECT_EQ(c.cmd, Cmd::kControl);
  EXPECT_EQ(c.seq, 17);
  EXPECT_EQ(c.nargs, 5);
  EXPECT_EQ(c.args[1], -4500);
  EXPECT_EQ(c.args[4], 6000);
}

TEST(LineProtocol, ParsesParams) {
  Command c;
  uint16_t seq = 0;
  ASSERT_EQ(parse(with_crc("p 3 t_cut=800 knife_max=2000 lo3=-15000"), &c, &seq), LineError::kNone);
  EXPECT_EQ(c.npairs, 3);
  EXPECT_STREQ(c.keys[2], "lo3");
  EXPECT_EQ(c.values[2], -15000);
}

TEST(LineProtocol, RejectsBadCrcAndSyntax) {
  Command c;
  uint16_t seq = 0;
  EXPECT_EQ(parse("c 17 1 2 3 4 5*0000", &c, &seq), LineError::kCrc);
  EXPECT_EQ(parse("c 17 1 2 3 4 5", &c, &seq), LineError::kCrc);  // no CRC at all
  EXPECT_EQ(parse(with_crc("c 17 1 2 3 4"), &c, &seq), LineError::kArgs);
  EXPECT_EQ(seq, 17);  // the seq of a CRC-valid line is known even when its args are wrong
  EXPECT_EQ(parse(with_crc("c 17 1 2 3 4 5 6"), &c, &seq), LineError::kArgs);
  EXPECT_EQ(parse(with_crc("c 17 1 2 3 4 5.0"), &c, &seq), LineError::kSyntax);
  EXPECT_EQ(parse(with_crc("c 17  1 2 3 4 5"), &c, &seq), LineError::kSyntax);
  EXPECT_EQ(parse(with_crc("c 17 1 2 3 4 +5"), &c, &seq), LineError::kSyntax);
  EXPECT_EQ(parse(with_crc("c 70000 1 2 3 4 5"), &c, &seq), LineError::kSyntax);
  EXPECT_EQ(parse(with_crc("q 1"), &c, &seq), LineError::kUnknown);
  EXPECT_EQ(parse(with_crc("p 1 T_CUT=3"), &c, &seq), LineError::kSyntax);
  EXPECT_EQ(parse(with_crc("d 5 now"), &c, &seq), LineError::kArgs);
  EXPECT_EQ(parse(with_crc("c 17 1 2 3 4 9999999999"), &c, &seq), LineError::kSyntax);
}

TEST(LineProtocol, EverySingleByteCorruptionIsRejected) {
  const std::string good = with_crc("c 4242 9000 -4500 -12000 300 6000");
  Command c;
  uint16_t seq = 0;
  for (size_t i = 0; i < good.size(); ++i) {
    for (int v = 0; v < 256; ++v) {
      if (static_cast<char>(v) == good[i] || v == '\n') continue;
      std::string bad = good;
      bad[i] = static_cast<char>(v);
      const LineError e = parse(bad, &c, &seq);
      ASSERT_NE(e, LineError::kNone) << "byte " << i << " -> " << v;
    }
  }
}

TEST(LineProtocol, FramerDropsOverlongLines) {
  LineFramer f;
  std::string longline(kLineMax + 10, 'a');
  int lines = 0, overflows = 0;
  for (char ch : longline + "\n" + with_crc("s 1") + "\r\n") {
    const auto r = f.feed(static_cast<uint8_t>(ch));
    if (r == LineFramer::kLine) {
      ++lines;
      Command c;
      uint16_t seq = 0;
      EXPECT_EQ(parse_line(f.line(), f.length(), &c, &seq), LineError::kNone);
      EXPECT_EQ(c.cmd, Cmd::kStatus);
    }
    if (r == LineFramer::kOverflow) ++overflows;
  }
  EXPECT_EQ(lines, 1);
  EXPECT_EQ(overflows, 1);
}

TEST(LineProtocol, WriterProducesValidLinesAndNeverOverflows) {
  LineWriter w;
  w.begin('A', 65535);
  w.add("returning");
  w.add_hex2(0x7f);
  for (int i = 0; i < 4; ++i) w.add_int(-18000);
  for (int i = 0; i < 4; ++i) w.add_hex2(0xff);
  // the longest status the controller sends (controller.cpp, 's')
  w.add_kv("g", 2500);
  w.add_kv("w", 2500);
  w.add_kv("n", 65535);
  w.add_kv("bad", 65535);
  w.add_kv("wd", 65535);
  w.add_kv("t", 255);
  w.add_kv("mv", 15);
  const size_t n = w.finish();
  ASSERT_GT(n, 0u);
  EXPECT_LE(n - 1, kLineMax);
  std::string line(w.data(), n - 1);
  EXPECT_EQ(line.substr(0, 18), "A 65535 returning ");
  const size_t star = line.rfind('*');
  char crc[8];
  std::snprintf(crc, sizeof(crc), "%04X",
                pp::crc16_ccitt(reinterpret_cast<const uint8_t*>(line.data()), star));
  EXPECT_EQ(line.substr(star + 1), crc);
  // A line that would not fit is not sent at all.
  w.begin('A', 1);
  for (int i = 0; i < 40; ++i) w.add("xxxx");
  EXPECT_EQ(w.finish(), 0u);
}
