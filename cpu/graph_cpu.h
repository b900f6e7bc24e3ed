// vhx internal: the pieces of the CPU graph expansion, exposed to the tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "detail/expansion_math.h"
#include "vhx/graph.h"
#include "vhx/views.h"

namespace vhx {
namespace detail {

// The hint pixels of frame `frame`, in row-major order (their node numbers).
std::vector<NodeRef> extract_nodes(ConstHintMapView hints, const ImageView* image, int frame);
// The same into `nodes` (cleared first; its capacity is kept).
void extract_nodes_into(ConstHintMapView hints, const ImageView* image, int frame,
                        std::vector<NodeRef>* nodes);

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

// Every buffer of a CPU graph expansion; one kept from call to call (in a
// vhx::CpuWorkspace) keeps its capacity, so a frame's work touches no fresh
// pages once the buffers have grown to it.
struct CpuGraphScratch {
  std::vector<std::vector<NodeRef>> nodes;      // a list a frame
  std::vector<EdgeList> edges;                  // a list a frame
  std::vector<std::uint64_t> first;             // a frame's first edge position
  std::vector<float> points;                    // the k-d tree's (row, col, d) points
  std::vector<std::uint32_t> found;             // one query's candidates
  std::vector<std::uint64_t> window;            // their bitmap sort
  std::vector<std::uint64_t> taken;             // keypoint frames: a bit a pixel
  std::vector<std::uint64_t> key_rows;          // dense frames: a window of rows of least keys
  std::vector<std::uint32_t> won_columns;       // a window row's pixels won by an edge
  std::vector<std::uint64_t> sort_buffer;       // the radix sort's second array
  std::vector<std::uint32_t> sort_count;        // and its digit counts
  std::vector<std::uint64_t> band_blocks;       // a band's nodes by column block
  std::vector<std::uint32_t> pool;              // a band's candidates, group by group
  std::vector<float> pool_at;                   // and their (row, col, d)
  std::vector<std::uint32_t> span;              // a node's range of the pool
  std::vector<std::uint32_t> kept;              // those the pre-test keeps
  std::size_t pool_cap = std::size_t{1} << 20;  // the most candidates a band keeps
  std::size_t bytes() const;                    // the capacity held
};

// Appends to `out` every edge among `nodes` that passes the spec's test, found
// with a nanoflann k-d tree over the (row, col, disparity) points, numbered
// from `first_position` on in (i, j) order. Stops storing (but keeps counting)
// once `out` holds `budget` edges. Returns the number of edges found.
// `scratch`, when given, lends the search its buffers.
std::uint64_t find_edges_kdtree(const std::vector<NodeRef>& nodes, const EdgeParams& params,
                                std::uint64_t first_position, std::uint64_t budget, EdgeList* out,
                                CpuGraphScratch* scratch = nullptr);

// Sorts rank keys ascending. The keys must come in ascending order of their
// low 32 bits (the edge positions, as find_edges_kdtree stores them): the
// radix sort orders only the high halves, stably.
// `buffer` and `count`, when given, are the sort's working arrays.
void sort_keys(std::vector<std::uint64_t>* keys, std::vector<std::uint64_t>* buffer = nullptr,
               std::vector<std::uint32_t>* count = nullptr);

// Whether rasterise_edges draws a frame of `edges` edges over rows x cols
// pixels as a dense one (an edge or more for every 16 pixels): in (i, j)
// order, each pixel keeping the least rank key that covers it, over a window
// of rows. Sparser frames are drawn in rank order, first writer wins.
inline bool rasterises_dense(std::uint64_t edges, int rows, int cols) {
  return edges * 16 >= static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols);
}

// Draws the edges of `edges` (as find_edges_kdtree stores them) into `out`
// (frame 0, holding the sanitised input: 0 but at the nodes), shortest rank
// first, into pixels that are neither a node nor drawn by an earlier edge;
// returns the pixels written. A frame drawn in rank order has edges->key
// sorted in place (rank order after the call); a dense one leaves it as it
// was.
std::uint64_t rasterise_edges(const std::vector<NodeRef>& nodes, EdgeList* edges,
                              std::uint64_t first_position, HintMapView out,
                              CpuGraphScratch* scratch = nullptr);

// The CPU backend of graph_expand with its buffers in `scratch` (the
// dispatcher's plain call passes a scratch of its own).
Status cpu_graph_expand_with(CpuGraphScratch& scratch, ConstHintMapView hints,
                             const ImageView* image, HintMapView out, const GraphOptions& options,
                             ExpandStats* stats);

// The most bytes thread_cpu_workspace() keeps after a plain call
// (kThreadCpuWorkspaceKeep unless a test sets it; every thread's).
void set_thread_cpu_workspace_keep(std::size_t bytes) noexcept;

}  // namespace detail
}  // namespace vhx
