// vhx internal: the pieces of the CPU graph expansion, exposed to the tests.
#pragma once

#include <cstdint>
#include <vector>

#include "detail/expansion_math.h"
#include "vhx/views.h"

namespace vhx {
namespace detail {

// The hint pixels of frame `frame`, in row-major order (their node numbers).
std::vector<NodeRef> extract_nodes(ConstHintMapView hints, const ImageView* image, int frame);

// Edges in (i, j) order: endpoints and rank key (see edge_key).
struct EdgeList {
  std::vector<std::uint32_t> i;
  std::vector<std::uint32_t> j;
  std::vector<std::uint64_t> key;
  void clear() {
    i.clear();
    j.clear();
    key.clear();
  }
};

// Appends to `out` every edge among `nodes` that passes the spec's test, found
// with a nanoflann k-d tree over the (row, col, disparity) points, numbered
// from `first_position` on in (i, j) order. Stops storing (but keeps counting)
// once `out` holds `budget` edges. Returns the number of edges found.
std::uint64_t find_edges_kdtree(const std::vector<NodeRef>& nodes, const EdgeParams& params,
                                std::uint64_t first_position, std::uint64_t budget, EdgeList* out);

// Sorts rank keys ascending. The keys must come in ascending order of their
// low 32 bits (the edge positions, as find_edges_kdtree stores them): the
// radix sort orders only the high halves, stably.
void sort_keys(std::vector<std::uint64_t>* keys);

// Draws the edges of `edges` (as find_edges_kdtree stores them) into `out`
// (frame 0, holding the sanitised input: 0 but at the nodes), shortest rank
// first, into pixels that are neither a node nor drawn by an earlier edge;
// returns the pixels written. Sorts edges->key in place (rank order after
// the call).
std::uint64_t rasterise_edges(const std::vector<NodeRef>& nodes, EdgeList* edges,
                              std::uint64_t first_position, HintMapView out);

}  // namespace detail
}  // namespace vhx
