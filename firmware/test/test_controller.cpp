// The controller against emulated servos (real register memories, real wire time at 1 Mbps).
#include <gtest/gtest.h>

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

// The controller's clock: the monotonic clock plus a jump the test makes (the emulated servos and the wire
// keep real time; the watchdog, the pick's phases and the knife's on-time follow this clock).
struct TestClock : Clock {
  uint64_t jump_us = 0;
  uint32_t millis() override { return static_cast<uint32_t>((now_us() + jump_us) / 1000u); }
  uint32_t micros() override { return static_cast<uint32_t>(now_us() + jump_us); }
  void advance_ms(uint32_t ms) { jump_us += ms * 1000ull; }
};

struct Board {
  ServoBus servos;
  HostFifo host;
  Gate knife;
  Pwm twist, gripper;
  TestClock clock;
  EmuBusStream bus{servos, 1000000};
  Controller* ctl = nullptr;
  std::vector<std::string> executed;  // every line the controller ran (its exec hook, as the emulator logs)
  alignas(Controller) unsigned char storage[sizeof(Controller)];
  Board() {
    servos.add(*find_model("MX-28"), 1, 1, 0);
    servos.add(*find_model("MX-28"), 2, 1, 0);
    servos.add(*find_model("MX-28"), 3, 1, 0);
    servos.add(*find_model("AX-12A"), 4, 1, 0);
    BoardIo io{host, bus, nullptr, clock, knife, twist, gripper, 1000000};
    ctl = new (storage) Controller(io);
    ctl->set_exec_hook([](void* self, const char* line,
                          size_t len) { static_cast<Board*>(self)->executed.emplace_back(line, len); },
                       this);
    ctl->begin();
    EXPECT_EQ(take_line().substr(0, 4), "B 0 ");
    EXPECT_EQ(send("c 1 0 0 0 0 100"), "N 1 param none");  // nothing moves before the host's params
    EXPECT_EQ(send("p 60000 cfg=0").substr(0, 8), "A 60000 ");
    EXPECT_EQ(send("u 60001").substr(0, 8), "A 60001 ");  // the board boots stopped (test_latch.cpp)
  }
  ~Board() { ctl->~Controller(); }
  // Sends one line, polls until one reply line arrives; returns it without its CRC.
  std::string send_raw(const std::string& raw) {
    for (char c : raw) host.in.push_back(static_cast<uint8_t>(c));
    return take_line();
  }
  std::string send(const std::string& body) { return send_raw(with_crc(body) + "\n"); }
  std::string take_line() {
    for (int i = 0; i < 2000 && host.out.find('\n') == std::string::npos; ++i) ctl->poll();
    const size_t nl = host.out.find('\n');
    if (nl == std::string::npos) return "";
    std::string line = host.out.substr(0, nl);
    host.out.erase(0, nl + 1);
    const size_t star = line.rfind('*');
    EXPECT_NE(star, std::string::npos);
    char crc[8];
    std::snprintf(crc, sizeof(crc), "%04X", crc16_ccitt(reinterpret_cast<const uint8_t*>(line.data()), star));
    EXPECT_EQ(line.substr(star + 1), crc) << line;
    return line.substr(0, star);
  }
  uint16_t goal(int id) { return servos.find(static_cast<uint8_t>(id))->reg16(addr::kGoalPosition); }
  int executed_count(char letter) const {
    int n = 0;
    for (const auto& l : executed) n += !l.empty() && l[0] == letter;
    return n;
  }
  // Polls until the pick's 'D' report, feeding the watchdog with 's' as the host does; returns the report.
  std::string finish_pick(int max_polls = 4000) {
    for (int i = 0; i < max_polls; ++i) {
      const std::string line = send("s 60001");
      if (line.rfind("D ", 0) == 0) {
        take_line();  // the status that followed it
        return line;
      }
    }
    return "";
  }
};

}  // namespace

