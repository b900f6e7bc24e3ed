// The guided semi-global matcher: the CPU reference against a brute-force
// evaluation of the formulas in vhx/stereo.h on small volumes; every backend
// against the CPU, bit for bit, on random pairs (sizes, D, paths, guidance,
// batches, pitches); what guidance may change; argument errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <vector>

#include "detail/stereo_checks.h"
#include "detail/stereo_math.h"
#include "test_util.h"
#include "vhx/stereo.h"

using vhx::HintMap;
using vhx::Image;
using vhx::StereoGuidance;
using vhx::StereoOptions;

namespace {

// A textured right image and the left image it makes under a disparity
// field: left(x, y) = right(x - d(x, y), y), plus a little noise.
struct Pair {
  Image left, right;
  HintMap gt;
};

Pair random_pair(std::mt19937& rng, int rows, int cols, int max_d) {
  Pair p{Image(rows, cols, 1), Image(rows, cols, 1), HintMap(rows, cols)};
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) p.right.px(y, x)[0] = static_cast<std::uint8_t>(rng() & 0xff);
  const int a = static_cast<int>(rng() % std::max(1, max_d / 2)),
            b = 1 + static_cast<int>(rng() % 3);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const int d = std::min(max_d - 1, a + (x * b) / std::max(1, cols) + (y > rows / 2 ? 2 : 0));
      p.gt.at(y, x) = static_cast<float>(d);
      const int xs = std::max(0, x - d);
      const int noise = static_cast<int>(rng() % 5) - 2;
      p.left.px(y, x)[0] =
          static_cast<std::uint8_t>(std::clamp(p.right.px(y, xs)[0] + noise, 0, 255));
    }
  }
  return p;
}

// ---- brute force: the formulas of vhx/stereo.h, evaluated as written ---------------

