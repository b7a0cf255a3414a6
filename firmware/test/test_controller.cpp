// The controller against emulated servos (real register memories, real wire time at 1 Mbps).
#include <gtest/gtest.h>

#include <deque>
#include <string>
#include <vector>

#include "bus_stream.hpp"
#include "controller.hpp"
#include "crc16.hpp"
#include "servo_emu.hpp"

using namespace pp;
using namespace pp::emu;

namespace {

struct Fifo : ByteStream {
  std::deque<uint8_t> in;
  std::string out;
  int available() override { return static_cast<int>(in.size()); }
  int read() override {
    if (in.empty()) return -1;
    const int c = in.front();
    in.pop_front();
    return c;
  }
  size_t write(const uint8_t* d, size_t n) override {
    out.append(reinterpret_cast<const char*>(d), n);
    return n;
  }
};
struct Gate : DigitalOut {
  bool high = false;
  void write(bool h) override { high = h; }
};
struct Pwm : PwmOut {
  uint16_t us = 0;
  void pulse_us(uint16_t v) override { us = v; }
};

std::string with_crc(const std::string& body) {
  char tail[8];
  std::snprintf(tail, sizeof(tail), "*%04X",
                crc16_ccitt(reinterpret_cast<const uint8_t*>(body.data()), body.size()));
  return body + tail;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> t;
  size_t i = 0;
  while (i < s.size()) {
    size_t j = s.find(' ', i);
    if (j == std::string::npos) j = s.size();
    t.push_back(s.substr(i, j - i));
    i = j + 1;
  }
  return t;
}

struct Board {
  ServoBus servos;
  Fifo host;
  Gate knife;
  Pwm twist, gripper;
  MonotonicClock clock;
  EmuBusStream bus{servos, 1000000};
  Controller* ctl = nullptr;
  alignas(Controller) unsigned char storage[sizeof(Controller)];
  Board() {
    servos.add(*find_model("MX-28"), 1, 1, 0);
    servos.add(*find_model("MX-28"), 2, 1, 0);
    servos.add(*find_model("MX-28"), 3, 1, 0);
    servos.add(*find_model("AX-12A"), 4, 1, 0);
    BoardIo io{host, bus, nullptr, clock, knife, twist, gripper, 1000000};
    ctl = new (storage) Controller(io);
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
  Params expect;
  expect.set(kTCut, 900);
  expect.set(kKnifeMax, 2500);
  char h[16];
  std::snprintf(h, sizeof(h), "hash=%08x", expect.hash());
  EXPECT_EQ(p[12], h);
  char h0[16];
  std::snprintf(h0, sizeof(h0), "hash=%08x", Params().hash());
  EXPECT_EQ(hash_before, h0);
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
  // the harvest finishes (the arm reaches the basket and ready poses)
  std::string done;
  int harvests_seen = 0;
  for (int i = 0; i < 400 && done.empty(); ++i) {
    const std::string line = b.send("s 10");
    if (line.rfind("D 9 ", 0) == 0) done = line;
    if (line.find(" closing ") != std::string::npos) ++harvests_seen;
  }
  EXPECT_EQ(b.ctl->harvest().picks_done(), 1u);
  ASSERT_EQ(done.substr(0, 11), "D 9 done 1");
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
  b.send("p 1 wdt_ms=100");
  auto a = split(b.send("c 2 9000 9000 -15000 0 500"));  // a slow, long move
  ASSERT_EQ(a[0], "A");
  EXPECT_FALSE(b.ctl->holding());
  const uint64_t t0 = now_us();
  while (!b.ctl->holding() && now_us() - t0 < 1000000) b.ctl->poll();
  ASSERT_TRUE(b.ctl->holding());
  EXPECT_GE(now_us() - t0, 90000u);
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
  const uint64_t t0 = now_us();
  while (!b.knife.high && now_us() - t0 < 500000) b.ctl->poll();
  ASSERT_TRUE(b.knife.high);
  b.host.out.clear();
  const std::string r = b.send("x 3");
  EXPECT_FALSE(b.knife.high);
  // the abort report and the stop's ack, in either order
  std::string all = r + "\n" + b.take_line();
  EXPECT_NE(all.find("D 2 aborted stop"), std::string::npos) << all;
  EXPECT_NE(all.find("A 3 aborted"), std::string::npos) << all;
}

TEST(Controller, MissingServoIsNamed) {
  ServoBus servos;
  Fifo host;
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