TEST(Controller, VersionAndParamsHash) {
  Board b;
  auto v = split(b.send("v 1"));
  ASSERT_GE(v.size(), 13u);
  EXPECT_EQ(v[0], "A");
  EXPECT_EQ(v[1], "1");
  EXPECT_EQ(v[2], "idle");
  EXPECT_EQ(v[12], "fw=0.1.0");
  EXPECT_EQ(v[13], "proto=1");
  const std::string hash_before = v[14];
  auto p = split(b.send("p 2 t_cut=900 knife_max=2500"));
  EXPECT_EQ(p[0], "A");
  EXPECT_NE(p[12], hash_before);
  EXPECT_EQ(p[13], "ok=1");
  // The documented hash, computed here (not by Params::hash): FNV-1a 32 over "key=value\n" for every key
  // of the table in order, with the values the board now holds (the table's defaults, and the two sent).
  auto fnv = [](int32_t t_cut, int32_t knife_max) {
    uint32_t h = 2166136261u;
    for (int i = 0; i < kParamCount; ++i) {
      int32_t v = kParamDefs[i].initial;
      if (i == kTCut) v = t_cut;
      if (i == kKnifeMax) v = knife_max;
      const std::string kv = std::string(kParamDefs[i].key) + "=" + std::to_string(v) + "\n";
      for (const char ch : kv) h = (h ^ static_cast<uint8_t>(ch)) * 16777619u;
    }
    char out[16];
    std::snprintf(out, sizeof(out), "hash=%08x", h);
    return std::string(out);
  };
  EXPECT_EQ(p[12], fnv(900, 2500));
  EXPECT_EQ(hash_before, fnv(kParamDefs[kTCut].initial, kParamDefs[kKnifeMax].initial));
}

TEST(Controller, ParamsLineIsAllOrNothing) {
  Board b;
  const std::string before = split(b.send("v 1"))[14];
  EXPECT_EQ(b.send("p 2 t_cut=900 nosuch=1"), "N 2 param nosuch");
  EXPECT_EQ(b.send("p 3 t_cut=900 vmax=0"), "N 3 range vmax");
  EXPECT_EQ(b.send("p 4 baud=57600"), "N 4 param baud");
  EXPECT_EQ(split(b.send("v 5"))[14], before);
}

TEST(Controller, ControlMovesAndAcknowledgesWithPositions) {
  Board b;
  auto a = split(b.send("c 10 4500 0 -9000 1000 9000"));
  ASSERT_EQ(a[0], "A");
  EXPECT_EQ(a[1], "10");
  // goals: MX-28 45 deg = 2048 + 512; elbow -90 deg = 2048 - 1024; AX-12A 10 deg = 512 + 34
  EXPECT_EQ(b.goal(1), 2560);
  EXPECT_EQ(b.goal(2), 2048);
  EXPECT_EQ(b.goal(3), 1024);
  EXPECT_EQ(b.goal(4), 546);
  // the speed bound: the largest move (elbow, 90 deg) at 90 deg/s; the waist at half that
  const uint16_t v3 = b.servos.find(3)->reg16(addr::kMovingSpeed);
  const uint16_t v1 = b.servos.find(1)->reg16(addr::kMovingSpeed);
  EXPECT_EQ(v3, speed_value(*find_model("MX-28"), 9000));
  EXPECT_NEAR(v1, v3 / 2.0, 1.0);
  // error bytes present and zero
  for (int i = 8; i < 12; ++i) EXPECT_EQ(a[i], "00");
}

TEST(Controller, OutOfRangeOrCorruptMovesNothing) {
  Board b;
  b.send("c 1 1000 1000 -1000 1000 9000");
  const uint16_t g1 = b.goal(1), g3 = b.goal(3);
  EXPECT_EQ(b.send("c 2 1000 1000 500 1000 9000"), "N 2 range 3");    // elbow above 0 (eq. 21)
  EXPECT_EQ(b.send("c 3 9001 1000 -1000 1000 9000"), "N 3 range 1");  // waist beyond its limit
  EXPECT_EQ(b.send("c 4 1000 1000 -1000 1000 90000"), "N 4 range speed");
  EXPECT_EQ(b.send("c 5 1000 1000 -1000 1000 0"), "N 5 range speed");
  EXPECT_EQ(b.send_raw("c 6 2000 1000 -1000 1000 9000*0000\n"), "N 0 crc");
  std::string good = with_crc("c 7 2000 1000 -1000 1000 9000");
  good[4] = '3';  // one corrupted digit: 3000 instead of 2000
  EXPECT_EQ(b.send_raw(good + "\n"), "N 0 crc");
  EXPECT_EQ(b.send(std::string("c 8 2000 1000 -1000 1000 9000 ") + std::string(120, '1')), "N 0 toolong");
  EXPECT_EQ(b.goal(1), g1);
  EXPECT_EQ(b.goal(3), g3);
  EXPECT_EQ(b.ctl->bad_lines(), 3u);
}

