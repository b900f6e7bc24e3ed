// An independent reference for the graph expansion, written for the tests:
// every pair is tested (O(N^2)), and every pixel takes the value of the
// minimum-key edge that covers it. It shares only the spec's per-edge
// arithmetic with the library.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <vector>

#include "cpu/graph_cpu.h"
#include "detail/expansion_math.h"
#include "detail/validate.h"

namespace vhx_test {

inline void brute_force_edges(const std::vector<vhx::detail::NodeRef>& nodes,
                              const vhx::detail::EdgeParams& p, vhx::detail::EdgeList* out) {
  std::uint32_t pos = 0;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    for (std::size_t j = i + 1; j < nodes.size(); ++j) {
      const vhx::detail::EdgeTest t = vhx::detail::test_edge(nodes[i], nodes[j], p);
      if (!t.pass) continue;
      out->i.push_back(static_cast<std::uint32_t>(i));
      out->j.push_back(static_cast<std::uint32_t>(j));
      out->key.push_back(vhx::detail::edge_key(t, pos++, p.length2d));
    }
  }
}

// The expansion of frame 0 by the oracle, with its statistics.
inline vhx::HintMap oracle_expand(const vhx::HintMap& hints, const vhx::Image* image,
                                  const vhx::GraphOptions& options, vhx::ExpandStats* stats) {
  vhx::ImageView iv;
  if (image != nullptr) iv = image->view();
  const vhx::detail::EdgeParams p = vhx::detail::edge_params(options, image ? &iv : nullptr);
  const std::vector<vhx::detail::NodeRef> nodes =
      vhx::detail::extract_nodes(hints.view(), p.gate ? &iv : nullptr, 0);
  vhx::detail::EdgeList edges;
  brute_force_edges(nodes, p, &edges);
  const int rows = hints.rows(), cols = hints.cols();
  std::vector<std::uint64_t> owner(static_cast<std::size_t>(rows) * cols,
                                   std::numeric_limits<std::uint64_t>::max());
  vhx::HintMap out(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) out.at(r, c) = vhx::detail::sanitize(hints.at(r, c));
  }
  for (std::size_t e = 0; e < edges.key.size(); ++e) {
    const auto& a = nodes[edges.i[e]];
    const auto& b = nodes[edges.j[e]];
    const int dr = b.r - a.r, dc = b.c - a.c, n = std::max(std::abs(dr), std::abs(dc));
    for (int m = 1; m < n; ++m) {
      const int r = a.r + vhx::detail::line_offset(dr, n, m);
      const int c = a.c + vhx::detail::line_offset(dc, n, m);
      if (out.at(r, c) > 0.f) continue;  // an input hint
      std::uint64_t& o = owner[static_cast<std::size_t>(r) * cols + c];
      o = std::min(o, edges.key[e]);
    }
  }
  std::uint64_t filled = 0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::uint64_t k = owner[static_cast<std::size_t>(r) * cols + c];
      if (k == std::numeric_limits<std::uint64_t>::max()) continue;
      const std::size_t e = static_cast<std::size_t>(k & 0xffffffffu);
      const auto& a = nodes[edges.i[e]];
      const auto& b = nodes[edges.j[e]];
      const int dr = b.r - a.r, dc = b.c - a.c, n = std::max(std::abs(dr), std::abs(dc));
      const int m = std::abs(dr) >= std::abs(dc) ? std::abs(r - a.r) : std::abs(c - a.c);
      out.at(r, c) = vhx::detail::line_value(a.d, vhx::detail::fsub(b.d, a.d), m, n);
      ++filled;
    }
  }
  if (stats != nullptr) *stats = vhx::ExpandStats{nodes.size(), edges.key.size(), filled};
  return out;
}

}  // namespace vhx_test
