// The latching stop (docs/protocol.md, "The stop latches"): after 'x', and from boot, every motion line is
// refused with 'N SEQ stopped' until the reset line 'u'; the reset itself writes nothing to the servos.
// IEC 60204-1 9.2.5.3: the reset of an emergency stop is a separate act and starts nothing.
#include <gtest/gtest.h>

#include <cstdio>
#include <deque>
#include <string>
#include <vector>

#include "board_doubles.hpp"
#include "bus_stream.hpp"
#include "controller.hpp"
#include "crc16.hpp"
#include "servo_emu.hpp"

using namespace pp;
using namespace pp::emu;
using namespace pp::test;

namespace {

// The bus as the controller sees it, with every instruction it put on the wire counted: a goal is written
// only by WRITE_DATA (0x03) or SYNC_WRITE (0x83) starting at Goal Position (addr 30).
struct CountingBus : ByteStream {
  EmuBusStream& inner;
  std::vector<uint8_t> wire;
  explicit CountingBus(EmuBusStream& s) : inner(s) {}
  int available() override { return inner.available(); }
  int read() override { return inner.read(); }
  void flush() override { inner.flush(); }
  size_t write(const uint8_t* d, size_t n) override {
    wire.insert(wire.end(), d, d + n);
    return inner.write(d, n);
  }
  int goal_writes() const {
    int n = 0;
    for (size_t i = 0; i + 5 < wire.size(); ++i) {
      const bool header = wire[i] == 0xFF && wire[i + 1] == 0xFF;
      const uint8_t inst = wire[i + 4];
      if (header && (inst == 0x03 || inst == 0x83) && wire[i + 5] == addr::kGoalPosition) ++n;
    }
    return n;
  }
};

// A board straight out of begin(), with the host's parameters sent (so motion is refused for the stop, not
// for missing parameters).
struct FreshBoard {
  ServoBus servos;
  HostFifo host;
  Gate knife;
  Pwm twist, gripper;
  MonotonicClock clock;
  EmuBusStream emu_bus{servos, 1000000};
  CountingBus bus{emu_bus};
  Controller* ctl = nullptr;
  alignas(Controller) unsigned char storage[sizeof(Controller)];
  std::string boot;
  FreshBoard() {
    servos.add(*find_model("MX-28"), 1, 1, 0);
    servos.add(*find_model("MX-28"), 2, 1, 0);
    servos.add(*find_model("MX-28"), 3, 1, 0);
    servos.add(*find_model("AX-12A"), 4, 1, 0);
    BoardIo io{host, bus, nullptr, clock, knife, twist, gripper, 1000000};
    ctl = new (storage) Controller(io);
    ctl->begin();
    boot = take_line();
    EXPECT_EQ(send("p 60000 cfg=0 t_close=10 t_cut=10 t_twist=10 t_release=10").substr(0, 8), "A 60000 ");
  }
  ~FreshBoard() { ctl->~Controller(); }
  std::string send(const std::string& body) {
    for (char c : with_crc(body) + "\n") host.in.push_back(static_cast<uint8_t>(c));
    return take_line();
  }
  std::string take_line() {
    for (int i = 0; i < 2000 && host.out.find('\n') == std::string::npos; ++i) ctl->poll();
    const size_t nl = host.out.find('\n');
    if (nl == std::string::npos) return "";
    std::string line = host.out.substr(0, nl);
    host.out.erase(0, nl + 1);
    const size_t star = line.rfind('*');
    return star == std::string::npos ? line : line.substr(0, star);
  }
  uint16_t goal(int id) { return servos.find(static_cast<uint8_t>(id))->reg16(addr::kGoalPosition); }
  int flags_of_status(int seq) {
    const std::string s = send("s " + std::to_string(seq));
    // "A SEQ PHASE FLAGS ...": the fourth token
    std::vector<std::string> tok;
    for (size_t i = 0; i <= s.size();) {
      size_t j = s.find(' ', i);
      if (j == std::string::npos) j = s.size();
      tok.push_back(s.substr(i, j - i));
      i = j + 1;
    }
    EXPECT_EQ(tok[0], "A") << s;
    return tok.size() > 3 ? std::stoi(tok[3], nullptr, 16) : -1;
  }
};

// Every motion line the protocol has, with and without its optional pose (docs/protocol.md's table).
const std::vector<std::string>& motion_bodies() {
  static const std::vector<std::string> lines = {
      "c %d 1000 1000 -1000 1000 9000", "d %d", "d %d 0 0 -1000 0", "z %d", "r %d",
      "r %d 1000 1000 -1000 1000",      "b %d",
  };
  return lines;
}

std::string numbered(const std::string& fmt, int seq) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), fmt.c_str(), seq);
  return buf;
}