std::vector<float> brute_force(const Image& L, const Image& R, const HintMap* hints,
                               const StereoOptions& o) {
  const int H = L.rows(), W = L.cols(), D = o.max_disparity;
  auto census = [&](const Image& im, int x, int y) {
    std::uint64_t code = 0;
    const int c = im.px(y, x)[0];
    for (int v = -3; v <= 3; ++v)
      for (int u = -4; u <= 4; ++u) {
        if (u == 0 && v == 0) continue;
        const int xx = x + u, yy = y + v;
        const int n = (xx >= 0 && xx < W && yy >= 0 && yy < H) ? im.px(yy, xx)[0] : c;
        code = code * 2 + (n < c ? 1 : 0);
      }
    return code;
  };
  const std::vector<int> table = vhx::detail::gsm_table(o.gsm_c);
  auto C = [&](int x, int y, int d) {
    int c = x - d < 0 ? 62 : __builtin_popcountll(census(L, x, y) ^ census(R, x - d, y));
    if (hints != nullptr && o.guidance != StereoGuidance::kNone) {
      const float h = hints->at(y, x);
      if (h > 0.f && std::isfinite(h)) {
        if (o.guidance == StereoGuidance::kGsm) {
          const int q = static_cast<int>(h * 4.f + 0.5f);
          const int g = table[std::min(std::abs(4 * d - q), 1023)];
          c = c + ((o.gsm_k * (64 - g)) >> 6) - ((c * g) >> 7);
        } else if (static_cast<float>(d) < h - o.range_delta ||
                   static_cast<float>(d) > h + o.range_delta) {
          c = 255;
        }
      }
    }
    return c;
  };
  const int dxs[8] = {1, -1, 0, 0, 1, -1, 1, -1}, dys[8] = {0, 0, 1, -1, 1, 1, -1, -1};
  std::vector<long> S(static_cast<std::size_t>(H) * W * D, 0);
  for (int k = 0; k < o.paths; ++k) {
    // L_r(p, .) by the recursion, memoised.
    std::map<std::pair<int, int>, std::vector<long>> memo;
    std::function<const std::vector<long>&(int, int)> Lr = [&](int x,
                                                               int y) -> const std::vector<long>& {
      auto it = memo.find({x, y});
      if (it != memo.end()) return it->second;
      std::vector<long> out(D);
      const int qx = x - dxs[k], qy = y - dys[k];
      if (qx < 0 || qx >= W || qy < 0 || qy >= H) {
        for (int d = 0; d < D; ++d) out[d] = C(x, y, d);
      } else {
        const std::vector<long> prev = Lr(qx, qy);
        const long m = *std::min_element(prev.begin(), prev.end());
        long p2 = o.p2;
        if (o.adaptive_p2) {
          const long g = std::abs(L.px(y, x)[0] - L.px(qy, qx)[0]);
          p2 = std::max<long>(o.p1 + 1, o.p2 * 16 / (16 + g));
        }
        for (int d = 0; d < D; ++d) {
          long best = prev[d];
          if (d > 0) best = std::min(best, prev[d - 1] + o.p1);
          if (d + 1 < D) best = std::min(best, prev[d + 1] + o.p1);
          best = std::min(best, m + p2);
          out[d] = C(x, y, d) + best - m;
        }
      }
      return memo[{x, y}] = out;
    };
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const std::vector<long>& l = Lr(x, y);
        for (int d = 0; d < D; ++d) S[(static_cast<std::size_t>(y) * W + x) * D + d] += l[d];
      }
  }
  auto s = [&](int x, int y, int d) { return S[(static_cast<std::size_t>(y) * W + x) * D + d]; };
  std::vector<int> d16(static_cast<std::size_t>(H) * W), dr(d16.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int best = 0;
      for (int d = 1; d < D; ++d)
        if (s(x, y, d) < s(x, y, best)) best = d;
      int v = 16 * best;
      if (o.subpixel && best > 0 && best < D - 1) {
        const long a = s(x, y, best - 1), b = s(x, y, best), c = s(x, y, best + 1);
        const long den = a + c - 2 * b;
        if (den > 0)
          v = 16 * best + static_cast<int>(std::floor((16.0 * (a - c) + den) / (2.0 * den)));
      }
      d16[static_cast<std::size_t>(y) * W + x] = v;
      int rb = 0;
      for (int d = 1; d < D && x + d < W; ++d)
        if (s(x + d, y, d) < s(x + rb, y, rb)) rb = d;
      dr[static_cast<std::size_t>(y) * W + x] = rb;
    }
  std::vector<float> out(static_cast<std::size_t>(H) * W);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int dv = d16[static_cast<std::size_t>(y) * W + x];
      if (o.median) {
        std::vector<int> v;
        for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
          for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx)
            v.push_back(d16[static_cast<std::size_t>(yy) * W + xx]);
        std::sort(v.begin(), v.end());
        dv = v[(v.size() - 1) / 2];
      }
      const int di = static_cast<int>(std::lround(dv / 16.0 + 1e-9));  // d16 >= 0: round half up
      bool ok = true;
      if (o.lr_tolerance >= 0) {
        ok = x - di >= 0 &&
             std::abs(di - dr[static_cast<std::size_t>(y) * W + x - di]) <= o.lr_tolerance;
      }
      out[static_cast<std::size_t>(y) * W + x] = ok ? dv / 16.f : 0.f;
    }
  return out;
}

StereoOptions random_options(std::mt19937& rng, int D) {
  StereoOptions o;
  o.max_disparity = D;
  o.paths = rng() % 2 ? 8 : 4;
  o.p1 = 3 + static_cast<int>(rng() % 20);
  o.p2 = o.p1 + 1 + static_cast<int>(rng() % 200);
  o.adaptive_p2 = rng() % 2;
  o.subpixel = rng() % 4 != 0;
  o.median = rng() % 2;
  o.lr_tolerance = std::vector<int>{-1, 0, 1, 2}[rng() % 4];
  o.guidance = std::vector<StereoGuidance>{StereoGuidance::kNone, StereoGuidance::kGsm,
                                           StereoGuidance::kRange}[rng() % 3];
  o.gsm_k = static_cast<int>(rng() % 129);
  o.gsm_c = std::uniform_real_distribution<float>(0.3f, 6.f)(rng);
  o.range_delta = std::uniform_real_distribution<float>(0.f, 8.f)(rng);
  return o;
}

HintMap random_stereo_hints(std::mt19937& rng, const HintMap& gt, double density) {
  HintMap h(gt.rows(), gt.cols());
  std::uniform_real_distribution<double> u(0, 1);
  for (int y = 0; y < gt.rows(); ++y)
    for (int x = 0; x < gt.cols(); ++x)
      if (u(rng) < density)
        h.at(y, x) = gt.at(y, x) + std::uniform_real_distribution<float>(-0.7f, 0.7f)(rng) + 0.01f;
  return h;
}

