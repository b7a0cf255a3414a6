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

bool Harvest::start_pick(uint32_t now_ms, const Params& p) {
  if (running()) return false;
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
      int32_t pose[4];
      for (int j = 0; j < 4; ++j) pose[j] = p.get(static_cast<ParamIndex>(kBasket1 + j));
      if (!arm_.move_to(pose, p.get(kVmode))) abort("bus");
      break;
    }
    case Phase::kReleasing:
      set_gripper(static_cast<uint16_t>(p.get(kGripOpen)), false);
      set_twist(static_cast<uint16_t>(p.get(kTwistHome)));
      break;
    case Phase::kReturning: {
      int32_t pose[4];
      for (int j = 0; j < 4; ++j) pose[j] = p.get(static_cast<ParamIndex>(kReady1 + j));
      if (!arm_.move_to(pose, p.get(kVmode))) abort("bus");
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
        if (arm_.arrived(p.get(kArrive))) {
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
