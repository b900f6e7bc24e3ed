// vhx: statistics every backend returns, equal everywhere.
#pragma once

#include <cstdint>

namespace vhx {

struct ExpandStats {
  std::uint64_t nodes = 0;   // hints in the input
  std::uint64_t edges = 0;   // graph edges (graph expansion only)
  std::uint64_t filled = 0;  // pixels newly written

  ExpandStats& operator+=(const ExpandStats& o) {
    nodes += o.nodes;
    edges += o.edges;
    filled += o.filled;
    return *this;
  }
  bool operator==(const ExpandStats& o) const {
    return nodes == o.nodes && edges == o.edges && filled == o.filled;
  }
  bool operator!=(const ExpandStats& o) const { return !(*this == o); }
};

}  // namespace vhx
