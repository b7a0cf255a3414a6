#include "line_protocol.hpp"

#include "crc16.hpp"

namespace pp {
namespace {

// Upper case only: a bit flip that changes a hex letter's case (0x20) must not leave an altered line valid.
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_cmd(char c) {
  switch (c) {
    case 'c':
    case 'd':
    case 'z':
    case 'r':
    case 'b':
    case 's':
    case 'x':
    case 'u':
    case 'v':
    case 'p':
      return true;
    default:
      return false;
  }
}

// A decimal integer: optional '-', 1..9 digits, no leading '+', nothing else.
bool parse_int(const char* s, size_t n, int32_t* out) {
  size_t i = 0;
  bool neg = false;
  if (n > 0 && s[0] == '-') {
    neg = true;
    i = 1;
  }
  if (i >= n || n - i > 9) return false;
  int32_t v = 0;
  for (; i < n; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  *out = neg ? -v : v;
  return true;
}

// 'c' takes four angles and a speed; 'd' and 'r' an optional pose (four angles: the pose to return to / to
// go to); the rest nothing.
bool args_ok(Cmd c, size_t n) {
  switch (c) {
    case Cmd::kControl:
      return n == 5;
    case Cmd::kHarvest:
    case Cmd::kReady:
      return n == 0 || n == 4;
    default:
      return n == 0;
  }
}

}  // namespace

const char* line_error_name(LineError e) {
  switch (e) {
    case LineError::kNone:
      return "none";
    case LineError::kCrc:
      return "crc";
    case LineError::kSyntax:
      return "syntax";
    case LineError::kUnknown:
      return "unknown";
    case LineError::kArgs:
      return "args";
    case LineError::kTooLong:
      return "toolong";
  }
  return "syntax";
}

LineFramer::Result LineFramer::feed(uint8_t b) {
  if (b == '\n') {
    if (discarding_) {
      discarding_ = false;
      fill_ = 0;
      return kOverflow;
    }
    size_t n = fill_;
    if (n > 0 && buf_[n - 1] == '\r') --n;  // accept CRLF from terminals
    buf_[n] = '\0';
    len_ = n;
    fill_ = 0;
    return n > 0 ? kLine : kNone;
  }
  if (discarding_) return kNone;
  if (fill_ >= kLineMax + 1) {  // kLineMax characters plus an optional '\r'
    discarding_ = true;
    return kNone;
  }
  buf_[fill_++] = static_cast<char>(b);
  return kNone;
}

LineError parse_line(const char* line, size_t len, Command* out, uint16_t* seq_out) {
  if (len > kLineMax) return LineError::kTooLong;
  // "<body>*XXXX": the CRC is checked before anything in the body is believed.
  if (len < 6 || line[len - 5] != '*') return LineError::kCrc;
  uint16_t crc = 0;
  for (size_t i = len - 4; i < len; ++i) {
    const int h = hex_value(line[i]);
    if (h < 0) return LineError::kCrc;
    crc = static_cast<uint16_t>((crc << 4) | h);
  }
  const size_t body = len - 5;
  if (crc16_ccitt(reinterpret_cast<const uint8_t*>(line), body) != crc) return LineError::kCrc;
  for (size_t i = 0; i < body; ++i) {
    if (line[i] < 0x20 || line[i] > 0x7E) return LineError::kSyntax;
  }
  // Tokens separated by exactly one space.
  size_t starts[2 + kMaxArgs + kMaxPairs + 1];
  size_t lens[2 + kMaxArgs + kMaxPairs + 1];
  size_t ntok = 0;
  size_t i = 0;
  while (i < body) {
    if (line[i] == ' ') return LineError::kSyntax;
    if (ntok == sizeof(starts) / sizeof(starts[0])) return LineError::kArgs;
    starts[ntok] = i;
    while (i < body && line[i] != ' ') ++i;
    lens[ntok] = i - starts[ntok];
    ++ntok;
    if (i < body) {
      ++i;                                       // the separator
      if (i == body) return LineError::kSyntax;  // trailing space
    }
  }
  if (ntok < 2 || lens[0] != 1) return LineError::kSyntax;
  int32_t seq = 0;
  if (!parse_int(line + starts[1], lens[1], &seq) || seq < 0 || seq > 65535) return LineError::kSyntax;
  *seq_out = static_cast<uint16_t>(seq);
  if (!is_cmd(line[0])) return LineError::kUnknown;
  Command c;
  c.cmd = static_cast<Cmd>(line[0]);
  c.seq = static_cast<uint16_t>(seq);
  c.crc = crc;
  const size_t nargs = ntok - 2;
  if (c.cmd == Cmd::kParams) {
    if (nargs < 1 || nargs > kMaxPairs) return LineError::kArgs;
    for (size_t t = 0; t < nargs; ++t) {
      const char* s = line + starts[2 + t];
      const size_t n = lens[2 + t];
      size_t eq = 0;
      while (eq < n && s[eq] != '=') ++eq;
      if (eq == 0 || eq > kKeyMax || eq == n) return LineError::kSyntax;
      for (size_t k = 0; k < eq; ++k) {
        const char ch = s[k];
        if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_')) return LineError::kSyntax;
        c.keys[t][k] = ch;
      }
      c.keys[t][eq] = '\0';
      if (!parse_int(s + eq + 1, n - eq - 1, &c.values[t])) return LineError::kSyntax;
    }
    c.npairs = static_cast<uint8_t>(nargs);
  } else {
    if (!args_ok(c.cmd, nargs)) return LineError::kArgs;
    for (size_t t = 0; t < nargs; ++t) {
      if (!parse_int(line + starts[2 + t], lens[2 + t], &c.args[t])) return LineError::kSyntax;
    }
    c.nargs = static_cast<uint8_t>(nargs);
  }
  *out = c;
  return LineError::kNone;
}

void LineWriter::put(char c) {
  if (len_ < kLineMax - 5) {  // room for "*XXXX": a whole line stays within kLineMax
    buf_[len_++] = c;
  } else {
    overflow_ = true;
  }
}

void LineWriter::begin(char letter, uint16_t seq) {
  len_ = 0;
  overflow_ = false;
  put(letter);
  add_int(seq);
}

void LineWriter::add(const char* token) {
  put(' ');
  for (const char* p = token; *p; ++p) put(*p);
}

void LineWriter::add_int(int32_t v) {
  put(' ');
  char tmp[12];
  int n = 0;
  uint32_t u = v < 0 ? static_cast<uint32_t>(-(v + 1)) + 1u : static_cast<uint32_t>(v);
  do {
    tmp[n++] = static_cast<char>('0' + u % 10);
    u /= 10;
  } while (u);
  if (v < 0) put('-');
  while (n) put(tmp[--n]);
}

void LineWriter::add_hex(uint32_t v, int digits) {
  static const char kHex[] = "0123456789abcdef";
  for (int i = digits - 1; i >= 0; --i) put(kHex[(v >> (4 * i)) & 0xF]);
}

void LineWriter::add_hex2(uint8_t v) {
  put(' ');
  add_hex(v, 2);
}

void LineWriter::add_kv(const char* key, int32_t v) {
  put(' ');
  for (const char* p = key; *p; ++p) put(*p);
  put('=');
  // reuse add_int without its leading space
  const size_t before = len_;
  add_int(v);
  // remove the space add_int put
  if (!overflow_ && len_ > before) {
    for (size_t i = before; i + 1 < len_; ++i) buf_[i] = buf_[i + 1];
    --len_;
  }
}

void LineWriter::add_kv_str(const char* key, const char* v) {
  put(' ');
  for (const char* p = key; *p; ++p) put(*p);
  put('=');
  for (const char* p = v; *p; ++p) put(*p);
}

size_t LineWriter::finish() {
  const uint16_t crc = crc16_ccitt(reinterpret_cast<const uint8_t*>(buf_), len_);
  if (overflow_ || len_ + 6 > sizeof(buf_)) return 0;
  static const char kHex[] = "0123456789ABCDEF";
  buf_[len_++] = '*';
  for (int i = 3; i >= 0; --i) buf_[len_++] = kHex[(crc >> (4 * i)) & 0xF];
  buf_[len_++] = '\n';
  return len_;
}

}  // namespace pp