TEST(Controller, RetransmittedHarvestRunsOnce) {
  Board b;
  b.send("p 1 t_close=20 t_cut=20 t_twist=20 t_release=20");
  const std::string first = b.send("d 9");
  ASSERT_EQ(first.substr(0, 4), "A 9 ");
  const std::string again = b.send("d 9");  // the host's retry after a lost ack
  EXPECT_EQ(again, first);
  EXPECT_EQ(b.executed_count('d'), 1);  // answered from the cache, not run again
  // the harvest finishes (the arm reaches the basket and ready poses)
  ASSERT_EQ(b.finish_pick().substr(0, 10), "D 9 done 1");
  EXPECT_EQ(b.ctl->harvest().picks_done(), 1u);
  EXPECT_EQ(b.executed_count('d'), 1);
}

TEST(Controller, AStatusBetweenAHarvestAndItsRetryKeepsTheCachedReply) {
  // 's' is never cached: a retry after a status poll is still answered from the cache.
  Board b;
  b.send("p 1 t_close=20 t_cut=20 t_twist=20 t_release=20");
  const std::string first = b.send("d 9");
  ASSERT_EQ(first.substr(0, 4), "A 9 ");
  ASSERT_EQ(b.send("s 10").substr(0, 5), "A 10 ");
  EXPECT_EQ(b.send("d 9"), first);
  EXPECT_EQ(b.executed_count('d'), 1);
}

TEST(Controller, AHarvestRetriedAfterAnotherCachedLineIsNotRecognised) {
  // The board remembers only its last reply: after 'c 10' (refused busy, and cached) a resent 'd 9' is a new
  // line to it. While the pick runs it is refused busy, so no second harvest starts; once the pick has ended
  // nothing on the board would stop it, which is why the host never resends a 'd' after another line
  // (link/transport.py; tests/test_lower_link.py).
  Board b;
  b.send("p 1 t_close=20 t_cut=20 t_twist=20 t_release=20");
  ASSERT_EQ(b.send("d 9").substr(0, 4), "A 9 ");
  EXPECT_EQ(b.send("c 10 0 0 0 0 100"), "N 10 busy");
  EXPECT_EQ(b.send("d 9"), "N 9 busy");
  EXPECT_EQ(b.executed_count('d'), 1);
  ASSERT_EQ(b.finish_pick().substr(0, 10), "D 9 done 1");
  EXPECT_EQ(b.ctl->harvest().picks_done(), 1u);
}

TEST(Controller, ANewLineThatReusesASeqIsExecuted) {
  // A host that restarted may reuse the seq of the board's last reply: only an identical line is a retry.
  Board b;
  ASSERT_EQ(b.send("c 77 1000 1000 -1000 1000 9000").substr(0, 5), "A 77 ");
  EXPECT_EQ(b.goal(1), 2048 + 114);
  ASSERT_EQ(b.send("c 77 2000 1000 -1000 1000 9000").substr(0, 5), "A 77 ");
  EXPECT_EQ(b.goal(1), 2048 + 228);  // 20 deg = 227.6 ticks
}