// The census cost's popcount (inline where the target has no popcount
// instruction) against counting the bits one by one.
TEST(StereoReference, PopcountCountsEveryBit) {
  auto bits = [](std::uint64_t v) {
    int n = 0;
    for (int i = 0; i < 64; ++i) n += static_cast<int>((v >> i) & 1u);
    return n;
  };
  std::vector<std::uint64_t> vs = {0,
                                   ~std::uint64_t{0},
                                   0x8000000000000000ull,
                                   1,
                                   0x5555555555555555ull,
                                   0xaaaaaaaaaaaaaaaaull,
                                   0x3fffffffffffffffull};
  for (int i = 0; i < 64; ++i) vs.push_back(std::uint64_t{1} << i);
  std::mt19937_64 rng(64);
  for (int i = 0; i < 10000; ++i) vs.push_back(rng() & rng());
  for (std::uint64_t v : vs) ASSERT_EQ(vhx::detail::popcount64(v), bits(v)) << std::hex << v;
}

TEST(StereoReference, EqualsABruteForceEvaluationOfItsFormulas) {
  std::mt19937 rng(1616);
  for (int k = 0; k < vhx_test::cases(40); ++k) {
    const int rows = 3 + static_cast<int>(rng() % 10), cols = 4 + static_cast<int>(rng() % 14);
    const int D = 1 + static_cast<int>(rng() % 12);
    const Pair p = random_pair(rng, rows, cols, D);
    const StereoOptions o = random_options(rng, D);
    const HintMap hints = random_stereo_hints(rng, p.gt, 0.2);
    HintMap out(rows, cols, -5.f);
    const vhx::ImageView l = p.left.view(), r = p.right.view();
    const vhx::ConstHintMapView hv = hints.view();
    ASSERT_TRUE(vhx::stereo_match(l, r, &hv, out.view(), o).ok());
    const std::vector<float> want = brute_force(p.left, p.right, &hints, o);
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < cols; ++x)
        ASSERT_EQ(out.at(y, x), want[static_cast<std::size_t>(y) * cols + x])
            << "case " << k << " pixel (" << y << "," << x << ") " << rows << "x" << cols
            << " D=" << D << " paths " << o.paths;
  }
}

// Guidance touches the costs of hinted pixels only: with one hint, the
// costs of every other pixel are the unguided ones, and the hinted pixel's
// change as the formula says.
TEST(StereoReference, GuidanceChangesOnlyHintedPixelsCosts) {
  std::mt19937 rng(7);
  const Pair p = random_pair(rng, 20, 30, 16);
  HintMap one(20, 30);
  one.at(9, 17) = 6.3f;
  for (StereoGuidance g : {StereoGuidance::kGsm, StereoGuidance::kRange}) {
    StereoOptions o;
    o.max_disparity = 16;
    o.guidance = g;
    std::vector<std::uint8_t> base, guided;
    ASSERT_TRUE(
        vhx::detail::cpu_stereo_costs(p.left.view(), p.right.view(), nullptr, o, 0, &base).ok());
    const vhx::ConstHintMapView hv = one.view();
    ASSERT_TRUE(
        vhx::detail::cpu_stereo_costs(p.left.view(), p.right.view(), &hv, o, 0, &guided).ok());
    ASSERT_EQ(base.size(), guided.size());
    std::size_t changed = 0;
    for (std::size_t i = 0; i < base.size(); ++i) {
      const std::size_t pix = i / 16;
      if (pix != static_cast<std::size_t>(9 * 30 + 17)) {
        ASSERT_EQ(base[i], guided[i]) << "an unhinted pixel's cost changed";
      } else {
        changed += base[i] != guided[i];
        const int d = static_cast<int>(i % 16);
        if (g == StereoGuidance::kRange) {
          EXPECT_EQ(guided[i], (d < 6.3f - 3.f || d > 6.3f + 3.f) ? 255 : base[i]) << d;
        } else if (d == 6) {
          EXPECT_LE(guided[i], base[i]) << "the cost at the hint must not rise";
        } else if (d == 15 || d == 0) {
          EXPECT_GE(guided[i], base[i]) << "a cost far from the hint must not fall";
        }
      }
    }
    EXPECT_GT(changed, 0u);
  }
}

// ---- every backend equals the CPU ---------------------------------------------------

class StereoBackends : public vhx_test::BackendTest {};

