// The pick sequence's parameters and the arm's joint table, as the host sends them at connect
// ('p SEQ key=value ...', docs/protocol.md). Table-driven: each key has a range and a default; the hash the
// board answers with is FNV-1a 32 over "key=value\n" for every key in table order, so the host can check
// that the board runs exactly the config it sent.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pp {

struct ParamDef {
  const char* key;
  int32_t min;
  int32_t max;
  int32_t initial;
};

enum ParamIndex : uint8_t {
  kId1,
  kId2,
  kId3,
  kId4,
  kModel1,
  kModel2,
  kModel3,
  kModel4,
  kLo1,
  kLo2,
  kLo3,
  kLo4,  // servo angle limits, 0.01 deg
  kHi1,
  kHi2,
  kHi3,
  kHi4,
  kReady1,
  kReady2,
  kReady3,
  kReady4,  // picking-ready pose, servo 0.01 deg
  kBasket1,
  kBasket2,
  kBasket3,
  kBasket4,     // fruit-dropping pose, servo 0.01 deg
  kVmax,        // the fastest any 'c' may ask for, 0.01 deg/s
  kVmode,       // speed of zero / ready / carry / return moves, 0.01 deg/s
  kWatchdogMs,  // no valid command for this long -> hold
  kGripOpen,
  kGripShut,
  kTwistHome,
  kTwistTurn,  // PWM pulse widths, us (0.5-2.5 ms)
  kTClose,
  kTCut,
  kTTwist,
  kTRelease,  // phase durations, ms
  kKnifeMax,  // the knife's maximum on-time, ms
  kArrive,    // a joint has arrived within this many 0.01 deg
  kTMoveMax,  // a carry or return move that takes longer aborts the pick, ms
  kVia2,
  kVia3,
  kVia4,
  kViaOn,  // the tucked carry pose (joints 2-4, servo 0.01 deg) and whether carrying passes through it
  kBaud,   // read-only check: the servo bus baud the board runs
  kCfg,    // the host config's id (first 7 hex digits of its sha256), echoed
  kPins,   // read-only check: the board's wiring (knife, twist, gripper, DXL DIR pin; 2 digits each)
  kParamCount
};

extern const ParamDef kParamDefs[kParamCount];

class Params {
 public:
  Params();
  int32_t get(ParamIndex i) const { return values_[i]; }
  // Finds a key; returns kParamCount when unknown.
  static ParamIndex find(const char* key);
  // Range check only; the caller applies a whole line or nothing.
  static bool in_range(ParamIndex i, int32_t v);
  void set(ParamIndex i, int32_t v) { values_[i] = v; }
  uint32_t hash() const;
  // Cross-field checks (limits ordered, poses inside limits, cut within the knife's on-time). Returns the
  // index of the first inconsistent key, or kParamCount when all agree.
  ParamIndex inconsistent() const;

 private:
  int32_t values_[kParamCount];
};

}  // namespace pp