TEST(Controller, WatchdogHoldsTheArmWhenTheHostFallsSilent) {
  Board b;
  // wdt_ms = 10 s on the controller's clock, which the test moves: the real time the test itself takes
  // (well under a second) cannot trigger it, and the jump decides when it must.
  b.send("p 1 wdt_ms=10000");
  auto a = split(b.send("c 2 9000 9000 -15000 0 500"));  // a slow, long move
  ASSERT_EQ(a[0], "A");
  EXPECT_FALSE(b.ctl->holding());
  b.clock.advance_ms(9000);
  for (int i = 0; i < 20; ++i) b.ctl->poll();
  EXPECT_FALSE(b.ctl->holding()) << "held before wdt_ms of silence";
  EXPECT_EQ(b.ctl->watchdog_holds(), 0u);
  b.clock.advance_ms(1000);
  b.ctl->poll();
  ASSERT_TRUE(b.ctl->holding()) << "not held after wdt_ms of silence";
  EXPECT_EQ(b.ctl->watchdog_holds(), 1u);
  // held: the goal is where the servo was, not where it was going
  const auto* s1 = b.servos.find(1);
  EXPECT_NE(s1->reg16(addr::kGoalPosition), 3072);
  EXPECT_NEAR(s1->reg16(addr::kGoalPosition), s1->reg16(addr::kPresentPosition), 3);
  auto st = split(b.send("s 3"));
  EXPECT_EQ(std::stoi(st[3], nullptr, 16) & kFlagHold, kFlagHold);
}

TEST(Controller, OverloadHoldsAndRefusesMotionUntilCleared) {
  Board b;
  b.send("c 1 1000 1000 -1000 1000 9000");
  b.servos.find(2)->inject(dxl::kErrOverload);
  auto st = split(b.send("s 2"));
  EXPECT_EQ(st[9], "20");  // servo 2's error byte: overload
  EXPECT_EQ(std::stoi(st[3], nullptr, 16) & kFlagFault, kFlagFault);
  EXPECT_EQ(b.send("c 3 2000 1000 -1000 1000 9000"), "N 3 fault");
  EXPECT_EQ(b.send("d 4"), "N 4 fault");
  EXPECT_EQ(b.servos.find(2)->reg8(addr::kTorqueEnable), 0);  // Alarm Shutdown dropped its torque
  b.servos.find(2)->clear_faults();
  st = split(b.send("s 5"));
  EXPECT_EQ(std::stoi(st[3], nullptr, 16) & kFlagFault, 0);
  EXPECT_EQ(b.servos.find(2)->reg8(addr::kTorqueEnable), 1);
  EXPECT_EQ(b.send("c 6 2000 1000 -1000 1000 9000").substr(0, 4), "A 6 ");
}

TEST(Controller, StopKillsTheKnifeFirst) {
  Board b;
  b.send("p 1 t_close=10 t_cut=5000 knife_max=6000");
  b.send("d 2");
  b.clock.advance_ms(10);  // t_close has passed: the next loop closes the gripper and starts the cut
  b.ctl->poll();
  ASSERT_TRUE(b.knife.high);
  ASSERT_EQ(b.ctl->harvest().phase(), Phase::kCutting);
  b.host.out.clear();
  b.knife.bus = &b.bus;
  const uint64_t bus_before_stop = b.bus.bytes_on_wire();
  const std::string r = b.send("x 3");
  EXPECT_FALSE(b.knife.high);
  // first: the gate went low before the stop put anything on the servo bus (the hold's reads and writes)
  EXPECT_EQ(b.knife.bus_bytes_at_low, bus_before_stop);
  EXPECT_GT(b.bus.bytes_on_wire(), bus_before_stop);
  // the abort report and the stop's ack, in either order
  std::string all = r + "\n" + b.take_line();
  EXPECT_NE(all.find("D 2 aborted stop"), std::string::npos) << all;
  EXPECT_NE(all.find("A 3 aborted"), std::string::npos) << all;
}

TEST(Controller, MissingServoIsNamed) {
  ServoBus servos;
  HostFifo host;
  Gate knife;
  Pwm twist, gripper;
  MonotonicClock clock;
  servos.add(*find_model("MX-28"), 1, 1, 0);
  servos.add(*find_model("MX-28"), 2, 1, 0);
  servos.add(*find_model("MX-28"), 3, 1, 0);  // no wrist on the bus
  EmuBusStream bus(servos, 1000000);
  BoardIo io{host, bus, nullptr, clock, knife, twist, gripper, 1000000};
  Controller ctl(io);
  ctl.begin();
  for (const char ch : with_crc("p 9 cfg=0") + "\n" + with_crc("c 1 0 0 0 0 100") + "\n")
    host.in.push_back(static_cast<uint8_t>(ch));
  for (int i = 0; i < 100 && host.out.find("A 9 ") == std::string::npos; ++i) ctl.poll();
  host.out.clear();
  for (int i = 0; i < 100 && host.out.find('\n') == std::string::npos; ++i) ctl.poll();
  EXPECT_EQ(host.out.substr(0, 12), "N 1 servo 4*");
}

