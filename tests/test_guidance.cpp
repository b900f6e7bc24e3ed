// The guidance operators: formulas against values worked out by hand, bad
// arguments, and CUDA against the CPU on random tensors (exact where the
// arithmetic is; within 8 ulps where exp and tanh are involved).
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <random>

#include "test_util.h"
#include "vhx/guidance.h"
#if VHX_WITH_CUDA
#include <cuda_runtime_api.h>

#include "vhx/cuda_guidance.h"
#endif

using vhx::HintMap;
namespace g = vhx::guidance;

namespace {

TEST(Downsample, NearestKeepsOnlyThePixelAtSiSjAndDividesByS) {
  HintMap h(4, 6);
  h.at(0, 0) = 8.f;   // kept: (0, 0)
  h.at(0, 1) = 9.f;   // dropped
  h.at(2, 4) = 12.f;  // kept: (1, 2)
  h.at(3, 3) = 20.f;  // dropped
  HintMap out(2, 3, -1.f);
  ASSERT_TRUE(g::downsample_hints(h.view(), out.view(), 2, g::Downsample::kNearest).ok());
  EXPECT_EQ(out.at(0, 0), 4.f);
  EXPECT_EQ(out.at(1, 2), 6.f);
  EXPECT_EQ(out.at(0, 1), 0.f);
  EXPECT_EQ(out.at(1, 1), 0.f);
}

TEST(Downsample, ValidMeanAveragesTheValidHintsOfEachCell) {
  HintMap h(3, 5);  // scale 2: out is 2 x 3, the last row and column partial
  h.at(0, 0) = 4.f;
  h.at(1, 1) = 8.f;
  h.at(0, 1) = NAN;  // not a hint
  h.at(1, 2) = 10.f;
  h.at(2, 4) = 6.f;  // alone in the corner cell
  HintMap out(2, 3, -1.f);
  ASSERT_TRUE(g::downsample_hints(h.view(), out.view(), 2, g::Downsample::kValidMean).ok());
  EXPECT_EQ(out.at(0, 0), 3.f);  // (4 + 8) / 2 / 2
  EXPECT_EQ(out.at(0, 1), 5.f);  // 10 / 1 / 2
  EXPECT_EQ(out.at(1, 2), 3.f);  // 6 / 2
  EXPECT_EQ(out.at(1, 0), 0.f);
  HintMap wrong(1, 3);
  const vhx::Status s = g::downsample_hints(h.view(), wrong.view(), 2, g::Downsample::kValidMean);
  EXPECT_EQ(s.code(), vhx::Code::kInvalidArgument);
  EXPECT_NE(s.message().find("is 2x3x1"), std::string::npos) << s.message();
  EXPECT_EQ(g::downsample_hints(h.view(), out.view(), 0, g::Downsample::kNearest).code(),
            vhx::Code::kInvalidArgument);
}

TEST(Gsm, ModulatesOnlyHintedPixelsByAGaussianPeak) {
  g::VolumeShape sh{1, 2, 6, 1, 2};  // N C D H W
  std::vector<float> f(sh.elements(), 2.f), out(sh.elements());
  HintMap h(1, 2);
  h.at(0, 0) = 3.f;  // pixel 1 has no hint
  ASSERT_TRUE(g::gsm_modulate(f.data(), out.data(), sh, h.view()).ok());
  auto at = [&](int c, int d, int x) { return out[(c * 6 + d) * 2 + x]; };
  for (int c = 0; c < 2; ++c) {
    EXPECT_EQ(at(c, 3, 0), 20.f);                                 // k * F at d = h
    EXPECT_NEAR(at(c, 4, 0), 2.f * 10.f * std::exp(-0.5), 2e-6);  // one plane away
    EXPECT_NEAR(at(c, 5, 0), 2.f * 10.f * std::exp(-2.0), 2e-6);
    EXPECT_NEAR(at(c, 0, 0), 2.f * 10.f * std::exp(-4.5), 2e-7);
    for (int d = 0; d < 6; ++d) EXPECT_EQ(at(c, d, 1), 2.f);  // no hint: G = F
  }
  g::GsmOptions wide;
  wide.k = 5.f;
  wide.c = 2.f;
  ASSERT_TRUE(g::gsm_modulate(f.data(), out.data(), sh, h.view(), wide).ok());
  EXPECT_NEAR(at(0, 5, 0), 2.f * 5.f * std::exp(-4.0 / 8.0), 2e-6);
  // In place equals out of place.
  std::vector<float> inplace(f);
  ASSERT_TRUE(g::gsm_modulate(inplace.data(), inplace.data(), sh, h.view(), wide).ok());
  EXPECT_EQ(inplace, out);
  // Shape checks name the mismatch.
  HintMap small(1, 1);
  const vhx::Status s = g::gsm_modulate(f.data(), out.data(), sh, small.view());
  EXPECT_NE(s.message().find("volume's H x W x N is 1x2x1"), std::string::npos) << s.message();
  g::GsmOptions bad;
  bad.c = 0.f;
  EXPECT_EQ(g::gsm_modulate(f.data(), out.data(), sh, h.view(), bad).code(),
            vhx::Code::kInvalidArgument);
}

TEST(SearchRange, CentredOnTheHintOrTheFullRange) {
  HintMap h(1, 2);
  h.at(0, 0) = 10.f;
  g::SearchRangeOptions o;
  o.candidates = 3;
  o.dmin = 0.f;
  o.dmax = 96.f;
  std::vector<float> out(3 * 2);
  ASSERT_TRUE(g::hint_search_range(h.view(), out.data(), o).ok());
  EXPECT_EQ(out[0 * 2 + 0], 10.f * (1.f - 0.2f));  // lo = h (1 - alpha) = 8
  EXPECT_EQ(out[1 * 2 + 0], 10.f);
  EXPECT_EQ(out[2 * 2 + 0], 10.f * (1.f + 0.2f));  // hi = 12
  EXPECT_EQ(out[0 * 2 + 1], 0.f);                  // no hint: dmin .. dmax
  EXPECT_EQ(out[1 * 2 + 1], 48.f);
  EXPECT_EQ(out[2 * 2 + 1], 96.f);
  o.candidates = 1;
  EXPECT_EQ(g::hint_search_range(h.view(), out.data(), o).code(), vhx::Code::kInvalidArgument);
}

TEST(Confidence, MatchingFeaturesKeepAHintOthersRemoveIt) {
  // C = 2, H = 1, W = 4, unit feature vectors.
  const g::FeatureShape sh{1, 2, 1, 4};
  // fl at x: (1, 0) everywhere. fr: (1,0) (0,1) (1,0) (0,1)
  const std::vector<float> fl = {1, 1, 1, 1, 0, 0, 0, 0};
  const std::vector<float> fr = {1, 0, 1, 0, 0, 1, 0, 1};
  HintMap h(1, 4), filt(1, 4), conf(1, 4);
  h.at(0, 2) = 2.f;  // x - h = 0: fr = (1, 0), distance 0, conf 1: kept
  h.at(0, 3) = 2.f;  // x - h = 1: fr = (0, 1), distance^2 2: conf 1 - tanh(2) removed
  h.at(0, 1) = 2.f;  // x - h = -1: outside, conf 0
  ASSERT_TRUE(
      g::confidence_filter(fl.data(), fr.data(), sh, h.view(), filt.view(), conf.view()).ok());
  EXPECT_EQ(conf.at(0, 2), 1.f);
  EXPECT_EQ(filt.at(0, 2), 2.f);
  EXPECT_NEAR(conf.at(0, 3), 1.0 - std::tanh(2.0), 1e-7);
  EXPECT_EQ(filt.at(0, 3), 0.f);
  EXPECT_EQ(conf.at(0, 1), 0.f);
  EXPECT_EQ(filt.at(0, 1), 0.f);
  EXPECT_EQ(conf.at(0, 0), 0.f);  // no hint

  // A fractional hint interpolates fr linearly: x = 3, h = 1.5 -> xr = 1.5,
  // fr = 0.5 (0,1) + 0.5 (1,0) = (0.5, 0.5); |(1,0) - (0.5,0.5)|^2 = 0.5.
  HintMap h2(1, 4);
  h2.at(0, 3) = 1.5f;
  ASSERT_TRUE(
      g::confidence_filter(fl.data(), fr.data(), sh, h2.view(), filt.view(), conf.view()).ok());
  EXPECT_NEAR(conf.at(0, 3), 1.0 - std::tanh(0.5), 1e-7);
  g::ConfidenceOptions low;
  low.tau = 0.5f;  // 1 - tanh(0.5) = 0.538 > 0.5: kept now
  ASSERT_TRUE(
      g::confidence_filter(fl.data(), fr.data(), sh, h2.view(), filt.view(), conf.view(), low)
          .ok());
  EXPECT_EQ(filt.at(0, 3), 1.5f);
  // xr exactly W - 1 is inside the image.
  HintMap h3(1, 4);
  h3.at(0, 3) = 0.f;
  h3.at(0, 3) = 1e-30f;  // xr rounds to 3.0 = W - 1
  ASSERT_TRUE(
      g::confidence_filter(fl.data(), fr.data(), sh, h3.view(), filt.view(), conf.view()).ok());
  EXPECT_NEAR(conf.at(0, 3), 1.0 - std::tanh(2.0), 1e-7);
  // In place: filtered may be the hints.
  HintMap h4 = h;
  ASSERT_TRUE(
      g::confidence_filter(fl.data(), fr.data(), sh, h4.view(), h4.view(), conf.view()).ok());
  EXPECT_EQ(h4.at(0, 2), 2.f);
  EXPECT_EQ(h4.at(0, 3), 0.f);
  EXPECT_EQ(g::confidence_filter(fl.data(), fr.data(), sh, h4.view(), h4.view(), h4.view()).code(),
            vhx::Code::kInvalidArgument);
}

#if VHX_WITH_CUDA

#define REQUIRE_GPU()                                                    \
  do {                                                                   \
    const vhx::Status s_ = vhx::cuda_status();                           \
    if (!s_.ok()) GTEST_SKIP() << "CUDA test skipped: " << s_.message(); \
  } while (0)

// Device copies of host vectors.
template <class T>
struct Dev {
  T* p = nullptr;
  std::size_t n = 0;
  explicit Dev(const std::vector<T>& v) : n(v.size()) {
    EXPECT_EQ(cudaMalloc(reinterpret_cast<void**>(&p), std::max<std::size_t>(1, n * sizeof(T))),
              cudaSuccess);
    if (n) {
      EXPECT_EQ(cudaMemcpy(p, v.data(), n * sizeof(T), cudaMemcpyHostToDevice), cudaSuccess);
    }
  }
  explicit Dev(std::size_t count) : n(count) {
    EXPECT_EQ(cudaMalloc(reinterpret_cast<void**>(&p), std::max<std::size_t>(1, n * sizeof(T))),
              cudaSuccess);
    EXPECT_EQ(cudaMemset(p, 0xCD, std::max<std::size_t>(1, n * sizeof(T))), cudaSuccess);
  }
  ~Dev() { cudaFree(p); }
  std::vector<T> get() const {
    std::vector<T> v(n);
    if (n) {
      EXPECT_EQ(cudaMemcpy(v.data(), p, n * sizeof(T), cudaMemcpyDeviceToHost), cudaSuccess);
    }
    return v;
  }
};

// Hints of N frames packed [N][H][W] (pitch = W floats).
std::vector<float> random_hint_stack(std::mt19937& rng, int n, int rows, int cols, double density,
                                     float dmax) {
  std::vector<float> v;
  for (int f = 0; f < n; ++f) {
    HintMap m = vhx_test::random_hints(rng, rows, cols, density, dmax);
    v.insert(v.end(), m.values().begin(), m.values().end());
  }
  return v;
}

vhx::HintMapView stack_view(float* p, int n, int rows, int cols) {
  return vhx::HintMapView{p, rows, cols, static_cast<std::size_t>(cols) * 4, n};
}

// The modulation's tolerance: 8 ulps of the larger magnitude (relative
// 2^-20). Where exp(-(d-h)^2 / 2c^2) underflows, the factor is subnormal and
// keeps fewer bits, which CUDA and the C library round differently, so
// magnitudes below 2^-100 count as 2^-100 (an absolute 2^-120, far below any
// cost a network uses).
testing::AssertionResult within_ulps(const std::vector<float>& a, const std::vector<float>& b) {
  for (std::size_t k = 0; k < a.size(); ++k) {
    const float mag = std::max({std::fabs(a[k]), std::fabs(b[k]), std::ldexp(1.f, -100)});
    if (!(std::fabs(a[k] - b[k]) <= std::ldexp(mag, -20))) {
      return testing::AssertionFailure() << "element " << k << ": " << a[k] << " vs " << b[k];
    }
  }
  return testing::AssertionSuccess();
}

// The confidence's tolerance: conf = 1 - tanh(.) lies in [0, 1], and tanh's
// few-ulp differences near 1 stay absolute after the subtraction: 8 ulps of
// 1.0 (2^-21).
constexpr float kConfTolerance = 1.f / (1 << 21);
testing::AssertionResult within_abs(const std::vector<float>& a, const std::vector<float>& b,
                                    float tol) {
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (!(std::fabs(a[k] - b[k]) <= tol)) {
      return testing::AssertionFailure() << "element " << k << ": " << a[k] << " vs " << b[k];
    }
  }
  return testing::AssertionSuccess();
}

