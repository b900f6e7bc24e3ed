// libFuzzer target: the expansions' public CPU API with arbitrary arguments.
// The input decodes into a small stack of hint maps (any float bits: NaN,
// inf, negatives, denormals, huge values), row pitches with padding (or too
// small), an optional grey or colour image (sometimes of the wrong size),
// and arbitrary graph and linear options (radius, tau, order, edge budget,
// tile lists, extrapolation, border tiles). Every call must then either
// fail with a message and write nothing (not even the row padding), or
// succeed and equal an independent reference: the brute-force graph oracle
// of tests/oracle.h and a linear reference written here from
// spec/EXPANSION.md section 2, frame by frame and bit for bit, with the same
// statistics. The plain call and a vhx::CpuWorkspace kept across inputs
// (which grows and shrinks with them) must agree exactly.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fuzz/fuzz_common.h"
#include "oracle.h"
#include "vhx/graph.h"
#include "vhx/linear.h"

namespace {

using vhx_fuzz::require;

class Input {
 public:
  Input(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  std::uint8_t byte() { return k_ < n_ ? d_[k_++] : 0; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int b = 0; b < 4; ++b) v |= static_cast<std::uint32_t>(byte()) << (8 * b);
    return v;
  }
  float f32() {
    const std::uint32_t v = u32();
    float f;
    std::memcpy(&f, &v, 4);
    return f;
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t k_ = 0;
};

constexpr float kSentinel = -7.25f;  // what an untouched output float holds

bool same_bits(float a, float b) { return std::memcmp(&a, &b, 4) == 0; }

// ---- the linear reference (spec section 2), on one frame in a packed copy ----

// interp of one line (n values at stride `step` from `v`), hints > 0.
void interp(float* v, int n, int step, bool extrapolate) {
  std::vector<int> x;
  for (int k = 0; k < n; ++k)
    if (v[k * step] > 0.f) x.push_back(k);
  std::vector<float> f;
  for (int k : x) f.push_back(v[k * step]);
  const int last = static_cast<int>(x.size()) - 1;
  for (int k = 0; k < n; ++k) {
    float& o = v[k * step];
    if (k < x[0]) {
      if (extrapolate) o = f[0];
    } else if (k > x[last]) {
      if (extrapolate) o = f[last];
    } else {
      int p = 0;
      while (p < last && x[p + 1] <= k) ++p;
      if (x[p] == k) {
        o = f[p];
      } else {
        const float t = static_cast<float>(k - x[p]) / static_cast<float>(x[p + 1] - x[p]);
        const float diff = f[p + 1] - f[p];
        const float prod = t * diff;
        o = f[p] + prod;
      }
    }
  }
}

int hints_in(const float* v, int n, int step) {
  int h = 0;
  for (int k = 0; k < n; ++k) h += v[k * step] > 0.f;
  return h;
}

// dense() of the th x tw tile at `t` (row stride `cols`).
void dense(float* t, int th, int tw, int cols, bool extrapolate) {
  int total = 0;
  for (int r = 0; r < th; ++r) total += hints_in(t + r * cols, tw, 1);
  if (total < 3) return;
  std::vector<float> p(static_cast<std::size_t>(th) * tw);  // P: the rows read it
  for (int r = 0; r < th; ++r)
    for (int c = 0; c < tw; ++c) p[r * tw + c] = t[r * cols + c];
  for (int r = 0; r < th; ++r) {
    if (hints_in(&p[r * tw], tw, 1) < 2) continue;
    std::vector<float> line(p.begin() + r * tw, p.begin() + (r + 1) * tw);
    interp(line.data(), tw, 1, extrapolate);
    for (int c = 0; c < tw; ++c) t[r * cols + c] = line[c];
  }
  for (int c = 0; c < tw; ++c) {
    if (hints_in(t + c, th, cols) < 2) continue;
    interp(t + c, th, cols, extrapolate);
  }
}

std::vector<float> linear_reference(const std::vector<float>& in, int rows, int cols,
                                    const vhx::LinearOptions& o) {
  std::vector<float> m = in;
  for (int w : o.tiles) {
    for (int r0 = 0; r0 < rows; r0 += w) {
      for (int c0 = 0; c0 < cols; c0 += w) {
        const int th = std::min(w, rows - r0), tw = std::min(w, cols - c0);
        if (!o.border_tiles && (th < w || tw < w)) continue;
        float* t = &m[static_cast<std::size_t>(r0) * cols + c0];
        dense(t, th, tw, cols, o.extrapolate);
        dense(t, th, tw, cols, o.extrapolate);
      }
    }
  }
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vhx::CpuWorkspace ws;  // kept across inputs: grows and shrinks with them
  Input in(data, size);
  const std::uint8_t shape = in.byte();
  const int rows = shape % 16 == 0 ? 0 : 1 + in.byte() % 24;
  const int cols = shape % 16 == 1 ? 0 : 1 + in.byte() % 24;
  const int frames = 1 + in.byte() % 3;
  const std::uint8_t layout = in.byte();
  const int pad = layout % 3;  // floats of padding a row
  std::size_t pitch = static_cast<std::size_t>(cols + pad) * 4;
  if (layout % 29 == 7 && cols > 0) pitch = static_cast<std::size_t>(cols) * 4 - 1;  // too small
  const std::size_t stride = pitch * static_cast<std::size_t>(rows);
  const std::size_t floats = (stride * frames + 3) / 4 + 1;

  // Hints: mostly empty; a hint is a small value or any float's bits.
  std::vector<float> hints(floats, 0.f);
  std::vector<std::vector<float>> packed(frames, std::vector<float>(rows * cols, 0.f));
  for (int f = 0; f < frames; ++f) {
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const std::uint8_t b = in.byte();
        float v = 0.f;
        if (b >= 236)
          v = in.f32();
        else if (b >= 200)
          v = 0.5f * static_cast<float>(1 + in.byte());
        if (pitch >= static_cast<std::size_t>(cols) * 4)
          std::memcpy(reinterpret_cast<char*>(hints.data()) + f * stride + r * pitch + 4 * c, &v,
                      4);
        packed[f][r * cols + c] = vhx::detail::sanitize(v);
      }
    }
  }
  const vhx::HintMapView hv{hints.data(), rows, cols, pitch, frames};

