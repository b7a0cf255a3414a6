#include "knife.hpp"

namespace pp {

bool Knife::on(uint32_t now_ms, bool gripper_closed, bool cutting_phase, uint32_t max_on_ms) {
  if (!gripper_closed || !cutting_phase || max_on_ms == 0) {
    ++refusals_;
    off();
    return false;
  }
  if (!on_) since_ = now_ms;
  max_on_ = max_on_ms;
  on_ = true;
  gate_.write(true);
  return true;
}

bool Knife::tick(uint32_t now_ms) {
  if (on_ && static_cast<uint32_t>(now_ms - since_) >= max_on_) {
    off();
    return true;
  }
  return false;
}

}  // namespace pp
