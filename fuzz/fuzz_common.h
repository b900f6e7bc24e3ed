// Shared by the fuzz targets: after a decoder accepted an input, the core
// must expand the map without fault, and its outputs must keep the spec's
// invariants (only 0 or finite positive values; input hints unchanged).
#pragma once

#include <cmath>
#include <cstdlib>

#include "vhx/graph.h"
#include "vhx/linear.h"
#include "vhx/views.h"

namespace vhx_fuzz {

// A finding: abort so that libFuzzer keeps the input.
inline void require(bool ok) {
  if (!ok) std::abort();
}

inline void expand_and_check(const vhx::HintMap& m) {
  if (m.values().size() > 4096) return;  // keep each run fast
  vhx::HintMap g(m.rows(), m.cols()), l(m.rows(), m.cols());
  vhx::ExpandStats gs, ls;
  vhx::GraphOptions go;
  go.radius = 6.f;
  require(vhx::graph_expand(m.view(), nullptr, g.view(), go, &gs).ok());
  require(vhx::linear_expand(m.view(), l.view(), vhx::LinearOptions{}, &ls).ok());
  std::uint64_t hints = 0;
  for (std::size_t k = 0; k < m.values().size(); ++k) {
    const float in = m.values()[k];
    const bool hint = in > 0.f && std::isfinite(in);
    hints += hint;
    for (float out : {g.values()[k], l.values()[k]}) {
      require(out == 0.f || (out > 0.f && std::isfinite(out)));
      if (hint) require(out == in);
    }
  }
  require(gs.nodes == hints && ls.nodes == hints);
}

}  // namespace vhx_fuzz
