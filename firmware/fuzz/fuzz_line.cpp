// libFuzzer over the host line protocol: framing, CRC check, parsing, and the whole controller behind it,
// on emulated servos and a clock the harness drives (no wire time; the servos move by the emulator's motion
// law on that clock, plus the few real microseconds between their reads, which no check depends on).
// Each input is a list of lines; a line without '*' gets a valid CRC appended so the fuzzer reaches the
// controller's checks, a line "#N" lets N loop periods pass without a command. Invariants, each a trap:
//   - nothing crashes (ASan/UBSan) and no reply exceeds kLineMax;
//   - a line that parses re-encodes (LineWriter) to a line that parses to the same command;
//   - the knife gate is high only in the cutting phase with the gripper closed, and never on longer than
//     knife_max (docs/protocol.md, "Knife interlocks"): still high after a loop at t means t - on <
//     knife_max, so the whole on-time is at most knife_max plus one loop period;
//   - every Goal Position written on the bus (Protocol 1.0 SYNC_WRITE or WRITE of addr 30) lies inside the
//     joint limits in force at that moment (the parameters of every 'p' the board acknowledged), converted
//     with the model of the servo that receives it; the one exception is a hold at the servo's present
//     position. Its Moving Speed is never 0 (no speed control, e-manual 2.4.21).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <new>

#include "bus_stream.hpp"
#include "controller.hpp"
#include "crc16.hpp"
#include "line_protocol.hpp"
#include "params.hpp"
#include "servo_emu.hpp"

namespace {

constexpr uint32_t kLoopUs = 5000;  // the fake time one controller loop takes (the board's loop is faster)
constexpr int kMaxLines = 48;
constexpr int kMaxIdleLoops = 400;
constexpr uint32_t kMaxLoops = 2000;  // 10 s of fake time per input: a whole pick, and throughput kept

// Totals over the run, printed at exit: the invariants held over this many goal writes and knife cuts.
struct Totals {
  uint64_t inputs = 0, goals = 0, holds = 0, cuts = 0, picks = 0, roundtrips = 0;
  ~Totals() {
    std::fprintf(
        stderr,
        "fuzz_line totals: %llu inputs, %llu lines re-encoded, %llu servo goals checked against the limits "
        "(and %llu holds at the present position), "
        "%llu knife cuts, %llu picks done\n",
        static_cast<unsigned long long>(inputs), static_cast<unsigned long long>(roundtrips),
        static_cast<unsigned long long>(goals - holds), static_cast<unsigned long long>(holds),
        static_cast<unsigned long long>(cuts), static_cast<unsigned long long>(picks));
  }
};
Totals totals;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_line invariant broken: %s\n", what);
  __builtin_trap();
}

// The controller's clock: advances kLoopUs per loop (the harness) and a little on every read, so a bus
// timeout, which polls micros(), ends.
struct FakeClock : pp::Clock {
  uint64_t us = 1000000;
  uint32_t millis() override { return static_cast<uint32_t>(us / 1000u); }
  uint32_t micros() override {
    us += 20;
    return static_cast<uint32_t>(us);
  }
};

// What the board has acknowledged: its parameters as the harness reconstructs them from the 'p' lines the
// board answered with 'A' (not read from the controller, whose bugs it must catch).
struct InForce {
  pp::Params params;
  bool pending = false;
  uint16_t pending_seq = 0;
  pp::Command pending_cmd;
};

struct HostStream : pp::ByteStream {
  const char* in = nullptr;
  size_t n = 0, pos = 0;
  char cur[pp::kLineMax + 8] = {};
  size_t len = 0;
  InForce* force = nullptr;
  int available() override { return static_cast<int>(n - pos); }
  int read() override { return pos < n ? static_cast<uint8_t>(in[pos++]) : -1; }
  size_t write(const uint8_t* d, size_t count) override {
    for (size_t i = 0; i < count; ++i) {
      if (d[i] != '\n') {
        if (len >= pp::kLineMax) fail("reply longer than kLineMax");
        cur[len++] = static_cast<char>(d[i]);
        continue;
      }
      cur[len] = '\0';
      // The acknowledgement of a 'p': its parameters are in force from now on (the board applies a line
      // whole, then answers; the goals it writes after this reply are checked against them).
      if (force->pending && cur[0] == 'A' && cur[1] == ' ') {
        unsigned seq = 0;
        if (std::sscanf(cur + 2, "%u", &seq) == 1 && seq == force->pending_seq) {
          const pp::Command& c = force->pending_cmd;
          for (uint8_t k = 0; k < c.npairs; ++k) force->params.set(pp::Params::find(c.keys[k]), c.values[k]);
          force->pending = false;
        }
      }
      len = 0;
    }
    return count;
  }
};

