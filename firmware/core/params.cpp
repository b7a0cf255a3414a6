#include "params.hpp"

#include <cstring>

namespace pp {

// Defaults: the paper's arm (ids 1-3 MX-28, 4 AX-12A; configs/paper.toml) at a cautious speed.
const ParamDef kParamDefs[kParamCount] = {
    {"id1", 0, 253, 1},
    {"id2", 0, 253, 2},
    {"id3", 0, 253, 3},
    {"id4", 0, 253, 4},
    {"mdl1", 0, 65535, 29},
    {"mdl2", 0, 65535, 29},
    {"mdl3", 0, 65535, 29},
    {"mdl4", 0, 65535, 12},
    {"lo1", -18000, 18000, -9000},
    {"lo2", -18000, 18000, -9000},
    {"lo3", -18000, 18000, -15000},
    {"lo4", -15000, 15000, -15000},
    {"hi1", -18000, 18000, 9000},
    {"hi2", -18000, 18000, 9000},
    {"hi3", -18000, 18000, 0},
    {"hi4", -15000, 15000, 14971},  // AX-12A tick 1023
    {"rdy1", -18000, 18000, 0},
    {"rdy2", -18000, 18000, 0},
    {"rdy3", -18000, 18000, 0},
    {"rdy4", -15000, 15000, 0},
    {"bsk1", -18000, 18000, 0},
    {"bsk2", -18000, 18000, 0},
    {"bsk3", -18000, 18000, 0},
    {"bsk4", -15000, 15000, 0},
    {"vmax", 100, 70000, 9000},
    {"vmode", 100, 70000, 3000},
    {"wdt_ms", 50, 10000, 500},
    {"grip_open", 500, 2500, 1000},
    {"grip_shut", 500, 2500, 2000},
    {"twist_home", 500, 2500, 1500},
    {"twist_turn", 500, 2500, 2500},
    {"t_close", 0, 10000, 400},
    {"t_cut", 0, 10000, 800},
    {"t_twist", 0, 10000, 500},
    {"t_release", 0, 10000, 400},
    {"knife_max", 100, 10000, 2000},
    {"arrive", 10, 2000, 200},
    {"t_move_max", 500, 60000, 10000},
    {"via2", -18000, 18000, 0},
    {"via3", -18000, 18000, 0},
    {"via4", -15000, 15000, 0},
    {"via_on", 0, 1, 0},
    {"baud", 7843, 1000000, 1000000},
    {"cfg", 0, 0x0FFFFFFF, 0},
    {"pins", 0, 99999999, 6070822},
};

Params::Params() {
  for (int i = 0; i < kParamCount; ++i) values_[i] = kParamDefs[i].initial;
}

ParamIndex Params::find(const char* key) {
  for (int i = 0; i < kParamCount; ++i)
    if (std::strcmp(kParamDefs[i].key, key) == 0) return static_cast<ParamIndex>(i);
  return kParamCount;
}

bool Params::in_range(ParamIndex i, int32_t v) {
  return i < kParamCount && v >= kParamDefs[i].min && v <= kParamDefs[i].max;
}

uint32_t Params::hash() const {
  uint32_t h = 2166136261u;  // FNV-1a 32
  auto mix = [&h](char c) {
    h ^= static_cast<uint8_t>(c);
    h *= 16777619u;
  };
  for (int i = 0; i < kParamCount; ++i) {
    for (const char* p = kParamDefs[i].key; *p; ++p) mix(*p);
    mix('=');
    char tmp[12];
    int n = 0;
    int32_t v = values_[i];
    uint32_t u = v < 0 ? static_cast<uint32_t>(-(v + 1)) + 1u : static_cast<uint32_t>(v);
    do {
      tmp[n++] = static_cast<char>('0' + u % 10);
      u /= 10;
    } while (u);
    if (v < 0) mix('-');
    while (n) mix(tmp[--n]);
    mix('\n');
  }
  return h;
}

ParamIndex Params::inconsistent() const {
  for (int j = 0; j < 4; ++j) {
    const auto lo = static_cast<ParamIndex>(kLo1 + j);
    const auto hi = static_cast<ParamIndex>(kHi1 + j);
    if (values_[lo] >= values_[hi]) return hi;
    const auto rdy = static_cast<ParamIndex>(kReady1 + j);
    if (values_[rdy] < values_[lo] || values_[rdy] > values_[hi]) return rdy;
    const auto bsk = static_cast<ParamIndex>(kBasket1 + j);
    if (values_[bsk] < values_[lo] || values_[bsk] > values_[hi]) return bsk;
    if (j >= 1 && values_[kViaOn]) {
      const auto via = static_cast<ParamIndex>(kVia2 + j - 1);
      if (values_[via] < values_[lo] || values_[via] > values_[hi]) return via;
    }
    for (int k = j + 1; k < 4; ++k)
      if (values_[kId1 + j] == values_[kId1 + k]) return static_cast<ParamIndex>(kId1 + k);
  }
  if (values_[kTCut] > values_[kKnifeMax]) return kTCut;
  if (values_[kVmode] > values_[kVmax]) return kVmode;
  return kParamCount;
}

}  // namespace pp