TEST_P(StereoBackends, EqualTheCpuOnRandomPairs) {
  std::mt19937 rng(2468);
  for (int k = 0; k < vhx_test::cases(60); ++k) {
    const int rows = 1 + static_cast<int>(rng() % 70), cols = 1 + static_cast<int>(rng() % 110);
    // Every disparities-a-lane count K = ceil(D / 32) of the CUDA kernels, with
    // D a multiple of K (vector loads) and not (65, 150, 250: K = 3, 5, 8).
    const int D =
        std::vector<int>{1, 2, 7, 31, 32, 33, 64, 65, 100, 128, 150, 250, 256}[rng() % 13];
    const int frames = 1 + static_cast<int>(rng() % 2);
    const StereoOptions o = random_options(rng, D);
    std::vector<Pair> pairs;
    std::vector<HintMap> hints;
    for (int f = 0; f < frames; ++f) {
      pairs.push_back(random_pair(rng, rows, cols, std::max(1, std::min(D, cols))));
      hints.push_back(
          random_stereo_hints(rng, pairs[f].gt, std::vector<double>{0, 0.01, 0.3}[rng() % 3]));
    }
    // One stack of frames with padded rows.
    const int pad = static_cast<int>(rng() % 5);
    const std::size_t ip = static_cast<std::size_t>(cols + pad), hp = (cols + pad) * 4;
    std::vector<std::uint8_t> L(ip * rows * frames, 77), R(L.size(), 99);
    std::vector<float> Hs(static_cast<std::size_t>(cols + pad) * rows * frames, -1.f);
    for (int f = 0; f < frames; ++f)
      for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x) {
          L[(f * rows + y) * ip + x] = pairs[f].left.px(y, x)[0];
          R[(f * rows + y) * ip + x] = pairs[f].right.px(y, x)[0];
          Hs[(static_cast<std::size_t>(f) * rows + y) * (cols + pad) + x] = hints[f].at(y, x);
        }
    const vhx::ImageView lv{L.data(), rows, cols, 1, ip, frames},
        rv{R.data(), rows, cols, 1, ip, frames};
    const vhx::ConstHintMapView hv{Hs.data(), rows, cols, hp, frames};
    HintMap got(rows * frames, cols, -3.f);
    const vhx::HintMapView gv{got.data(), rows, cols, static_cast<std::size_t>(cols) * 4, frames};
    vhx::StereoStats st;
    const vhx::Status s = vhx::stereo_match(lv, rv, &hv, gv, o, &st, backend());
    ASSERT_TRUE(s.ok()) << s.to_string();
    vhx::StereoStats want_total;
    for (int f = 0; f < frames; ++f) {
      HintMap want(rows, cols);
      vhx::StereoStats ws;
      const vhx::ImageView l1 = pairs[f].left.view(), r1 = pairs[f].right.view();
      const vhx::ConstHintMapView h1 = hints[f].view();
      ASSERT_TRUE(vhx::stereo_match(l1, r1, &h1, want.view(), o, &ws).ok());
      for (int y = 0; y < rows; ++y)
        for (int x = 0; x < cols; ++x)
          ASSERT_EQ(got.at(f * rows + y, x), want.at(y, x))
              << "case " << k << " frame " << f << " pixel (" << y << "," << x << ") D=" << D
              << " paths " << o.paths << " guidance " << static_cast<int>(o.guidance);
      want_total.valid += ws.valid;
      want_total.guided += ws.guided;
    }
    EXPECT_EQ(st.valid, want_total.valid);
    EXPECT_EQ(st.guided, want_total.guided);
    EXPECT_EQ(st.pixels, static_cast<std::uint64_t>(rows) * cols * frames);
  }
}

// The largest path sums the options allow: P2 = 1024 and range guidance that
// sets every cost but one to 255, the hinted disparity jumping between the
// ends of the range from pixel to pixel, so that L approaches 255 + P2 along
// the paths (the 8 paths' sums reach 6,654 to 7,090, measured with a
// temporary print in the brute force; the bound is 8 x 1,279). The CUDA
// kernels add the paths' 16-bit sums as fields of wider words, exact only while
// no sum carries out of its 16 bits: this checks every backend against the
// formulas evaluated in unbounded integers, at every lane layout
// (K = ceil(D / 32) with and without vector sums).
TEST_P(StereoBackends, EqualTheFormulasAtTheLargestSums) {
  std::mt19937 rng(97);
  for (const int D : {2, 7, 33, 128, 256}) {
    const int rows = 5, cols = D + 14;
    const Pair p = random_pair(rng, rows, cols, D);
    HintMap hints(rows, cols);
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < cols; ++x)
        hints.at(y, x) = (x + y) % 2 != 0 ? 1.f : static_cast<float>(D - 1);
    StereoOptions o;
    o.max_disparity = D;
    o.paths = 8;
    o.p1 = 1000;
    o.p2 = 1024;
    o.adaptive_p2 = false;
    o.guidance = StereoGuidance::kRange;
    o.range_delta = 0.f;
    o.lr_tolerance = -1;
    o.median = false;
    HintMap out(rows, cols, -5.f);
    const vhx::ImageView l = p.left.view(), r = p.right.view();
    const vhx::ConstHintMapView hv = hints.view();
    const vhx::Status s = vhx::stereo_match(l, r, &hv, out.view(), o, nullptr, backend());
    ASSERT_TRUE(s.ok()) << s.to_string();
    const std::vector<float> want = brute_force(p.left, p.right, &hints, o);
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < cols; ++x)
        ASSERT_EQ(out.at(y, x), want[static_cast<std::size_t>(y) * cols + x])
            << "pixel (" << y << "," << x << ") D=" << D;
  }
}