struct Board;

// The knife MOSFET gate, recording when it went high on the fake clock.
struct KnifeGate : pp::DigitalOut {
  Board* board = nullptr;
  bool high = false;
  uint64_t on_us = 0;
  int32_t max_ms = 0;
  void write(bool h) override;
};

struct Pwm : pp::PwmOut {
  void pulse_us(uint16_t us) override {
    if (us < 500 || us > 2500) fail("hobby-servo pulse outside 0.5-2.5 ms");
  }
};

// The bus as the board's UART sees it: every instruction is checked, then handed to the emulated servos.
struct TapBus : pp::ByteStream {
  pp::emu::EmuBusStream& inner;
  pp::emu::ServoBus& servos;
  InForce& force;
  pp::dxl::Parser parser;
  TapBus(pp::emu::EmuBusStream& b, pp::emu::ServoBus& s, InForce& f) : inner(b), servos(s), force(f) {}
  int available() override { return inner.available(); }
  int read() override { return inner.read(); }
  size_t write(const uint8_t* d, size_t len) override {
    for (size_t i = 0; i < len; ++i)
      if (parser.feed(d[i]) == pp::dxl::Parser::kPacket) check(parser.packet());
    return inner.write(d, len);
  }
  void check(const pp::dxl::Packet& p) {
    if (p.code == pp::dxl::kSyncWrite && p.n >= 2) {
      const uint8_t address = p.params[0], L = p.params[1];
      if (address <= pp::addr::kGoalPosition + 1 && address + L > pp::addr::kGoalPosition) {
        if (address != pp::addr::kGoalPosition || L != 4) fail("goal written in an unexpected layout");
        for (size_t k = 2; k + 1 + L <= p.n; k += 1 + L)
          goal(p.params[k], pp::dxl::le16(&p.params[k + 1]), true, pp::dxl::le16(&p.params[k + 3]));
      }
    } else if (p.code == pp::dxl::kWrite && p.n >= 2) {
      const uint8_t address = p.params[0];
      const size_t L = p.n - 1u;
      if (address <= pp::addr::kGoalPosition + 1 && address + L > pp::addr::kGoalPosition) {
        if (address != pp::addr::kGoalPosition || L < 2) fail("goal written in an unexpected layout");
        goal(p.id, pp::dxl::le16(&p.params[1]), L >= 4, L >= 4 ? pp::dxl::le16(&p.params[3]) : 1);
      }
    }
  }
  void goal(uint8_t id, uint16_t tick, bool has_speed, uint16_t speed) {
    pp::emu::EmulatedServo* s = servos.find(id);
    if (!s) return;  // no servo answers to that id: nothing moves
    ++totals.goals;
    if (has_speed && (speed & 0x3FF) == 0) fail("Moving Speed 0 (full speed) written");
    // A hold: the goal is where the servo is (within the tick the reading was rounded to).
    const double d = static_cast<double>(tick) - s->position_ticks();
    if (d <= 1.0 && d >= -1.0) {
      ++totals.holds;
      return;
    }
    int j = -1;
    for (int k = 0; k < 4 && j < 0; ++k)
      if (force.params.get(static_cast<pp::ParamIndex>(pp::kId1 + k)) == id) j = k;
    if (j < 0) fail("goal written to a servo that is no joint's");
    const pp::ServoModel& m = s->model();  // the servo's own model: what the tick really means
    const int32_t cdeg = pp::ticks_to_cdeg(m, tick);
    const int32_t slack = static_cast<int32_t>(m.span_cdeg / m.resolution) + 1;  // one tick of rounding
    const int32_t lo = force.params.get(static_cast<pp::ParamIndex>(pp::kLo1 + j));
    const int32_t hi = force.params.get(static_cast<pp::ParamIndex>(pp::kHi1 + j));
    if (cdeg < lo - slack || cdeg > hi + slack) {
      std::fprintf(stderr, "joint %d (id %u): goal %d cdeg outside [%d, %d] in force\n", j + 1, id, cdeg, lo,
                   hi);
      fail("servo goal outside the joint limits in force");
    }
  }
};