// Sends every motion line and expects each refused for the stop, with no goal register written at all.
void expect_every_motion_refused(FreshBoard& b, int first_seq) {
  const uint16_t g[4] = {b.goal(1), b.goal(2), b.goal(3), b.goal(4)};
  const int writes = b.bus.goal_writes();
  int seq = first_seq;
  for (const auto& fmt : motion_bodies()) {
    const std::string line = numbered(fmt, seq);
    EXPECT_EQ(b.send(line), "N " + std::to_string(seq) + " stopped") << line;
    ++seq;
  }
  EXPECT_EQ(b.bus.goal_writes(), writes);
  for (int id = 1; id <= 4; ++id) EXPECT_EQ(b.goal(id), g[id - 1]) << "servo " << id;
  EXPECT_EQ(b.ctl->harvest().phase(), Phase::kIdle);
  EXPECT_FALSE(b.knife.high);
}

}  // namespace

TEST(Latch, TheBoardBootsStopped) {
  FreshBoard b;
  EXPECT_EQ(b.boot.substr(0, 4), "B 0 ");
  EXPECT_EQ(b.flags_of_status(1) & kFlagStopped, kFlagStopped);
  expect_every_motion_refused(b, 10);
  // the stop is not a fault: status, version and parameters still answer while it holds
  EXPECT_EQ(b.send("v 30").substr(0, 5), "A 30 ");
  EXPECT_EQ(b.send("p 31 vmode=2000").substr(0, 5), "A 31 ");
  EXPECT_EQ(b.flags_of_status(32) & kFlagStopped, kFlagStopped);
}

TEST(Latch, EveryMotionLetterIsRefusedAfterAStop) {
  FreshBoard b;
  ASSERT_EQ(b.send("u 1").substr(0, 4), "A 1 ");
  ASSERT_EQ(b.send("c 2 1000 1000 -1000 1000 9000").substr(0, 4), "A 2 ");
  EXPECT_EQ(b.goal(1), 2048 + 114);  // 10 deg on an MX-28: the reset let motion through
  ASSERT_EQ(b.send("x 3").substr(0, 4), "A 3 ");
  EXPECT_EQ(b.flags_of_status(4) & kFlagStopped, kFlagStopped);
  expect_every_motion_refused(b, 10);
  // refused again and again: a refusal does not wear the latch off
  expect_every_motion_refused(b, 20);
  EXPECT_EQ(b.flags_of_status(30) & kFlagStopped, kFlagStopped);
}

TEST(Latch, AStopIsNotClearedByTheNextMotionLine) {
  // Without any reset: 'x', then the motion letters one after the other; none may run.
  FreshBoard b;
  ASSERT_EQ(b.send("x 1").substr(0, 4), "A 1 ");
  expect_every_motion_refused(b, 2);
  EXPECT_EQ(b.flags_of_status(20) & kFlagStopped, kFlagStopped);
}

