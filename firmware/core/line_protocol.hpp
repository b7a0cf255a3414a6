// The host <-> lower-computer line protocol (docs/protocol.md): ASCII lines
//   <letter> <seq> [args...]*<CRC-16/CCITT-FALSE of everything before '*', 4 hex digits>\n
// at most kLineMax characters before the newline. The letters keep the paper's: 'c' motion control, 'd'
// one-button harvest (2.8.3); the rest are palmpick's.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pp {

constexpr size_t kLineMax = 120;
constexpr uint8_t kMaxArgs = 5;
constexpr uint8_t kMaxPairs = 8;
constexpr size_t kKeyMax = 10;

// Host -> board commands.
enum class Cmd : char {
  kControl = 'c',  // c SEQ s1 s2 s3 s4 v : servo angles in 0.01 deg, speed in 0.01 deg/s
  kHarvest = 'd',  // d SEQ : the pick sequence; 'D SEQ done|aborted ...' follows when it ends
  kZero = 'z',     // z SEQ : every servo to its zero (paper 2.8.2, zero mode)
  kReady = 'r',    // r SEQ : the picking-ready pose
  kDrop = 'b',     // b SEQ : carry to the basket and open (fruit dropping mode)
  kStatus = 's',   // s SEQ
  kStop = 'x',     // x SEQ : knife off first, then hold; latched until 'u'
  kReset = 'u',    // u SEQ : "unlatch": resets the stop (moves nothing; the arm keeps holding)
  kVersion = 'v',  // v SEQ
  kParams = 'p',   // p SEQ key=value ... : the pick sequence's parameters, answered with the param hash
};

enum class LineError : uint8_t { kNone, kCrc, kSyntax, kUnknown, kArgs, kTooLong };
const char* line_error_name(LineError e);

struct Command {
  Cmd cmd = Cmd::kStatus;
  uint16_t seq = 0;
  uint16_t crc = 0;  // the line's own CRC: tells a retransmission from a new line that reuses a seq
  uint8_t nargs = 0;
  int32_t args[kMaxArgs] = {};
  uint8_t npairs = 0;
  char keys[kMaxPairs][kKeyMax + 1] = {};
  int32_t values[kMaxPairs] = {};
};

// Splits the byte stream into lines; a line longer than kLineMax is dropped up to its newline.
class LineFramer {
 public:
  enum Result { kNone, kLine, kOverflow };
  Result feed(uint8_t byte);
  const char* line() const { return buf_; }
  size_t length() const { return len_; }

 private:
  char buf_[kLineMax + 2] = {};
  size_t len_ = 0;
  size_t fill_ = 0;
  bool discarding_ = false;
};

// Validates the CRC, then the syntax and the argument count. seq_out gets the sequence number whenever it
// could be read from a line whose CRC was good (so a syntax error can still name its line).
LineError parse_line(const char* line, size_t len, Command* out, uint16_t* seq_out);

// Builds one reply line into a fixed buffer; finish() appends '*CRC\n'.
class LineWriter {
 public:
  void begin(char letter, uint16_t seq);
  void add(const char* token);
  void add_int(int32_t v);
  void add_hex2(uint8_t v);
  void add_hex(uint32_t v, int digits);
  void add_kv(const char* key, int32_t v);
  void add_kv_str(const char* key, const char* v);
  // Returns the line length including the newline, 0 when it overflowed (never sent half).
  size_t finish();
  const char* data() const { return buf_; }

 private:
  void put(char c);
  char buf_[kLineMax + 8] = {};
  size_t len_ = 0;
  bool overflow_ = false;
};

}  // namespace pp