struct Board {
  pp::emu::ServoBus servos;
  FakeClock clock;
  InForce force;
  HostStream host;
  pp::emu::EmuBusStream raw_bus{servos, 1000000, false};
  TapBus bus{raw_bus, servos, force};
  KnifeGate knife;
  Pwm twist, gripper;
  pp::Controller* ctl = nullptr;
  uint32_t picks = 0;
  alignas(pp::Controller) unsigned char storage[sizeof(pp::Controller)];

  Board() {
    servos.add(*pp::find_model("MX-28"), 1, 1, 0);
    servos.add(*pp::find_model("MX-28"), 2, 1, 0);
    servos.add(*pp::find_model("MX-28"), 3, 1, 0);
    servos.add(*pp::find_model("AX-12A"), 4, 1, 0);
    host.force = &force;
    knife.board = this;
    pp::BoardIo io{host, bus, nullptr, clock, knife, twist, gripper, 1000000};
    ctl = new (storage) pp::Controller(io);
    ctl->begin();
  }
  ~Board() { ctl->~Controller(); }

  // One loop period: the servos move toward their goals for it (the emulator's motion law, on the fake
  // clock), then the controller runs once and the knife is checked.
  uint32_t loops = 0;
  void loop() {
    ++loops;
    clock.us += kLoopUs;
    for (auto& s : servos.servos()) {
      if (!s.reg8(pp::addr::kTorqueEnable)) continue;
      const pp::ServoModel& m = s.model();
      const uint16_t v = s.reg16(pp::addr::kMovingSpeed) & 0x3FF;
      const double rpm = v == 0 ? m.no_load_speed_rpm : v * m.speed_unit_mrpm / 1000.0;
      const double step = rpm * 6.0 * m.resolution / (m.span_cdeg / 100.0) * (kLoopUs * 1e-6);
      const double goal = s.reg16(pp::addr::kGoalPosition), pos = s.position_ticks();
      const double d = goal - pos;
      s.set_position_ticks(d <= step && d >= -step ? goal : pos + (d > 0 ? step : -step));
    }
    ctl->poll();
    totals.picks += ctl->harvest().picks_done() - picks;
    picks = ctl->harvest().picks_done();
    if (knife.high) {
      if (ctl->harvest().phase() != pp::Phase::kCutting) fail("knife on outside the cutting phase");
      const uint64_t on_ms = (clock.us - knife.on_us) / 1000u;
      if (on_ms >= static_cast<uint64_t>(knife.max_ms)) fail("knife still on at knife_max");
    }
  }
};

void KnifeGate::write(bool h) {
  if (h && !high) {
    const pp::Controller& c = *board->ctl;
    if (c.harvest().phase() != pp::Phase::kCutting || !c.harvest().gripper_closed())
      fail("knife switched on outside the cutting phase or with the gripper open");
    on_us = board->clock.us;
    max_ms = board->force.params.get(pp::kKnifeMax);
    ++totals.cuts;
  }
  if (!h && high) {
    const uint64_t on_ms = (board->clock.us - on_us) / 1000u;
    if (on_ms > static_cast<uint64_t>(max_ms) + kLoopUs / 1000u) fail("knife on longer than knife_max");
  }
  high = h;
}

bool same(const pp::Command& a, const pp::Command& b) {
  if (a.cmd != b.cmd || a.seq != b.seq || a.nargs != b.nargs || a.npairs != b.npairs) return false;
  for (uint8_t i = 0; i < a.nargs; ++i)
    if (a.args[i] != b.args[i]) return false;
  for (uint8_t i = 0; i < a.npairs; ++i)
    if (std::strcmp(a.keys[i], b.keys[i]) != 0 || a.values[i] != b.values[i]) return false;
  return true;
}

