#include <gtest/gtest.h>

#include <vector>

#include "board_doubles.hpp"
#include "harvest.hpp"

using namespace pp;
using namespace pp::test;

namespace {
struct Arm : ArmMotion {
  int32_t target[4] = {};
  bool at_target = false;
  int moves = 0;
  bool move_to(const int32_t* p, int32_t) override {
    for (int i = 0; i < 4; ++i) target[i] = p[i];
    at_target = false;
    ++moves;
    return true;
  }
  bool arrived(int32_t) override { return at_target; }
  void present(int32_t* out) override {
    for (int i = 0; i < 4; ++i) out[i] = here[i];
  }
  int32_t here[4] = {100, 200, -300, 400};
};
struct Rig {
  Gate gate;
  Pwm twist, gripper;
  Arm arm;
  Knife knife{gate};
  Harvest h{knife, twist, gripper, arm};
  Params p;
};
}  // namespace

TEST(Harvest, RunsThePaperSequenceInOrder) {
  Rig r;
  r.h.home_tools(r.p);
  EXPECT_EQ(r.gripper.us, r.p.get(kGripOpen));
  uint32_t t = 1000;
  ASSERT_TRUE(r.h.start_pick(t, r.p, nullptr));
  std::vector<Phase> seen{r.h.phase()};
  bool knife_seen_open_gripper = false;
  bool finished = false;
  for (; t < 60000 && !finished; t += 10) {
    if (r.h.phase() == Phase::kCarrying && t % 500 == 0) r.arm.at_target = true;  // the arm gets there
    if (r.h.phase() == Phase::kReturning && t % 500 == 0) r.arm.at_target = true;
    finished = r.h.step(t, r.p);
    if (r.gate.high && !r.h.gripper_closed()) knife_seen_open_gripper = true;
    if (r.h.phase() != seen.back()) seen.push_back(r.h.phase());
  }
  ASSERT_TRUE(finished);
  const std::vector<Phase> expect{Phase::kClosing,   Phase::kCutting,   Phase::kTwisting, Phase::kCarrying,
                                  Phase::kReleasing, Phase::kReturning, Phase::kDone};
  EXPECT_EQ(seen, expect);
  EXPECT_FALSE(knife_seen_open_gripper);
  EXPECT_FALSE(r.gate.high);
  EXPECT_EQ(r.h.picks_done(), 1u);
  EXPECT_EQ(r.gripper.us, r.p.get(kGripOpen));
  EXPECT_EQ(r.twist.us, r.p.get(kTwistHome));
  for (int j = 0; j < 4; ++j) EXPECT_EQ(r.arm.target[j], r.arm.here[j]);  // came back to where it began
}

TEST(Harvest, CarriesThroughTheTuckedPoseAndReturnsToTheGivenPose) {
  Rig r;
  r.p.set(kViaOn, 1);
  r.p.set(kVia2, 4400);
  r.p.set(kVia3, -13300);
  r.p.set(kVia4, -100);
  r.p.set(kBasket1, -8000);
  const int32_t ret[4] = {500, 600, -700, 800};
  uint32_t t = 0;
  ASSERT_TRUE(r.h.start_pick(t, r.p, ret));
  std::vector<std::vector<int32_t>> targets;
  int last_moves = 0;
  bool finished = false;
  for (; t < 100000 && !finished; t += 10) {
    if (r.arm.moves != last_moves) {
      last_moves = r.arm.moves;
      targets.emplace_back(r.arm.target, r.arm.target + 4);
    }
    if (t % 200 == 0) r.arm.at_target = true;
    finished = r.h.step(t, r.p);
  }
  ASSERT_EQ(r.h.phase(), Phase::kDone);
  const std::vector<std::vector<int32_t>> expect{
      {100, 4400, -13300, -100},   {-8000, 4400, -13300, -100}, {-8000, 0, 0, 0},        // carry
      {-8000, 4400, -13300, -100}, {500, 4400, -13300, -100},   {500, 600, -700, 800}};  // return
  EXPECT_EQ(targets, expect);
}

TEST(Harvest, KnifeRunsOnlyDuringTheCutForTCut) {
  Rig r;
  uint32_t t = 0;
  r.h.start_pick(t, r.p, nullptr);
  uint32_t on_ms = 0;
  for (; t < 5000; t += 1) {
    r.h.step(t, r.p);
    if (r.gate.high) {
      ++on_ms;
      EXPECT_EQ(r.h.phase(), Phase::kCutting);
      EXPECT_EQ(r.gripper.us, r.p.get(kGripShut));
    }
  }
  EXPECT_NEAR(on_ms, static_cast<uint32_t>(r.p.get(kTCut)), 2u);
}

TEST(Harvest, KnifeMaximumOnTimeAbortsThePick) {
  Rig r;
  r.p.set(kTCut, 5000);
  r.p.set(kKnifeMax, 300);  // inconsistent on purpose: the knife itself must still stop at 300 ms
  uint32_t t = 0;
  r.h.start_pick(t, r.p, nullptr);
  uint32_t knife_off_at = 0;
  bool finished = false;
  for (; t < 3000 && !finished; ++t) {
    finished = r.h.step(t, r.p);
    if (!r.gate.high && r.h.phase() == Phase::kAborted && !knife_off_at) knife_off_at = t;
  }
  ASSERT_TRUE(finished);
  EXPECT_EQ(r.h.phase(), Phase::kAborted);
  EXPECT_STREQ(r.h.abort_reason(), "knife_timeout");
  EXPECT_FALSE(r.gate.high);
  const uint32_t cut_start = static_cast<uint32_t>(r.p.get(kTClose));
  EXPECT_NEAR(knife_off_at, cut_start + 300, 2u);
}

TEST(Harvest, KnifeInterlockNeedsClosedGripperAndCutPhase) {
  Gate g;
  Knife k(g);
  EXPECT_FALSE(k.on(0, false, true, 1000));
  EXPECT_FALSE(g.high);
  EXPECT_FALSE(k.on(0, true, false, 1000));
  EXPECT_FALSE(g.high);
  EXPECT_TRUE(k.on(0, true, true, 1000));
  EXPECT_TRUE(g.high);
  EXPECT_EQ(k.refusals(), 2u);
}

TEST(Harvest, AbortKillsTheKnifeAtOnce) {
  Rig r;
  uint32_t t = 0;
  r.h.start_pick(t, r.p, nullptr);
  while (r.h.phase() != Phase::kCutting) r.h.step(++t, r.p);
  ASSERT_TRUE(r.gate.high);
  r.h.abort("stop");
  EXPECT_FALSE(r.gate.high);
  EXPECT_EQ(r.h.phase(), Phase::kAborted);
  EXPECT_TRUE(r.h.step(++t, r.p));  // reports the end once
  EXPECT_FALSE(r.h.step(++t, r.p));
}

TEST(Harvest, MoveThatNeverArrivesAborts) {
  Rig r;
  uint32_t t = 0;
  r.h.start_drop(t, r.p);
  bool finished = false;
  while (!finished && t < 100000) finished = r.h.step(t += 10, r.p);
  EXPECT_EQ(r.h.phase(), Phase::kAborted);
  EXPECT_STREQ(r.h.abort_reason(), "move_timeout");
  EXPECT_NEAR(t, static_cast<uint32_t>(r.p.get(kTMoveMax)), 10u);
}
