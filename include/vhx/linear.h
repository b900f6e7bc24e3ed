// vhx: tile-wise linear expansion ("Lin 3D exp") of sparse disparity hints.
//
// Semantics: ../shared/spec/EXPANSION.md section 2. Each pass cuts the map into
// W x W tiles from the top-left corner and replaces each tile P with
// dense(dense(P)): rows with >= 2 hints are interpolated, then columns.
#pragma once

#include <vector>

#include "vhx/backend.h"
#include "vhx/stats.h"
#include "vhx/status.h"
#include "vhx/views.h"

namespace vhx {

struct LinearOptions {
  std::vector<int> tiles{8, 16};  // tile sizes, applied in this order; each >= 1
  bool extrapolate = true;        // beyond the outer hints copy them (numpy.interp)
  bool border_tiles = false;      // also process the partial tiles at the right/bottom
};

// Expands `hints` into `out` (same shape). `out` may be the same buffer as
// `hints`. On error nothing is written. stats->nodes is the number of input
// hints, stats->filled the pixels newly written; stats->edges is 0.
Status linear_expand(ConstHintMapView hints, HintMapView out, const LinearOptions& options,
                     ExpandStats* stats = nullptr, Backend backend = Backend::kCpu);

}  // namespace vhx