TEST(Latch, ResetWritesNoGoalAndThenMotionRuns) {
  FreshBoard b;
  const uint16_t g1 = b.goal(1);
  const int writes = b.bus.goal_writes();
  const std::string a = b.send("u 5");
  ASSERT_EQ(a.substr(0, 4), "A 5 ");
  EXPECT_EQ(b.bus.goal_writes(), writes);  // the reset moved nothing: no goal on the wire
  EXPECT_EQ(b.goal(1), g1);
  EXPECT_EQ(b.flags_of_status(6) & kFlagStopped, 0);
  // the arm still holds where it was (the boot hold): the reset starts nothing
  EXPECT_EQ(b.flags_of_status(7) & kFlagHold, kFlagHold);
  ASSERT_EQ(b.send("z 8").substr(0, 4), "A 8 ");
  EXPECT_EQ(b.bus.goal_writes(), writes + 1);
  ASSERT_EQ(b.send("r 9 1000 1000 -1000 1000").substr(0, 4), "A 9 ");
  EXPECT_EQ(b.goal(1), 2048 + 114);
}

TEST(Latch, ResetAfterAStopDuringMotionLeavesTheHoldInPlace) {
  FreshBoard b;
  ASSERT_EQ(b.send("u 1").substr(0, 4), "A 1 ");
  ASSERT_EQ(b.send("c 2 9000 9000 -15000 0 500").substr(0, 4), "A 2 ");  // a slow, long move
  ASSERT_EQ(b.send("x 3").substr(0, 4), "A 3 ");
  const uint16_t held = b.goal(1);
  EXPECT_NE(held, 3072);  // the stop held short of the target
  const int writes = b.bus.goal_writes();
  ASSERT_EQ(b.send("u 4").substr(0, 4), "A 4 ");
  EXPECT_EQ(b.bus.goal_writes(), writes);
  EXPECT_EQ(b.goal(1), held);  // the old move does not resume
}

TEST(Latch, ARetransmittedResetGetsTheSameReplyAndIsNotRunAgain) {
  FreshBoard b;
  std::vector<std::string> ran;  // every line the controller executed (the emulator's exec log hook)
  b.ctl->set_exec_hook(
      [](void* ctx, const char* line, size_t len) {
        static_cast<std::vector<std::string>*>(ctx)->emplace_back(line, len);
      },
      &ran);
  const std::string first = b.send("u 40");
  ASSERT_EQ(first.substr(0, 5), "A 40 ");
  const std::string again = b.send("u 40");  // the host's retry after a lost acknowledgement
  EXPECT_EQ(again, first);
  ASSERT_EQ(ran.size(), 1u);
  EXPECT_EQ(ran[0].substr(0, 5), "u 40*");
  ASSERT_EQ(b.send("x 41").substr(0, 5), "A 41 ");
  // a new reset after the stop has a new seq: it is a second deliberate act, and it runs
  ASSERT_EQ(b.send("u 42").substr(0, 5), "A 42 ");
  EXPECT_EQ(ran.size(), 3u);
  EXPECT_EQ(b.flags_of_status(43) & kFlagStopped, 0);
}

TEST(Latch, ResetTakesNoArguments) {
  FreshBoard b;
  EXPECT_EQ(b.send("u 1 0"), "N 1 args");
  EXPECT_EQ(b.flags_of_status(2) & kFlagStopped, kFlagStopped);
}

TEST(Latch, TheRebootedBoardIsStoppedAgain) {
  // A reset board that reboots (a new Controller over the same servos) is stopped again.
  FreshBoard b;
  ASSERT_EQ(b.send("u 1").substr(0, 4), "A 1 ");
  ASSERT_EQ(b.send("c 2 1000 1000 -1000 1000 9000").substr(0, 4), "A 2 ");
  b.ctl->~Controller();
  BoardIo io{b.host, b.bus, nullptr, b.clock, b.knife, b.twist, b.gripper, 1000000};
  b.ctl = new (b.storage) Controller(io);
  b.ctl->begin();
  EXPECT_EQ(b.take_line().substr(0, 4), "B 0 ");
  ASSERT_EQ(b.send("p 3 cfg=0").substr(0, 4), "A 3 ");
  EXPECT_EQ(b.flags_of_status(4) & kFlagStopped, kFlagStopped);
  expect_every_motion_refused(b, 10);
}
