// CPU reference of graph expansion (spec section 1): a nanoflann k-d tree over
// the 3D nodes proposes candidate pairs, the spec's exact test decides, edges
// are sorted by their total rank key and drawn first-writer-wins.
#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__ARM_NEON) && defined(__aarch64__)
#include <arm_neon.h>
#endif
#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <nanoflann.hpp>
#include <new>

#include "core/detail/oom_status.h"
#include "cpu/graph_cpu.h"
#include "detail/validate.h"
#include "vhx/graph.h"

#if defined(__GNUC__) || defined(__clang__)
#define VHX_PREFETCH(p) __builtin_prefetch(p)
#else
#define VHX_PREFETCH(p) ((void)(p))
#endif

namespace vhx {
namespace detail {

namespace {

// nanoflann dataset adaptor over n points (row, col, d), packed 3 floats a
// point. (The library's own Eigen adaptor renamed its members between
// releases; this small adaptor works with every nanoflann from 1.3 on.)
struct PointCloud {
  const float* p;
  std::size_t n;
  std::size_t kdtree_get_point_count() const { return n; }
  float kdtree_get_pt(std::size_t idx, std::size_t dim) const { return p[3 * idx + dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

// Squared Euclidean distance for a search that wants only the points after
// the query (pairs (i, j > i), nodes in row-major order). nanoflann prunes a
// branch by the squared distance from the query to the branch's bounding
// plane (accum_dist(query value, bound, dimension)); a branch that lies wholly
// at smaller rows (on dimension 0, its high bound below the query's row)
// holds only nodes before the query, and an infinite distance prunes it. The
// branch on the query's own row is kept (it holds the row's later nodes).
// nanoflann asks accum_dist of the far branch's near bound only, so a bound
// below the query's row is always the high bound of a branch at smaller rows.
struct ForwardL2 : nanoflann::L2_Simple_Adaptor<float, PointCloud> {
  explicit ForwardL2(const PointCloud& cloud) : L2_Simple_Adaptor(cloud) {}
  // Hides the base's (nanoflann calls it on this type, not virtually).
  template <typename U, typename V>
  float accum_dist(U a, V b, std::size_t dim) const {
    if (dim == 0 && b < a) return std::numeric_limits<float>::infinity();
    return (a - b) * (a - b);
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<ForwardL2, PointCloud, 3, std::uint32_t>;

#if NANOFLANN_VERSION >= 0x150
using SearchParams = nanoflann::SearchParameters;
#else
using SearchParams = nanoflann::SearchParams;
#endif

// Collects every point with squared distance <= radius2 (the tree only
// proposes: the exact test decides later).
class CollectWithin {
 public:
  // Only points after `after` (pairs (i, j > i)): the others are dropped as
  // the tree proposes them.
  CollectWithin(float radius2, std::uint32_t after, std::vector<std::uint32_t>* out)
      : radius2_(radius2), after_(after), out_(out) {}
  void init() { clear(); }
  void clear() { out_->clear(); }
  std::size_t size() const { return out_->size(); }
  bool empty() const { return out_->empty(); }
  bool full() const { return true; }
  bool addPoint(float dist, std::uint32_t index) {
    if (index > after_ && dist <= radius2_) out_->push_back(index);
    return true;
  }
  float worstDist() const { return radius2_; }

 private:
  float radius2_;
  std::uint32_t after_;
  std::vector<std::uint32_t>* out_;
};

}  // namespace

namespace {

// Whether any of 16 pixels is a hint, as a filter (is_hint() decides for
// the pixels of a block it lets through). On the bits, a hint is
// 0 < bits < 0x7f800000 as a signed integer (positive and finite).
inline bool any_hint16(const float* v) {
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128(), inf = _mm_set1_epi32(0x7f800000);
  __m128i acc = zero;
  for (int k = 0; k < 16; k += 4) {
    const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(v + k));
    acc = _mm_or_si128(acc, _mm_and_si128(_mm_cmpgt_epi32(x, zero), _mm_cmplt_epi32(x, inf)));
  }
  return _mm_movemask_epi8(acc) != 0;
#elif defined(__ARM_NEON) && defined(__aarch64__)
  const int32x4_t zero = vdupq_n_s32(0), inf = vdupq_n_s32(0x7f800000);
  uint32x4_t acc = vdupq_n_u32(0);
  for (int k = 0; k < 16; k += 4) {
    const int32x4_t x = vreinterpretq_s32_f32(vld1q_f32(v + k));
    acc = vorrq_u32(acc, vandq_u32(vcgtq_s32(x, zero), vcltq_s32(x, inf)));
  }
  return vmaxvq_u32(acc) != 0;
#else
  for (int k = 0; k < 16; ++k)
    if (is_hint(v[k])) return true;
  return false;
#endif
}

inline int count_trailing_zeros64(std::uint64_t v) {  // v != 0
#if defined(__GNUC__) || defined(__clang__)
  return __builtin_ctzll(v);
#else
  int n = 0;
  for (; (v & 1u) == 0; v >>= 1) ++n;
  return n;
#endif
}

// Sorts the distinct node numbers `found`, all above `a`, ascending. The
// tree proposes them in leaf order; they lie in a short window after `a`
// (the nodes of the next R rows, row-major), so a bit per number of the
// window, set and then read in order, sorts them in one pass each way
// (std::sort's insertion passes took about 8% of KITTI 1% LiDAR at R = 20).
// A window over kMaxWindowBits wide (a huge radius) goes to std::sort.
inline void sort_after(std::uint32_t a, std::vector<std::uint32_t>* found,
                       std::vector<std::uint64_t>* window) {
  constexpr std::uint32_t kMaxWindowBits = 1u << 16;
  std::vector<std::uint32_t>& f = *found;
  if (f.size() < 16) {  // an insertion sort's size (std::sort's own)
    std::sort(f.begin(), f.end());
    return;
  }
  std::uint32_t top = 0;
  for (std::uint32_t j : f) top = std::max(top, j);
  const std::uint32_t span = top - a;  // >= 1: every j > a
  if (span > kMaxWindowBits || span > 64u * f.size()) {
    std::sort(f.begin(), f.end());
    return;
  }
  const std::size_t words = span / 64 + 1;
  window->assign(words, 0);
  std::uint64_t* w = window->data();
  for (std::uint32_t j : f) {
    const std::uint32_t k = j - a;
    w[k >> 6] |= 1ull << (k & 63);
  }
  std::size_t out = 0;
  for (std::size_t k = 0; k < words; ++k) {
    for (std::uint64_t bits = w[k]; bits != 0; bits &= bits - 1) {
      f[out++] = a + static_cast<std::uint32_t>(k * 64 + count_trailing_zeros64(bits));
    }
  }
  f.resize(out);  // the same length: the tree proposes a node once
}

}  // namespace

std::vector<NodeRef> extract_nodes(ConstHintMapView hints, const ImageView* image, int frame) {
  std::vector<NodeRef> nodes;
  extract_nodes_into(hints, image, frame, &nodes);
  return nodes;
}

void extract_nodes_into(ConstHintMapView hints, const ImageView* image, int frame,
                        std::vector<NodeRef>* out) {
  std::vector<NodeRef>& nodes = *out;
  nodes.clear();
  constexpr int kBlock = 16;
  for (int r = 0; r < hints.rows; ++r) {
    const float* row = hints.row(frame, r);
    auto take = [&](int c) {
      if (!is_hint(row[c])) return;
      NodeRef n;
      n.r = r;
      n.c = c;
      n.d = row[c];
      n.rgb = image != nullptr ? pack_colour(*image, frame, r, c) : 0u;
      nodes.push_back(n);
    };
    int c = 0;
    // Sparse hints: most blocks of 16 pixels hold none and are passed over
    // with one vector test.
    for (; c + kBlock <= hints.cols; c += kBlock) {
      if (!any_hint16(row + c)) continue;
      for (int k = 0; k < kBlock; ++k) take(c + k);
    }
    for (; c < hints.cols; ++c) take(c);
  }
}

namespace {

// The block of pixels whose nodes share one k-d tree search (find_edges_kdtree),
// for radius r = sqrt(r2): rows x 4 rows pixels, sized to hold about three
// nodes at the frame's density (its nodes over their bounding rows and
// columns) and at most 0.4 r rows high (the query's radius grows by the
// group's spread, about 0.9 r at most for the block alone). No groups
// (cols = 0) where a block would hold under 1.5 nodes: sparse keypoints
// search node by node. (A group whose farthest member lies over r from the
// query, disparities included, searches node by node too.) Measured against
// a search a node in bench/README.md (nineteenth session): KITTI 1% LiDAR at
// R = 20 (8 x 32 blocks) about 10% faster, 5% at R = 8 (3 x 12) 14-20%.
struct GroupShape {
  int rows;
  int cols;  // 0: no groups
};

GroupShape group_shape(float r2, const std::vector<NodeRef>& nodes) {
  constexpr double kMembers = 3.0;  // the nodes a block should hold
  constexpr double kRowsOfR = 0.4;  // the most rows a block has, over r
  const double r = std::sqrt(static_cast<double>(r2));
  GroupShape g{1, 0};
  if (nodes.size() < 2) return g;
  int cmax = 0;
  for (const NodeRef& nd : nodes) cmax = std::max(cmax, nd.c);
  const double area = (static_cast<double>(nodes.back().r) - nodes.front().r + 1.0) * (cmax + 1.0);
  const double rho = static_cast<double>(nodes.size()) / area;
  const double rows = std::floor(std::min(std::sqrt(kMembers / (4.0 * rho)), kRowsOfR * r));
  if (!(rows >= 1.0) || rho * 4.0 * rows * rows < 0.5 * kMembers) return g;
  g.rows = static_cast<int>(rows);
  g.cols = 4 * g.rows;
  return g;
}

}  // namespace

// The tree works in float32 (8% faster than double on KITTI 1% LiDAR at
// R = 20, one thread). A squared distance that overflows to inf (huge
// disparities) is one the exact test rejects too (its dd^2 is the same
// float32 square); where nanoflann's walk meets inf - inf, the branch lies
// beyond the radius already on the axis that overflowed, so pruning it
// loses nothing (tests: KdTreeFindsTheEdgesOfHugeDisparities).
std::uint64_t find_edges_kdtree(const std::vector<NodeRef>& nodes, const EdgeParams& params,
                                std::uint64_t first_position, std::uint64_t budget, EdgeList* out,
                                CpuGraphScratch* scratch) {
  const std::size_t n = nodes.size();
  if (n < 2) return 0;
  CpuGraphScratch local;
  CpuGraphScratch& sc = scratch != nullptr ? *scratch : local;
  std::vector<float>& points = sc.points;
  points.resize(3 * n);
  for (std::size_t k = 0; k < n; ++k) {
    points[3 * k] = static_cast<float>(nodes[k].r);
    points[3 * k + 1] = static_cast<float>(nodes[k].c);
    points[3 * k + 2] = nodes[k].d;
  }
  PointCloud cloud{points.data(), n};
  // Leaves of 24 points: against 16, KITTI 1% LiDAR at R = 8 4.5% faster,
  // at R = 20 and 5% at R = 8 1-1.5%, teddy unchanged (build VM,
  // twenty-seventh session; 32 made teddy 1-3% slower). The search is exact
  // and its candidates sorted, so the leaf size changes no result.
  KdTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(24));
#if NANOFLANN_VERSION < 0x150
  tree.buildIndex();
#endif
  // The tree sums the squares in its own order; the margin (100 float32
  // ulps) makes it propose every pair the test's float32 arithmetic can
  // accept (the two sums differ by a few ulps at most).
  const float search_r2 = params.r2 * (1.f + 1e-5f) + 1e-5f;
  SearchParams sp;
  sp.sorted = false;
  std::vector<std::uint32_t>& found = sc.found;
  found.reserve(256);
  std::vector<std::uint64_t>& window = sc.window;
  std::uint64_t count = 0;
  // LiDAR-like frames have 10-20 edges a node (KITTI 5% at R = 8: 13.6; 1%
  // at R = 20: 16.5); reserving for 16 spares most of the regrowth copies.
  const std::size_t guess = std::min<std::uint64_t>(budget, 16 * n);
  out->i.reserve(out->i.size() + guess);
  out->j.reserve(out->j.size() + guess);
  out->key.reserve(out->key.size() + guess);
  // One search serves a group of nodes: those of a block of pixels
  // (GroupShape). The query sits on the group's first row (the forward
  // pruning then keeps every row a member's partner can lie on), at the
  // middle of its columns and disparities, and its radius grows by the
  // farthest member's distance from it, so that it proposes every partner of
  // every member; the exact test then decides pair by pair. A band of block
  // rows at a time: first its groups' searches, their candidates kept in a
  // pool (a few hundred numbers), then its nodes in order, each against its
  // group's candidates, so that edges come in (i, j) order as they are found.
  const GroupShape shape = group_shape(params.r2, nodes);
  const double search_r = std::sqrt(static_cast<double>(search_r2));
  const double max_spread = std::sqrt(static_cast<double>(params.r2));  // R
  auto search = [&](std::uint32_t after, const float query[3], float radius2) {
    CollectWithin result(radius2, after, &found);
    found.clear();
    tree.findNeighbors(result, query, sp);
    sort_after(after, &found, &window);  // in increasing j
  };
  auto emit = [&](std::uint32_t a, std::uint32_t b, const EdgeTest& t) {
    if (count < budget) {
      out->i.push_back(a);
      out->j.push_back(b);
      out->key.push_back(
          edge_key(t, static_cast<std::uint32_t>(first_position + count), params.length2d));
    }
    ++count;
  };
  auto singles = [&](std::size_t from, std::size_t to) {  // a search a node
    for (std::size_t a = from; a < to; ++a) {
      const std::uint32_t a32 = static_cast<std::uint32_t>(a);
      const float query[3] = {points[3 * a], points[3 * a + 1], points[3 * a + 2]};
      search(a32, query, search_r2);
      for (std::uint32_t b : found) {
        const EdgeTest t = test_edge(nodes[a], nodes[b], params);
        if (t.pass) emit(a32, b, t);
      }
    }
  };
  if (shape.cols == 0) {
    singles(0, n);
    return count;
  }
  std::vector<std::uint64_t>& blocks = sc.band_blocks;  // (column block, node)
  std::vector<std::uint32_t>& pool = sc.pool;           // the band's candidates
  std::vector<float>& pool_at = sc.pool_at;             // and their (row, col, d)
  std::vector<std::uint32_t>& span = sc.span;           // a node's pool range
  std::vector<std::uint32_t>& kept = sc.kept;           // a node's pre-tested ones
  constexpr std::size_t kKept = 256;
  if (kept.size() < kKept) kept.resize(kKept);
  // A band whose candidates outgrow sc.pool_cap (huge radii on dense
  // hints) is searched node by node instead, and so is the rest of the
  // frame: the pool never holds more than the cap and one group's lists.
  bool grouping = true;
  for (std::size_t s = 0; s < n;) {
    // The band of block rows that holds node s: nodes [s, e).
    const int r0 = nodes[s].r - nodes[s].r % shape.rows;
    std::size_t e = s;
    while (e < n && nodes[e].r < r0 + shape.rows) ++e;
    if (!grouping) {
      singles(s, e);
      s = e;
      continue;
    }
    blocks.resize(e - s);
    for (std::size_t k = 0; k < e - s; ++k) {
      const std::uint64_t block = static_cast<std::uint64_t>(nodes[s + k].c / shape.cols);
      blocks[k] = block << 32 | static_cast<std::uint32_t>(s + k);
    }
    std::sort(blocks.begin(), blocks.end());
    bool shared = false;
    for (std::size_t k = 1; k < blocks.size() && !shared; ++k)
      shared = (blocks[k] >> 32) == (blocks[k - 1] >> 32);
    if (!shared) {  // no two nodes share a block (one node, or sparse)
      singles(s, e);
      s = e;
      continue;
    }
    pool.clear();
    pool_at.clear();
    span.resize(2 * (e - s));
    auto keep = [&](std::uint32_t a, std::size_t begin) {  // a's candidates: pool[begin, end)
      span[2 * (a - s)] = static_cast<std::uint32_t>(begin);
      span[2 * (a - s) + 1] = static_cast<std::uint32_t>(pool.size());
    };
    auto add_found = [&]() {
      const std::size_t begin = pool.size();
      pool.insert(pool.end(), found.begin(), found.end());
      for (std::uint32_t b : found) {
        pool_at.push_back(points[3 * b]);
        pool_at.push_back(points[3 * b + 1]);
        pool_at.push_back(points[3 * b + 2]);
      }
      return begin;
    };
    for (std::size_t g = 0; g < blocks.size();) {
      std::size_t h = g + 1;
      while (h < blocks.size() && (blocks[h] >> 32) == (blocks[g] >> 32)) ++h;
      // The query: the first member's row, the middle of the columns and
      // disparities; the radius grows by the farthest member's distance.
      const std::uint32_t first = static_cast<std::uint32_t>(blocks[g]);
      float cmin = points[3 * first + 1], cmax = cmin, dmin = points[3 * first + 2], dmax = dmin;
      for (std::size_t k = g; k < h; ++k) {
        const std::uint32_t m = static_cast<std::uint32_t>(blocks[k]);
        cmin = std::min(cmin, points[3 * m + 1]);
        cmax = std::max(cmax, points[3 * m + 1]);
        dmin = std::min(dmin, points[3 * m + 2]);
        dmax = std::max(dmax, points[3 * m + 2]);
      }
      const float query[3] = {points[3 * first], 0.5f * (cmin + cmax), 0.5f * dmin + 0.5f * dmax};
      double spread = 0.0;
      for (std::size_t k = g; k < h; ++k) {
        const std::uint32_t m = static_cast<std::uint32_t>(blocks[k]);
        const double dr = static_cast<double>(points[3 * m]) - query[0];
        const double dc = static_cast<double>(points[3 * m + 1]) - query[1];
        const double dd = static_cast<double>(points[3 * m + 2]) - query[2];
        spread = std::max(spread, std::sqrt(dr * dr + dc * dc + dd * dd));
      }
      if (h - g > 1 && spread <= max_spread) {
        const double r = (search_r + spread) * (1.0 + 1e-6) + 1e-4;
        search(first, query, static_cast<float>(r * r));
        const std::size_t begin = add_found();
        for (std::size_t k = g; k < h; ++k) keep(static_cast<std::uint32_t>(blocks[k]), begin);
      } else {  // a search a member
        for (std::size_t k = g; k < h; ++k) {
          const std::uint32_t m = static_cast<std::uint32_t>(blocks[k]);
          const float own[3] = {points[3 * m], points[3 * m + 1], points[3 * m + 2]};
          search(m, own, search_r2);
          keep(m, add_found());
        }
      }
      g = h;
      if (pool.size() > sc.pool_cap) break;
    }
    if (pool.size() > sc.pool_cap) {
      grouping = false;
      pool.clear();
      pool_at.clear();
      singles(s, e);
      s = e;
      continue;
    }
    // The band's nodes in order, each against its group's candidates after
    // it: first a float32 pre-test of the squared distance, in the exact
    // test's order (q + dd^2), against the search's widened radius (it keeps
    // every pair the test can accept; a group's search proposes several
    // times a member's partners), then the exact test. The pre-test keeps
    // about half the candidates on LiDAR-like hints: it compacts them,
    // kKept at a time, without a branch (7% faster on KITTI 1% LiDAR at
    // R = 20 than branching on it; bench/README.md), and the exact test
    // runs on those kept.
    for (std::size_t a = s; a < e; ++a) {
      const std::uint32_t a32 = static_cast<std::uint32_t>(a);
      std::size_t k = span[2 * (a - s)];
      const std::size_t end = span[2 * (a - s) + 1];
      while (k < end && pool[k] <= a32) ++k;
      const float ar = points[3 * a], ac = points[3 * a + 1], ad = points[3 * a + 2];
      while (k < end) {
        const std::size_t stop = std::min(end, k + kKept);
        std::size_t nb = 0;
        for (; k < stop; ++k) {
          const float dr = pool_at[3 * k] - ar, dc = pool_at[3 * k + 1] - ac,
                      dd = pool_at[3 * k + 2] - ad;
          kept[nb] = pool[k];
          nb += (dr * dr + dc * dc) + dd * dd > search_r2 ? 0 : 1;
        }
        for (std::size_t x = 0; x < nb; ++x) {
          const EdgeTest t = test_edge(nodes[a], nodes[kept[x]], params);
          if (t.pass) emit(a32, kept[x], t);
        }
      }
    }
    s = e;
  }
  return count;
}

void sort_keys(std::vector<std::uint64_t>* keys, std::vector<std::uint64_t>* buffer,
               std::vector<std::uint32_t>* counts) {
  // LSD radix sort of the high 32 bits (s or q), 16 bits a pass: the keys
  // come in ascending order of their low 32 bits (the edge positions), and a
  // stable sort keeps that order among equal high halves, so the low passes
  // are not needed. A pass whose digit is the same for every key is skipped.
  std::vector<std::uint64_t>& a = *keys;
  if (a.size() < 2048) {
    std::sort(a.begin(), a.end());
    return;
  }
  std::vector<std::uint64_t> own_b;
  std::vector<std::uint32_t> own_count;
  std::vector<std::uint64_t>& b = buffer != nullptr ? *buffer : own_b;
  std::vector<std::uint32_t>& count = counts != nullptr ? *counts : own_count;
  // The passes swap the two arrays. A buffer that has held keys before (a
  // workspace's, from its second call on) and the keys both get the larger
  // capacity, so that a workspace's keys never come back smaller than they
  // were. A fresh buffer is sized to the keys alone: reserving it at their
  // capacity made the plain call on KITTI 1% LiDAR at R = 20 take 16.5 ms
  // instead of 9.6 on the build VM, through glibc's fresh mappings.
  if (b.capacity() > 0) {
    const std::size_t cap = std::max(a.capacity(), b.capacity());
    a.reserve(cap);
    b.reserve(cap);
  }
  b.resize(a.size());
  count.resize(1u << 16);
  for (int shift = 32; shift < 64; shift += 16) {
    std::fill(count.begin(), count.end(), 0u);
    for (std::uint64_t k : a) ++count[(k >> shift) & 0xffffu];
    if (count[(a[0] >> shift) & 0xffffu] == a.size()) continue;
    std::uint32_t sum = 0;
    for (std::uint32_t& c : count) {
      const std::uint32_t n = c;
      c = sum;
      sum += n;
    }
    for (std::uint64_t k : a) b[count[(k >> shift) & 0xffffu]++] = k;
    a.swap(b);
  }
}

namespace {

// ScaledLineOffset::scale(n) for every n it serves, computed once: its 64-bit
// division took 7% of the dense rasteriser's samples, once an edge.
const std::uint64_t* line_scales() {
  static const std::array<std::uint64_t, ScaledLineOffset::kMaxSteps + 1> scales = [] {
    std::array<std::uint64_t, ScaledLineOffset::kMaxSteps + 1> v{};
    for (int n = 1; n <= ScaledLineOffset::kMaxSteps; ++n) v[n] = ScaledLineOffset::scale(n);
    return v;
  }();
  return scales.data();
}

// Walks the digital line of the spec from the first end, floor((2*m*d + n) /
// (2*n)) for m = 1 ... n-1 on each axis, without a division per step: an
// add and a shift a step an axis (ScaledLineOffset) for lines of up to 1024
// steps, MinorAxisWalker for longer ones (tests/test_math.cpp checks both
// against the formula, and the oracle tests evaluate the formula itself).
// `walk(wr, wc)` runs the steps, wr.next() and wc.next() giving the offsets.
template <class Walk>
void walk_line(int dr, int dc, int n, const std::uint64_t* scales, Walk&& walk) {
  if (n <= ScaledLineOffset::kMaxSteps) {
    const std::uint64_t scale = scales[n];
    walk(ScaledLineOffset(dr, n, scale), ScaledLineOffset(dc, n, scale));
  } else {
    walk(MinorAxisWalker(dr, n), MinorAxisWalker(dc, n));
  }
}

// Keypoint frames (an edge for every 300 pixels or so): the edges in rank
// order, each writing only into pixels still free, over a bit a pixel of
// what is taken (an input hint, or won by a shorter edge).
std::uint64_t draw_edges_ranked(const std::vector<NodeRef>& nodes, const EdgeList& list,
                                std::uint64_t first_position, HintMapView out,
                                CpuGraphScratch& sc) {
  const std::size_t words_a_row = (static_cast<std::size_t>(out.cols) + 63) / 64;
  std::vector<std::uint64_t>& taken = sc.taken;
  taken.assign(words_a_row * static_cast<std::size_t>(out.rows), 0);
  auto bit = [&](int r, int c) -> std::uint64_t& {
    return taken[static_cast<std::size_t>(r) * words_a_row + (static_cast<std::size_t>(c) >> 6)];
  };
  for (const NodeRef& nd : nodes) bit(nd.r, nd.c) |= std::uint64_t{1} << (nd.c & 63);
  const std::size_t count = list.key.size();
  const std::uint64_t* scales = line_scales();
  std::uint64_t filled = 0;
  // The keys are in rank order, so the edges they name are scattered over
  // the lists: fetch an edge's list entries a few edges ahead of its turn,
  // and its ends half as far ahead.
  constexpr std::size_t kAhead = 16;
  auto position = [&](std::size_t k) {
    return static_cast<std::size_t>((list.key[k] & 0xffffffffull) - first_position);
  };
  for (std::size_t k = 0; k < count; ++k) {
    if (k + kAhead < count) {
      const std::size_t f = position(k + kAhead);
      VHX_PREFETCH(&list.i[f]);
      VHX_PREFETCH(&list.j[f]);
    }
    if (k + kAhead / 2 < count) {
      const std::size_t f = position(k + kAhead / 2);
      VHX_PREFETCH(&nodes[list.i[f]]);
      VHX_PREFETCH(&nodes[list.j[f]]);
    }
    const std::size_t e = position(k);
    const NodeRef& a = nodes[list.i[e]];
    const NodeRef& b = nodes[list.j[e]];
    const int dr = b.r - a.r;
    const int dc = b.c - a.c;
    const int n = std::max(dr, std::abs(dc));
    const float dd = fsub(b.d, a.d);
    auto walk = [&](auto wr, auto wc) {
      for (int m = 1; m < n; ++m) {
        const int r = a.r + wr.next();
        const int c = a.c + wc.next();
        std::uint64_t& word = bit(r, c);
        const std::uint64_t mask = std::uint64_t{1} << (c & 63);
        if (word & mask) continue;
        word |= mask;
        out.row(r)[c] = line_value(a.d, dd, m, n);
        ++filled;
      }
    };
    walk_line(dr, dc, n, scales, walk);
  }
  return filled;
}

// Dense frames (rasterises_dense): the edges in the order find_edges_kdtree
// stores them, (i, j), not in rank order. Every pixel of every line keeps
// the least rank key that covers it (the spec's per-pixel minimum, which is
// what "first writer by shortest edge" means), and a pixel is written once,
// when no later edge can reach its row. In (i, j) order a node's edges all
// start on its row and end at most `span` rows below it (the most any edge
// of the list spans, found in a pass over it first), so only a window of
// rows holds keys (4 (span + 1) rows, 830 KB for KITTI at R = 20, of which
// span + 1 rows are in use at a time), in cache, where rank order sends
// each edge anywhere in the frame; and the
// keys need no sort. Every step of every line runs (no taken test to skip
// an edge on), a branch-free minimum each: KITTI 1% LiDAR at R = 20 has
// 855k steps where rank order with skipping walked 380k, and is faster
// (bench/README.md, twenty-second session).
std::uint64_t draw_edges_by_minimum(const std::vector<NodeRef>& nodes, const EdgeList& list,
                                    std::uint64_t first_position, HintMapView out,
                                    CpuGraphScratch& sc) {
  const int rows = out.rows, cols = out.cols;
  constexpr std::uint64_t kEmpty = ~std::uint64_t{0};  // no edge yet; 0 marks a node
  // The window's height: the edges' largest row span, plus one (every edge
  // ends at or below its first end's row: i < j in row-major order), plus
  // room to slide: rows [base, base + height) of the frame lie in the window
  // one after another, so a line's pixels are at fixed strides from its
  // first end. When an edge would reach past the window's last row, the
  // rows still open move to the window's top (at most span + 1 rows, once
  // every 3 (span + 1) rows: a third of the keys' bytes copied once more).
  int span = 0;
  for (std::size_t e = 0; e < list.i.size(); ++e)
    span = std::max(span, nodes[list.j[e]].r - nodes[list.i[e]].r);
  const int height = std::max(1, std::min(4 * (span + 1), rows));  // window rows
  const std::ptrdiff_t pitch = cols;
  std::vector<std::uint64_t>& window = sc.key_rows;
  window.resize(static_cast<std::size_t>(height) * static_cast<std::size_t>(cols));
  int base = 0;  // the frame row of the window's first row
  auto slot = [&](int r) { return window.data() + static_cast<std::ptrdiff_t>(r - base) * pitch; };
  std::vector<std::uint32_t>& columns = sc.won_columns;
  columns.resize(static_cast<std::size_t>(cols));
  std::uint64_t filled = 0;
  int ready = 0;  // rows [done, ready) are in the window (cleared, nodes marked)
  int done = 0;   // rows [0, done) are written
  std::size_t node = 0;
  auto write_rows = [&](int to) {  // rows [done, to) take their least keys
    for (int r = done; r < std::min(to, ready); ++r) {
      const std::uint64_t* keys = slot(r);
      float* row = out.row(r);
      // The columns won by an edge first, without a branch (about a third
      // of a LiDAR frame's pixels are, in no pattern a branch predicts).
      std::size_t won = 0;
      for (int c = 0; c < cols; ++c) {
        columns[won] = static_cast<std::uint32_t>(c);
        won += keys[c] + 1 > 1 ? 1 : 0;  // neither kEmpty nor a node
      }
      for (std::size_t w = 0; w < won; ++w) {
        const int c = static_cast<int>(columns[w]);
        const std::size_t e = static_cast<std::size_t>((keys[c] & 0xffffffffull) - first_position);
        const NodeRef& a = nodes[list.i[e]];
        const NodeRef& b = nodes[list.j[e]];
        const int dr = b.r - a.r, dc = std::abs(b.c - a.c);
        // The step: the major axis moves a pixel a step (the spec's offset
        // floor((2 m n + n) / 2n) is m).
        const int m = dr >= dc ? r - a.r : std::abs(c - a.c);
        row[c] = line_value(a.d, fsub(b.d, a.d), m, std::max(dr, dc));
      }
      filled += won;
    }
    done = std::max(done, to);
  };
  auto take_rows = [&](int to) {  // rows [ready, to] into the window
    ready = std::max(ready, done);
    while (node < nodes.size() && nodes[node].r < ready) ++node;
    for (; ready <= to; ++ready) {
      std::uint64_t* keys = slot(ready);
      std::fill(keys, keys + cols, kEmpty);
      for (; node < nodes.size() && nodes[node].r == ready; ++node) keys[nodes[node].c] = 0;
    }
  };
  int row = -1;  // a's row
  std::uint64_t* const keys = window.data();
  const std::size_t count = list.key.size();
  const std::uint64_t* scales = line_scales();
  for (std::size_t e = 0; e < count; ++e) {
    const NodeRef& a = nodes[list.i[e]];
    const NodeRef& b = nodes[list.j[e]];
    if (a.r != row) {
      row = a.r;
      write_rows(row);  // no later edge reaches above a's row
      const int last = std::min(rows - 1, row + span);
      if (last >= base + height) {  // slide: rows [row, ready) to the top
        const int keep = std::max(0, ready - row);
        if (keep > 0) std::memmove(window.data(), slot(row), sizeof(std::uint64_t) * keep * pitch);
        base = row;
      }
      take_rows(last);
    }
    const std::uint64_t key = list.key[e];
    const int dr = b.r - a.r;  // <= span
    const int dc = b.c - a.c;
    const int n = std::max(dr, std::abs(dc));
    std::uint64_t* first = slot(a.r) + a.c;  // rows a.r to a.r + dr are all in the window
    if (n <= ScaledLineOffset::kMaxSteps) {
      // One axis moves a pixel a step (the spec's offset on the major axis,
      // floor((2 m n + n) / 2n), is m), the other by ScaledLineOffset: the
      // pixel of step m is first + m * major + offset(m) * minor.
      const bool steep = dr >= std::abs(dc);
      const std::ptrdiff_t major = steep ? pitch : (dc > 0 ? 1 : -1);
      const std::ptrdiff_t minor = steep ? 1 : pitch;
      ScaledLineOffset w(steep ? dc : dr, n, scales[n]);
      w.to_end();
      // Each line from its far end back to a (the minimum does not mind the
      // order): a node's edges all leave from it, so walked from a their
      // first steps hit the same few pixels one edge after another, each
      // load of a key waiting on the store just before it; from the far end
      // those steps come a line apart (bench/README.md, twenty-fourth
      // session).
      std::ptrdiff_t at = (first - keys) + static_cast<std::ptrdiff_t>(n) * (major - minor);
      std::uint64_t y = w.y;  // the bias n, folded into `at` above
      for (int m = n - 1; m >= 1; --m) {
        y -= w.step;
        at -= major;
        std::uint64_t& k =
            keys[at + static_cast<std::ptrdiff_t>(y >> ScaledLineOffset::kShift) * minor];
        k = key < k ? key : k;
      }
    } else {
      MinorAxisWalker wr(dr, n), wc(dc, n);
      for (int m = 1; m < n; ++m) {
        const std::ptrdiff_t r = wr.next();
        std::uint64_t& k = first[r * pitch + wc.next()];
        k = key < k ? key : k;
      }
    }
  }
  write_rows(rows);
  return filled;
}

}  // namespace

std::uint64_t rasterise_edges(const std::vector<NodeRef>& nodes, EdgeList* edges,
                              std::uint64_t first_position, HintMapView out,
                              CpuGraphScratch* scratch) {
  CpuGraphScratch local;
  CpuGraphScratch& sc = scratch != nullptr ? *scratch : local;
  if (rasterises_dense(edges->key.size(), out.rows, out.cols))
    return draw_edges_by_minimum(nodes, *edges, first_position, out, sc);
  // Rank order: the keys sorted in place; the position in the low bits
  // finds the edge.
  sort_keys(&edges->key, &sc.sort_buffer, &sc.sort_count);
  return draw_edges_ranked(nodes, *edges, first_position, out, sc);
}

std::size_t CpuGraphScratch::bytes() const {
  std::size_t b = 0;
  for (const auto& v : nodes) b += v.capacity() * sizeof(NodeRef);
  for (const auto& e : edges)
    b += (e.i.capacity() + e.j.capacity()) * sizeof(std::uint32_t) +
         e.key.capacity() * sizeof(std::uint64_t);
  b += first.capacity() * sizeof(std::uint64_t) + points.capacity() * sizeof(float) +
       found.capacity() * sizeof(std::uint32_t) +
       (window.capacity() + sort_buffer.capacity()) * sizeof(std::uint64_t) +
       (taken.capacity() + key_rows.capacity()) * sizeof(std::uint64_t) +
       sort_count.capacity() * sizeof(std::uint32_t) +
       band_blocks.capacity() * sizeof(std::uint64_t) +
       (pool.capacity() + span.capacity() + kept.capacity() + won_columns.capacity()) *
           sizeof(std::uint32_t) +
       pool_at.capacity() * sizeof(float);
  return b;
}

Status cpu_graph_expand_with(CpuGraphScratch& sc, ConstHintMapView hints, const ImageView* image,
                             HintMapView out, const GraphOptions& options, ExpandStats* stats) {
  const EdgeParams params = edge_params(options, image);
  const ImageView* gate_image = params.gate ? image : nullptr;
  // Find every frame's edges before writing anything: a call that exceeds the
  // edge budget must leave `out` untouched.
  const std::size_t frames = static_cast<std::size_t>(hints.frames);
  if (sc.nodes.size() < frames) sc.nodes.resize(frames);
  if (sc.edges.size() < frames) sc.edges.resize(frames);
  sc.first.assign(frames, 0);
  std::vector<std::vector<NodeRef>>& nodes = sc.nodes;
  std::vector<EdgeList>& edges = sc.edges;
  std::vector<std::uint64_t>& first = sc.first;
  std::uint64_t total = 0;
  for (int f = 0; f < hints.frames; ++f) {
    extract_nodes_into(hints, gate_image, f, &nodes[f]);
    edges[f].clear();
    first[f] = total;
    const std::uint64_t budget = total < options.max_edges ? options.max_edges - total : 0;
    total += find_edges_kdtree(nodes[f], params, total, budget, &edges[f], &sc);
  }
  if (total > options.max_edges) {
    return Status(Code::kCapacityExceeded,
                  "graph expansion needs " + std::to_string(total) +
                      " edges but the edge budget (max_edges) is " +
                      std::to_string(options.max_edges),
                  total);
  }
  ExpandStats sum;
  for (int f = 0; f < hints.frames; ++f) {
    HintMapView o = out.frame(f);
    // The sanitised input is 0 but at the nodes, which hold exactly the
    // input's hints (also in place: the nodes were read before this).
    for (int r = 0; r < hints.rows && hints.cols > 0; ++r)
      std::memset(o.row(r), 0, static_cast<std::size_t>(hints.cols) * sizeof(float));
    for (const NodeRef& n : nodes[f]) o.row(n.r)[n.c] = n.d;
    sum.nodes += nodes[f].size();
    sum.edges += edges[f].key.size();
    sum.filled += rasterise_edges(nodes[f], &edges[f], first[f], o, &sc);
  }
  if (stats != nullptr) *stats = sum;
  return Status::Ok();
}

}  // namespace detail

Status graph_edges(ConstHintMapView hints, const ImageView* image, const GraphOptions& options,
                   std::vector<GraphEdge>* edges) {
  Status s = detail::check_hints("hints", hints);
  if (s.ok()) s = detail::check_image(image, hints);
  if (s.ok()) s = detail::check_graph_options(options);
  if (!s.ok()) return s;
  if (edges == nullptr) return detail::invalid("edges: null output pointer");
  try {
    const detail::EdgeParams params = detail::edge_params(options, image);
    const std::vector<detail::NodeRef> nodes =
        detail::extract_nodes(hints, params.gate ? image : nullptr, 0);
    detail::EdgeList list;
    const std::uint64_t total =
        detail::find_edges_kdtree(nodes, params, 0, options.max_edges, &list);
    if (total > options.max_edges) {
      return Status(Code::kCapacityExceeded,
                    "the graph has " + std::to_string(total) +
                        " edges but the edge budget (max_edges) is " +
                        std::to_string(options.max_edges),
                    total);
    }
    std::vector<std::uint64_t> order(list.key);
    detail::sort_keys(&order);
    edges->clear();
    edges->reserve(order.size());
    for (std::uint64_t key : order) {
      const std::size_t e = static_cast<std::size_t>(key & 0xffffffffull);
      const detail::NodeRef& a = nodes[list.i[e]];
      const detail::NodeRef& b = nodes[list.j[e]];
      const detail::EdgeTest t = detail::test_edge(a, b, params);
      edges->push_back(GraphEdge{list.i[e], list.j[e], t.q, t.s});
    }
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "graph_edges: out of host memory");
    });
  }
  return Status::Ok();
}

}  // namespace vhx
