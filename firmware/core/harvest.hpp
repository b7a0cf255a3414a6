// The one-button harvest ('d', paper 2.8.3) and the fruit-dropping mode ('b') as a state machine:
//   closing -> cutting -> twisting -> carrying -> releasing -> returning -> done     (pick)
//   carrying -> releasing -> done                                                    (drop)
// any phase -> aborted on stop, watchdog, servo fault, knife over-time or a move that never arrives.
// Phase names are palmpick.robots.base.PICK_PHASES. No heap, no blocking: step() is called every loop.
#pragma once

#include <cstdint>

#include "hal.hpp"
#include "knife.hpp"
#include "params.hpp"

namespace pp {

enum class Phase : uint8_t {
  kIdle,
  kClosing,
  kCutting,
  kTwisting,
  kCarrying,
  kReleasing,
  kReturning,
  kDone,
  kAborted
};
const char* phase_name(Phase p);

// What the sequence needs of the arm.
class ArmMotion {
 public:
  virtual ~ArmMotion() = default;
  virtual bool move_to(const int32_t* servo_cdeg, int32_t speed_cdeg_s) = 0;  // false: bus failure
  virtual bool arrived(int32_t tolerance_cdeg) = 0;
  virtual void present(int32_t* servo_cdeg) = 0;
};

class Harvest {
 public:
  Harvest(Knife& knife, PwmOut& twist, PwmOut& gripper, ArmMotion& arm);
  void home_tools(const Params& p);  // gripper open, twist home: the boot state
  // return_pose: where the pick comes back to (servo 0.01 deg); null: where it began.
  bool start_pick(uint32_t now_ms, const Params& p, const int32_t* return_pose);
  bool start_drop(uint32_t now_ms, const Params& p);
  // Advances the sequence; returns true exactly once when it finishes (done or aborted).
  bool step(uint32_t now_ms, const Params& p);
  void abort(const char* reason);
  bool running() const;
  Phase phase() const { return phase_; }
  const char* abort_reason() const { return reason_; }
  bool gripper_closed() const { return gripper_closed_; }
  uint16_t gripper_us() const { return grip_us_; }
  uint16_t twist_us() const { return twist_us_; }
  uint32_t picks_done() const { return picks_; }
  bool finished_pending() const { return finished_; }

 private:
  void enter(Phase ph, uint32_t now_ms, const Params& p);
  void set_gripper(uint16_t us, bool closed);
  void set_twist(uint16_t us);
  void plan(const int32_t* from, const int32_t* to, const Params& p);  // waypoints via the tucked pose
  bool next_waypoint(const Params& p);                                 // false: bus failure

  Knife& knife_;
  PwmOut& twist_;
  PwmOut& gripper_;
  ArmMotion& arm_;
  Phase phase_ = Phase::kIdle;
  bool is_drop_ = false;
  bool gripper_closed_ = false;
  bool finished_ = false;
  uint16_t grip_us_ = 0;
  uint16_t twist_us_ = 0;
  uint32_t entered_ = 0;
  uint32_t picks_ = 0;
  const char* reason_ = "";
  int32_t return_[4] = {};
  int32_t path_[3][4] = {};
  uint8_t path_len_ = 0;
  uint8_t path_pos_ = 0;
};

}  // namespace pp