TEST(GuidanceCuda, DownsampleAndSearchRangeAreExact) {
  REQUIRE_GPU();
  std::mt19937 rng(3);
  for (int k = 0; k < vhx_test::cases(40); ++k) {
    const int n = 1 + static_cast<int>(rng() % 3), rows = 1 + static_cast<int>(rng() % 70),
              cols = 1 + static_cast<int>(rng() % 90), scale = 1 + static_cast<int>(rng() % 5);
    std::vector<float> h = random_hint_stack(rng, n, rows, cols, 0.2, 150.f);
    Dev<float> dh(h);
    const int orows = (rows + scale - 1) / scale, ocols = (cols + scale - 1) / scale;
    for (g::Downsample mode : {g::Downsample::kNearest, g::Downsample::kValidMean}) {
      std::vector<float> want(static_cast<std::size_t>(n) * orows * ocols);
      ASSERT_TRUE(g::downsample_hints(stack_view(h.data(), n, rows, cols),
                                      stack_view(want.data(), n, orows, ocols), scale, mode)
                      .ok());
      Dev<float> dout(want.size());
      ASSERT_TRUE(vhx::cuda::downsample_hints(stack_view(dh.p, n, rows, cols),
                                              stack_view(dout.p, n, orows, ocols), scale, mode,
                                              nullptr)
                      .ok());
      ASSERT_EQ(cudaDeviceSynchronize(), cudaSuccess);
      const std::vector<float> got = dout.get();
      ASSERT_EQ(std::memcmp(got.data(), want.data(), want.size() * 4), 0)
          << "downsample case " << k;
    }
    g::SearchRangeOptions o;
    o.candidates = 2 + static_cast<int>(rng() % 40);
    o.alpha = 0.05f * static_cast<float>(rng() % 8);
    o.dmax = 48.f + static_cast<float>(rng() % 100);
    std::vector<float> want(static_cast<std::size_t>(n) * o.candidates * rows * cols);
    ASSERT_TRUE(g::hint_search_range(stack_view(h.data(), n, rows, cols), want.data(), o).ok());
    Dev<float> dout(want.size());
    ASSERT_TRUE(
        vhx::cuda::hint_search_range(stack_view(dh.p, n, rows, cols), dout.p, o, nullptr).ok());
    ASSERT_EQ(cudaDeviceSynchronize(), cudaSuccess);
    const std::vector<float> got = dout.get();
    ASSERT_EQ(std::memcmp(got.data(), want.data(), want.size() * 4), 0) << "range case " << k;
  }
}

