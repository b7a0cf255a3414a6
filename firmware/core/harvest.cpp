#include "harvest.hpp"

namespace pp {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::kIdle:
      return "idle";
    case Phase::kClosing:
      return "closing";
    case Phase::kCutting:
      return "cutting";
    case Phase::kTwisting:
      return "twisting";
    case Phase::kCarrying:
      return "carrying";
    case Phase::kReleasing:
      return "releasing";
    case Phase::kReturning:
      return "returning";
    case Phase::kDone:
      return "done";
    case Phase::kAborted:
      return "aborted";
  }
  return "idle";
}

Harvest::Harvest(Knife& knife, PwmOut& twist, PwmOut& gripper, ArmMotion& arm)
    : knife_(knife), twist_(twist), gripper_(gripper), arm_(arm) {}

void Harvest::set_gripper(uint16_t us, bool closed) {
  // LDX-335MG: 0.5-2.5 ms (paper 2.1); params are range-checked, this clamp guards the output itself.
  if (us < 500) us = 500;
  if (us > 2500) us = 2500;
  gripper_.pulse_us(us);
  grip_us_ = us;
  gripper_closed_ = closed;
}

void Harvest::set_twist(uint16_t us) {
  if (us < 500) us = 500;
  if (us > 2500) us = 2500;
  twist_.pulse_us(us);
  twist_us_ = us;
}

void Harvest::home_tools(const Params& p) {
  knife_.off();
  set_gripper(static_cast<uint16_t>(p.get(kGripOpen)), false);
  set_twist(static_cast<uint16_t>(p.get(kTwistHome)));
}

bool Harvest::running() const {
  return phase_ != Phase::kIdle && phase_ != Phase::kDone && phase_ != Phase::kAborted;
}

bool Harvest::start_pick(uint32_t now_ms, const Params& p, const int32_t* return_pose) {
  if (running()) return false;
  if (return_pose) {
    for (int j = 0; j < 4; ++j) return_[j] = return_pose[j];
  } else {
    arm_.present(return_);
  }
  is_drop_ = false;
  finished_ = false;
  reason_ = "";
  enter(Phase::kClosing, now_ms, p);
  return true;
}

bool Harvest::start_drop(uint32_t now_ms, const Params& p) {
  if (running()) return false;
  is_drop_ = true;
  finished_ = false;
  reason_ = "";
  enter(Phase::kCarrying, now_ms, p);
  return true;
}

void Harvest::abort(const char* reason) {
  knife_.off();  // first, always
  if (!running()) return;
  reason_ = reason;
  phase_ = Phase::kAborted;
  finished_ = true;
}

void Harvest::enter(Phase ph, uint32_t now_ms, const Params& p) {
  phase_ = ph;
  entered_ = now_ms;
  switch (ph) {
    case Phase::kClosing:
      set_gripper(static_cast<uint16_t>(p.get(kGripShut)), false);  // closed once t_close has passed
      break;
    case Phase::kCutting:
      if (!knife_.on(now_ms, gripper_closed_, true, static_cast<uint32_t>(p.get(kKnifeMax))))
        abort("interlock");
      break;
    case Phase::kTwisting:
      knife_.off();
      set_twist(static_cast<uint16_t>(p.get(kTwistTurn)));
      break;
    case Phase::kCarrying: {
      // fruit -> (fruit's waist, tucked) -> (drop waist, tucked) -> drop: the gripper leaves the tree
      // backwards and up instead of sweeping through it (control/pick.py does the same in the simulator)
      int32_t here[4], drop[4];
      arm_.present(here);
      for (int j = 0; j < 4; ++j) drop[j] = p.get(static_cast<ParamIndex>(kBasket1 + j));
      plan(here, drop, p);
      if (!next_waypoint(p)) abort("bus");
      break;
    }
    case Phase::kReleasing:
      set_gripper(static_cast<uint16_t>(p.get(kGripOpen)), false);
      set_twist(static_cast<uint16_t>(p.get(kTwistHome)));
      break;
    case Phase::kReturning: {
      int32_t drop[4];
      for (int j = 0; j < 4; ++j) drop[j] = p.get(static_cast<ParamIndex>(kBasket1 + j));
      plan(drop, return_, p);
      if (!next_waypoint(p)) abort("bus");
      break;
    }
    case Phase::kDone:
      if (!is_drop_) ++picks_;
      finished_ = true;
      break;
    default:
      break;
  }
}

void Harvest::plan(const int32_t* from, const int32_t* to, const Params& p) {
  path_len_ = 0;
  path_pos_ = 0;
  if (p.get(kViaOn)) {
    const int32_t waists[2] = {from[0], to[0]};
    for (const int32_t waist : waists) {
      int32_t* w = path_[path_len_++];
      w[0] = waist;
      for (int j = 1; j < 4; ++j) w[j] = p.get(static_cast<ParamIndex>(kVia2 + j - 1));
    }
  }
  for (int j = 0; j < 4; ++j) path_[path_len_][j] = to[j];
  ++path_len_;
}

bool Harvest::next_waypoint(const Params& p) {
  return arm_.move_to(path_[path_pos_++], p.get(kVmode));
}

bool Harvest::step(uint32_t now_ms, const Params& p) {
  if (knife_.tick(now_ms)) abort("knife_timeout");
  if (running()) {
    const uint32_t in_phase = now_ms - entered_;
    switch (phase_) {
      case Phase::kClosing:
        if (in_phase >= static_cast<uint32_t>(p.get(kTClose))) {
          gripper_closed_ = true;
          enter(Phase::kCutting, now_ms, p);
        }
        break;
      case Phase::kCutting:
        if (in_phase >= static_cast<uint32_t>(p.get(kTCut))) enter(Phase::kTwisting, now_ms, p);
        break;
      case Phase::kTwisting:
        if (in_phase >= static_cast<uint32_t>(p.get(kTTwist))) enter(Phase::kCarrying, now_ms, p);
        break;
      case Phase::kCarrying:
      case Phase::kReturning:
        if (arm_.arrived(p.get(kArrive)) && path_pos_ < path_len_) {
          if (!next_waypoint(p)) abort("bus");
        } else if (arm_.arrived(p.get(kArrive))) {
          enter(phase_ == Phase::kCarrying ? Phase::kReleasing : Phase::kDone, now_ms, p);
        } else if (in_phase >= static_cast<uint32_t>(p.get(kTMoveMax))) {
          abort("move_timeout");
        }
        break;
      case Phase::kReleasing:
        if (in_phase >= static_cast<uint32_t>(p.get(kTRelease)))
          enter(is_drop_ ? Phase::kDone : Phase::kReturning, now_ms, p);
        break;
      default:
        break;
    }
  }
  if (finished_) {
    finished_ = false;
    return true;
  }
  return false;
}

}  // namespace pp