  // The image: none, grey or colour; now and then one row too many.
  const std::uint8_t im = in.byte();
  const int channels = im % 3 == 1 ? 1 : 3;
  const bool with_image = im % 3 != 0;
  const int irows = im % 23 == 5 ? rows + 1 : rows;
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(irows) * cols * channels * frames + 1);
  std::uint32_t lcg = in.u32();
  for (std::uint8_t& p : pixels) {
    lcg = lcg * 1664525u + 1013904223u;
    p = static_cast<std::uint8_t>((im & 8) ? (lcg >> 30) * 85 : lcg >> 24);  // few or many colours
  }
  const vhx::ImageView iv{
      pixels.data(), irows, cols, channels, static_cast<std::size_t>(cols) * channels, frames};

  vhx::GraphOptions go;
  const std::uint8_t gsel = in.byte();
  go.radius = gsel % 5 == 0 ? in.f32() : static_cast<float>(1 + in.byte() % 12);
  go.tau = gsel % 7 == 0 ? in.f32() : (gsel & 16) ? 0.f : 0.9f;
  go.order = (gsel & 32) ? vhx::EdgeOrder::kLength2d : vhx::EdgeOrder::kLength3d;
  if (gsel % 11 == 3) go.max_edges = in.byte() % 40;

  vhx::LinearOptions lo;
  const std::uint8_t lsel = in.byte();
  lo.tiles.clear();
  for (int k = 0; k < lsel % 4; ++k) {
    const std::uint8_t t = in.byte();
    lo.tiles.push_back(t % 13 == 0 ? static_cast<int>(in.u32()) : 1 + t % 20);
  }
  lo.extrapolate = (lsel & 4) != 0;
  lo.border_tiles = (lsel & 8) != 0;

  const std::size_t out_floats = floats;
  const vhx::ImageView* image = with_image ? &iv : nullptr;

  // ---- the graph expansion: plain, then with the kept workspace ----
  std::vector<float> a(out_floats, kSentinel), b(out_floats, kSentinel);
  vhx::ExpandStats sa, sb;
  const vhx::Status st_a =
      vhx::graph_expand(hv, image, vhx::HintMapView{a.data(), rows, cols, pitch, frames}, go, &sa);
  const vhx::Status st_b = vhx::graph_expand(
      ws, hv, image, vhx::HintMapView{b.data(), rows, cols, pitch, frames}, go, &sb);
  require(st_a.code() == st_b.code() && st_a.needed() == st_b.needed());
  require(std::memcmp(a.data(), b.data(), out_floats * 4) == 0);
  if (!st_a.ok()) {
    require(!st_a.message().empty());
    for (float v : a) require(same_bits(v, kSentinel));
  } else {
    require(sa.nodes == sb.nodes && sa.edges == sb.edges && sa.filled == sb.filled);
    vhx::ExpandStats sum;
    for (int f = 0; f < frames; ++f) {
      vhx::HintMap hf(rows, cols);
      std::copy(packed[f].begin(), packed[f].end(), hf.values().begin());
      vhx::Image imf;
      const bool gate = with_image && go.tau > 0.f;
      if (gate) {
        imf = vhx::Image(rows, cols, channels);
        for (int r = 0; r < rows && cols > 0; ++r)
          std::memcpy(imf.px(r, 0), iv.row(f, r), static_cast<std::size_t>(cols) * channels);
      }
      vhx::ExpandStats so;
      const vhx::HintMap want = vhx_test::oracle_expand(hf, gate ? &imf : nullptr, go, &so);
      sum.nodes += so.nodes;
      sum.edges += so.edges;
      sum.filled += so.filled;
      for (int r = 0; r < rows; ++r) {
        const float* got = reinterpret_cast<const float*>(reinterpret_cast<const char*>(a.data()) +
                                                          f * stride + r * pitch);
        for (int c = 0; c < cols; ++c) {
          require(same_bits(got[c], want.at(r, c)));
          require(got[c] == 0.f || (got[c] > 0.f && std::isfinite(got[c])));
        }
        for (int c = cols; c < cols + pad; ++c) require(same_bits(got[c], kSentinel));
      }
    }
    std::uint64_t hint_count = 0;  // counted apart from the oracle's node list
    for (const std::vector<float>& pf : packed)
      for (float v : pf) hint_count += v > 0.f;
    require(sa.nodes == hint_count);
    require(sa.nodes == sum.nodes && sa.edges == sum.edges && sa.filled == sum.filled);
  }

  // ---- the linear expansion ----
  std::vector<float> l(out_floats, kSentinel);
  vhx::ExpandStats sl;
  const vhx::Status st_l =
      vhx::linear_expand(hv, vhx::HintMapView{l.data(), rows, cols, pitch, frames}, lo, &sl);
  if (!st_l.ok()) {
    require(!st_l.message().empty());
    for (float v : l) require(same_bits(v, kSentinel));
  } else {
    std::uint64_t nodes = 0, filled = 0;
    for (int f = 0; f < frames; ++f) {
      const std::vector<float> want = linear_reference(packed[f], rows, cols, lo);
      for (int r = 0; r < rows; ++r) {
        const float* got = reinterpret_cast<const float*>(reinterpret_cast<const char*>(l.data()) +
                                                          f * stride + r * pitch);
        for (int c = 0; c < cols; ++c) {
          const float before = packed[f][r * cols + c];
          require(same_bits(got[c], want[r * cols + c]));
          nodes += before > 0.f;
          filled += before == 0.f && got[c] > 0.f;
        }
        for (int c = cols; c < cols + pad; ++c) require(same_bits(got[c], kSentinel));
      }
    }
    require(sl.nodes == nodes && sl.filled == filled);
  }
  return 0;
}