TEST(GuidanceCuda, GsmWithinEightUlps) {
  REQUIRE_GPU();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-3.f, 3.f);
  for (int k = 0; k < vhx_test::cases(12); ++k) {
    g::VolumeShape sh{1 + static_cast<int>(rng() % 2), 1 + static_cast<int>(rng() % 8),
                      1 + static_cast<int>(rng() % 48), 1 + static_cast<int>(rng() % 40),
                      1 + static_cast<int>(rng() % 60)};
    std::vector<float> f(sh.elements());
    for (float& x : f) x = u(rng);
    std::vector<float> h = random_hint_stack(rng, sh.batch, sh.height, sh.width, 0.3,
                                             static_cast<float>(sh.disparities));
    g::GsmOptions o;
    o.k = 1.f + static_cast<float>(rng() % 20);
    o.c = 0.5f + 0.25f * static_cast<float>(rng() % 8);
    std::vector<float> want(f.size());
    ASSERT_TRUE(g::gsm_modulate(f.data(), want.data(), sh,
                                stack_view(h.data(), sh.batch, sh.height, sh.width), o)
                    .ok());
    Dev<float> df(f), dh(h), dout(f.size());
    ASSERT_TRUE(vhx::cuda::gsm_modulate(df.p, dout.p, sh,
                                        stack_view(dh.p, sh.batch, sh.height, sh.width), o, nullptr)
                    .ok());
    ASSERT_TRUE(vhx::cuda::gsm_modulate(df.p, df.p, sh,
                                        stack_view(dh.p, sh.batch, sh.height, sh.width), o,
                                        nullptr)
                    .ok());  // in place
    ASSERT_EQ(cudaDeviceSynchronize(), cudaSuccess);
    EXPECT_TRUE(within_ulps(dout.get(), want)) << "case " << k;
    EXPECT_EQ(df.get(), dout.get());
  }
}

