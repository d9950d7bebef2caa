#pragma once
// What one sample carries through the tracer besides its rays: the counts of rays it traced,
// the View's state of the scene it sees (the time that places dynamic objects, the volumes'
// isovalues) and its own random stream (stochastic soft shadows). Each render thread owns its contexts, so nothing here is shared.

#include <cstdint>

#include "scene/scene_state.h"
#include "util/splitmix64.h"

namespace frameless {

struct RayCounts {
  uint64_t primary = 0;
  uint64_t shadow = 0;
  uint64_t secondary = 0;
  uint64_t total() const { return primary + shadow + secondary; }
  RayCounts& operator+=(const RayCounts& o) {
    primary += o.primary;
    shadow += o.shadow;
    secondary += o.secondary;
    return *this;
  }
};

struct SampleContext {
  RayCounts counts;
  SceneState state;
  SplitMix64 random;  // reseeded per sample from its pixel and visit, so images reproduce
};

}  // namespace frameless