TEST(Controller, AParamsLineNamingAnotherServoModelMovesNothing) {
  // mdl1=12 (AX-12A) while servo 1 is an MX-28: AX-12A ticks on an MX-28 mean another angle (tick 512 is
  // -135 deg there). The board must not write goals to a servo whose model it has not confirmed.
  Board b;
  ASSERT_EQ(b.send("c 1 1000 1000 -1000 1000 9000").substr(0, 4), "A 1 ");
  const uint16_t g1 = b.goal(1);
  const std::string r = b.send("p 2 mdl1=12");
  ASSERT_EQ(r.substr(0, 4), "A 2 ") << r;
  EXPECT_EQ(b.goal(1), g1);
  EXPECT_EQ(b.send("c 3 0 0 0 0 100"), "N 3 servo 1");
  EXPECT_EQ(b.goal(1), g1);
}

TEST(Controller, APickThatBeganOutsideNarrowedLimitsComesBackInsideThem) {
  // The arm sits at waist 15 deg; a 'p' narrows the waist to +-5 deg; a pick without a return pose comes
  // back to where it began clamped into the limits in force, never to 15 deg.
  Board b;
  b.send("p 1 t_close=20 t_cut=20 t_twist=20 t_release=20 vmode=9000");
  ASSERT_EQ(b.send("c 2 1500 0 0 0 9000").substr(0, 4), "A 2 ");
  for (int i = 0; i < 4000 && b.servos.find(1)->reg16(addr::kPresentPosition) != b.goal(1); ++i)
    b.send("s 3");
  ASSERT_EQ(b.servos.find(1)->reg16(addr::kPresentPosition), b.goal(1));
  ASSERT_EQ(b.send("p 4 lo1=-500 hi1=500").substr(0, 4), "A 4 ");
  ASSERT_EQ(b.send("d 5").substr(0, 4), "A 5 ");
  uint16_t lo = 0, hi = 0;
  ASSERT_TRUE(cdeg_to_ticks(*find_model("MX-28"), -500, &lo));
  ASSERT_TRUE(cdeg_to_ticks(*find_model("MX-28"), 500, &hi));
  const uint16_t start_tick = b.goal(1);
  int goals_seen = 0;
  std::string done;
  for (int i = 0; i < 4000 && done.empty(); ++i) {
    const std::string line = b.send("s 6");
    if (line.rfind("D ", 0) == 0) done = line;
    const uint16_t g = b.goal(1);
    if (g != start_tick) ++goals_seen;
    EXPECT_TRUE(g == start_tick || (g >= lo && g <= hi)) << "waist goal tick " << g;
  }
  ASSERT_EQ(done.substr(0, 10), "D 5 done 1");
  EXPECT_GT(goals_seen, 0);
  EXPECT_EQ(b.goal(1), hi);  // back at the nearest pose inside: +5 deg
}

TEST(Controller, ParametersAreRefusedWhileAPickRuns) {
  // A pick's poses were checked against the limits it started with; a 'p' in the middle is refused.
  Board b;
  b.send("p 1 t_close=5000");
  ASSERT_EQ(b.send("d 2").substr(0, 4), "A 2 ");
  const std::string hash = split(b.send("v 3"))[14];
  EXPECT_EQ(b.send("p 4 lo1=-500 hi1=500"), "N 4 busy");
  EXPECT_EQ(split(b.send("v 5"))[14], hash);  // nothing changed
  std::string stop = b.send("x 6");
  stop += "\n" + b.take_line();  // the ack, then the abort report
  EXPECT_NE(stop.find("D 2 aborted stop"), std::string::npos) << stop;
  EXPECT_EQ(b.send("p 7 lo1=-500 hi1=500").substr(0, 4), "A 7 ");
}