// parse -> encode -> parse: the board's own writer must produce a line its parser reads as the same command.
void check_roundtrip(const char* line, size_t len) {
  pp::Command c;
  uint16_t seq = 0;
  if (pp::parse_line(line, len, &c, &seq) != pp::LineError::kNone) return;
  pp::LineWriter w;
  w.begin(static_cast<char>(c.cmd), c.seq);
  for (uint8_t i = 0; i < c.nargs; ++i) w.add_int(c.args[i]);
  for (uint8_t i = 0; i < c.npairs; ++i) w.add_kv(c.keys[i], c.values[i]);
  const size_t n = w.finish();
  if (n == 0) fail("a parsed line does not re-encode within kLineMax");
  pp::Command again;
  uint16_t seq2 = 0;
  if (pp::parse_line(w.data(), n - 1, &again, &seq2) != pp::LineError::kNone)
    fail("a re-encoded line does not parse");
  if (!same(c, again)) fail("a re-encoded line parses to another command");
  ++totals.roundtrips;
  // The same text must give the same CRC (the at-most-once cache tells retransmissions by it).
  if (n - 1 == len && std::memcmp(w.data(), line, len) == 0 && again.crc != c.crc) fail("CRC differs");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // 1. The parser alone on the raw bytes, line by line.
  pp::LineFramer framer;
  for (size_t i = 0; i < size; ++i)
    if (framer.feed(data[i]) == pp::LineFramer::kLine) check_roundtrip(framer.line(), framer.length());

  // 2. The controller, line by line, with a fresh board per input (a crash reproduces from its input alone).
  static Board* board = nullptr;
  if (board) board->~Board();
  alignas(Board) static unsigned char storage[sizeof(Board)];
  board = new (storage) Board();
  Board& b = *board;
  ++totals.inputs;
  size_t start = 0;
  int lines = 0;
  while (start < size && lines < kMaxLines && b.loops < kMaxLoops) {
    const uint8_t* nl = static_cast<const uint8_t*>(std::memchr(data + start, '\n', size - start));
    const size_t end = nl ? static_cast<size_t>(nl - data) : size;
    const char* text = reinterpret_cast<const char*>(data + start);
    size_t len = end - start;
    start = end + 1;
    ++lines;
    if (len > 0 && text[0] == '#') {
      int n = 0;
      for (size_t k = 1; k < len && k < 4 && text[k] >= '0' && text[k] <= '9'; ++k)
        n = n * 10 + (text[k] - '0');
      for (int k = 0; k < (n > kMaxIdleLoops ? kMaxIdleLoops : n); ++k) b.loop();
      continue;
    }
    char line[pp::kLineMax + 8];
    if (len > pp::kLineMax + 1) len = pp::kLineMax + 1;  // the framer drops it whole: answered 'toolong'
    std::memcpy(line, text, len);
    if (std::memchr(line, '*', len) == nullptr && len + 5 <= pp::kLineMax) {
      const uint16_t crc = pp::crc16_ccitt(reinterpret_cast<const uint8_t*>(line), len);
      std::snprintf(line + len, 6, "*%04X", crc);
      len += 5;
    }
    check_roundtrip(line, len);
    pp::Command c;
    uint16_t seq = 0;
    if (pp::parse_line(line, len, &c, &seq) == pp::LineError::kNone && c.cmd == pp::Cmd::kParams) {
      b.force.pending = true;
      b.force.pending_seq = c.seq;
      b.force.pending_cmd = c;
    }
    line[len++] = '\n';
    b.host.in = line;
    b.host.n = len;
    b.host.pos = 0;
    for (int k = 0; k < 4 && b.host.pos < b.host.n; ++k) b.loop();
    b.host.n = b.host.pos = 0;
    b.force.pending = false;  // refused, or not a 'p': nothing new in force
    b.host.in = nullptr;
    b.loop();
  }
  return 0;
}