// Rows either side of the widest the CUDA matcher's row-wise winner takes
// (6,144 columns: a row's left and right winner keys in 48 KB of shared
// memory; wider rows take the gather kernel): every backend equals
// the CPU at both widths, with the left-right check on, so the right
// winner decides which pixels stay.
TEST_P(StereoBackends, EqualTheCpuEitherSideOfTheRowWinnersWidth) {
  std::mt19937 rng(1357);
  for (const int cols : {6144, 6145}) {
    const int rows = 3, D = 40;
    const Pair p = random_pair(rng, rows, cols, D);
    const HintMap hints = random_stereo_hints(rng, p.gt, 0.01);
    StereoOptions o;
    o.max_disparity = D;
    o.paths = 8;
    o.lr_tolerance = 0;
    o.guidance = StereoGuidance::kGsm;
    const vhx::ImageView l = p.left.view(), r = p.right.view();
    const vhx::ConstHintMapView hv = hints.view();
    HintMap got(rows, cols, -5.f), want(rows, cols);
    vhx::StereoStats gs, ws;
    ASSERT_TRUE(vhx::stereo_match(l, r, &hv, want.view(), o, &ws).ok());
    const vhx::Status s = vhx::stereo_match(l, r, &hv, got.view(), o, &gs, backend());
    ASSERT_TRUE(s.ok()) << s.to_string();
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < cols; ++x)
        ASSERT_EQ(got.at(y, x), want.at(y, x))
            << cols << " columns, pixel (" << y << "," << x << ")";
    EXPECT_EQ(gs.valid, ws.valid);
    EXPECT_GT(ws.valid, 0u);
    EXPECT_LT(ws.valid, static_cast<std::uint64_t>(rows) * cols) << "the check removed no pixel";
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, StereoBackends, testing::ValuesIn(vhx_test::built_backends()),
                         vhx_test::backend_param_name);

TEST(StereoArguments, AreRefusedWithClearMessages) {
  Image l(10, 12, 1), r(10, 12, 1), colour(10, 12, 3), small(9, 12, 1);
  HintMap out(10, 12), hints_small(10, 11);
  auto msg = [&](const Image& a, const Image& b, const HintMap* h, StereoOptions o) {
    const vhx::ImageView av = a.view(), bv = b.view();
    vhx::ConstHintMapView hv;
    if (h) hv = h->view();
    const vhx::Status s = vhx::stereo_match(av, bv, h ? &hv : nullptr, out.view(), o);
    EXPECT_EQ(s.code(), vhx::Code::kInvalidArgument);
    return s.message();
  };
  StereoOptions o;
  EXPECT_NE(msg(l, small, nullptr, o).find("right image is 12x9"), std::string::npos);
  EXPECT_NE(msg(colour, r, nullptr, o).find("grey"), std::string::npos);
  EXPECT_NE(msg(l, r, &hints_small, o).find("hints are 11x10"), std::string::npos);
  o.max_disparity = 257;
  EXPECT_NE(msg(l, r, nullptr, o).find("max_disparity must be 1 .. 256 (got 257)"),
            std::string::npos);
  o.max_disparity = 64;
  o.paths = 6;
  EXPECT_NE(msg(l, r, nullptr, o).find("paths must be 4 or 8"), std::string::npos);
  o.paths = 8;
  o.p2 = o.p1;
  EXPECT_NE(msg(l, r, nullptr, o).find("P1 < P2"), std::string::npos);
}

}  // namespace
