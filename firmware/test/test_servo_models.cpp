#include <gtest/gtest.h>

#include "servo_models.hpp"

using namespace pp;

TEST(ServoModels, ResolutionAndSpanDifferPerModel) {
  const ServoModel* mx = find_model("MX-28");
  const ServoModel* ax = find_model("AX-12A");
  ASSERT_TRUE(mx && ax);
  EXPECT_EQ(mx->model_number, 29);
  EXPECT_EQ(ax->model_number, 12);
  // MX-28: 360 deg / 4096 ticks; AX-12A: 300 deg / 1024 ticks (not 360 for every model).
  EXPECT_EQ(ticks_to_cdeg(*mx, 2048), 0);
  EXPECT_EQ(ticks_to_cdeg(*mx, 3072), 9000);
  EXPECT_EQ(ticks_to_cdeg(*mx, 0), -18000);
  EXPECT_EQ(ticks_to_cdeg(*ax, 512), 0);
  EXPECT_EQ(ticks_to_cdeg(*ax, 1023), 14971);  // 511 * 300 / 1024 = 149.71 deg
  uint16_t t = 0;
  EXPECT_FALSE(cdeg_to_ticks(*ax, 15000, &t));  // +150 deg would be tick 1024: the AX-12A ends at 1023
  ASSERT_TRUE(cdeg_to_ticks(*ax, -15000, &t));
  EXPECT_EQ(t, 0);
}

TEST(ServoModels, TicksRoundTripWithinHalfATick) {
  for (const char* name : {"MX-28", "AX-12A"}) {
    const ServoModel* m = find_model(name);
    for (uint16_t tick = 0; tick < m->resolution; ++tick) {
      uint16_t back = 0;
      ASSERT_TRUE(cdeg_to_ticks(*m, ticks_to_cdeg(*m, tick), &back)) << name << " " << tick;
      ASSERT_EQ(back, tick) << name;
    }
  }
}

TEST(ServoModels, OutOfSpanIsRefused) {
  uint16_t t = 0;
  EXPECT_FALSE(cdeg_to_ticks(*find_model("AX-12A"), 15100, &t));  // beyond the 300 deg span
  EXPECT_FALSE(cdeg_to_ticks(*find_model("AX-12A"), -15100, &t));
  EXPECT_FALSE(cdeg_to_ticks(*find_model("MX-28"), 18000, &t));  // tick 4096 does not exist
}

TEST(ServoModels, MovingSpeedUnits) {
  const ServoModel* mx = find_model("MX-28");
  const ServoModel* ax = find_model("AX-12A");
  // 10 units x 0.114 rpm = 1.14 rpm = 6.84 deg/s
  EXPECT_EQ(speed_value(*mx, 684), 10);
  EXPECT_EQ(speed_value(*ax, 666), 10);  // 0.111 rpm -> 6.66 deg/s
  EXPECT_EQ(speed_value(*mx, 0), 1);     // never 0: 0 is "no speed control"
  EXPECT_EQ(speed_value(*mx, 10000000), 1023);
  EXPECT_EQ(speed_cdeg_s(*mx, 10), 684u);
}

TEST(ServoModels, BaudRegister) {
  uint8_t v = 0;
  ASSERT_TRUE(register_from_baud(1000000, &v));
  EXPECT_EQ(v, 1);
  ASSERT_TRUE(register_from_baud(57600, &v));
  EXPECT_EQ(v, 34);  // 2 M / 35 = 57,143
  ASSERT_TRUE(register_from_baud(115200, &v));
  EXPECT_EQ(v, 16);
  ASSERT_TRUE(register_from_baud(9600, &v));
  EXPECT_EQ(v, 207);
  EXPECT_EQ(baud_from_register(1), 1000000u);
}

TEST(ServoModels, ControlTablesHaveTheAddressesTheCoreUses) {
  for (const char* name : {"MX-28", "AX-12A"}) {
    const ServoModel* m = find_model(name);
    for (uint8_t a : {addr::kModelNumber, addr::kId, addr::kBaudRate, addr::kReturnDelay, addr::kCwLimit,
                      addr::kCcwLimit, addr::kMaxTorque, addr::kTorqueEnable, addr::kGoalPosition,
                      addr::kMovingSpeed, addr::kPresentPosition, addr::kMoving}) {
      EXPECT_NE(find_item(*m, a), nullptr) << name << " addr " << int(a);
    }
    EXPECT_EQ(find_item(*m, addr::kPresentPosition)->access, kRO);
    EXPECT_EQ(find_item(*m, addr::kGoalPosition)->max, m->resolution - 1);
  }
  EXPECT_EQ(find_item(*find_model("MX-28"), addr::kBaudRate)->initial, 34);  // ships at 57,600
  EXPECT_EQ(find_item(*find_model("AX-12A"), addr::kBaudRate)->initial, 1);  // ships at 1 M
}