TEST(GuidanceCuda, ConfidenceWithinToleranceAndTheSameDecisions) {
  REQUIRE_GPU();
  std::mt19937 rng(7);
  std::normal_distribution<float> nd(0.f, 1.f);
  for (int k = 0; k < vhx_test::cases(10); ++k) {
    const g::FeatureShape sh{1 + static_cast<int>(rng() % 2), 1 + static_cast<int>(rng() % 64),
                             1 + static_cast<int>(rng() % 40), 12 + static_cast<int>(rng() % 80)};
    const std::size_t plane = static_cast<std::size_t>(sh.height) * sh.width;
    // The right features are the left ones shifted by a true disparity D,
    // plus a little noise: hints at D find matching features, others do not.
    const int D = 1 + static_cast<int>(rng() % 8);
    std::vector<float> fl(plane * sh.channels * sh.batch), fr(fl.size());
    for (float& x : fl) x = nd(rng);
    for (int n = 0; n < sh.batch; ++n) {
      for (int c = 0; c < sh.channels; ++c) {
        for (int y = 0; y < sh.height; ++y) {
          const std::size_t row =
              ((static_cast<std::size_t>(n) * sh.channels + c) * sh.height + y) * sh.width;
          for (int x = 0; x < sh.width; ++x) {
            fr[row + x] = (x + D < sh.width ? fl[row + x + D] : nd(rng)) + 0.05f * nd(rng);
          }
        }
      }
    }
    for (std::vector<float>* v : {&fl, &fr}) {  // L2-normalise each pixel's vector
      for (int n = 0; n < sh.batch; ++n) {
        for (std::size_t p = 0; p < plane; ++p) {
          double s = 0;
          for (int c = 0; c < sh.channels; ++c)
            s += std::pow((*v)[(n * sh.channels + c) * plane + p], 2);
          for (int c = 0; c < sh.channels; ++c) {
            (*v)[(n * sh.channels + c) * plane + p] /= static_cast<float>(std::sqrt(s));
          }
        }
      }
    }
    // Hints: the true disparity, near it (interpolated), wrong, or none.
    std::vector<float> h(plane * sh.batch, 0.f);
    for (float& x : h) {
      const unsigned u = rng() % 10;
      x = u < 3   ? static_cast<float>(D)
          : u < 5 ? static_cast<float>(D) + 0.25f * static_cast<float>(rng() % 4)
          : u < 7 ? 1.f + static_cast<float>(rng() % 20)
                  : 0.f;
    }
    std::vector<float> wf(h.size()), wc(h.size());
    auto hv = stack_view(h.data(), sh.batch, sh.height, sh.width);
    ASSERT_TRUE(g::confidence_filter(fl.data(), fr.data(), sh, hv,
                                     stack_view(wf.data(), sh.batch, sh.height, sh.width),
                                     stack_view(wc.data(), sh.batch, sh.height, sh.width))
                    .ok());
    Dev<float> dfl(fl), dfr(fr), dh(h), df(h.size()), dc(h.size());
    ASSERT_TRUE(vhx::cuda::confidence_filter(dfl.p, dfr.p, sh,
                                             stack_view(dh.p, sh.batch, sh.height, sh.width),
                                             stack_view(df.p, sh.batch, sh.height, sh.width),
                                             stack_view(dc.p, sh.batch, sh.height, sh.width),
                                             g::ConfidenceOptions{}, nullptr)
                    .ok());
    ASSERT_EQ(cudaDeviceSynchronize(), cudaSuccess);
    const std::vector<float> gc = dc.get(), gf = df.get();
    EXPECT_TRUE(within_abs(gc, wc, kConfTolerance)) << "case " << k;
    int kept = 0, removed = 0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      kept += wf[i] > 0.f;
      removed += h[i] > 0.f && wf[i] == 0.f;
      if (std::fabs(wc[i] - 0.9f) <= kConfTolerance) continue;  // within the tolerance of tau
      ASSERT_EQ(gf[i], wf[i]) << "pixel " << i << " conf " << wc[i];
    }
    EXPECT_GT(kept, 0) << "no hint survived: the test would not test the filter";
    EXPECT_GT(removed, 0) << "no hint was removed: the test would not test the filter";
  }
}

#endif  // VHX_WITH_CUDA

}  // namespace
