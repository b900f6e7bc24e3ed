// Shared helpers for the vhx tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "vhx/backend.h"
#include "vhx/graph.h"
#include "vhx/linear.h"
#include "vhx/views.h"

namespace vhx {
// Backends print by name in test names and messages.
inline void PrintTo(Backend b, std::ostream* os) { *os << backend_name(b); }
}  // namespace vhx

namespace vhx_test {

// The data set (../shared/data, or $VHX_DATA) for the real-data tests, which
// skip, saying why, when it is absent.
inline std::string data_dir() {
  if (const char* e = std::getenv("VHX_DATA")) return e;
#ifdef VHX_TEST_DATA_DIR
  return VHX_TEST_DATA_DIR;
#else
  return "../shared/data";
#endif
}

#define VHX_REQUIRE_DATA()                                                              \
  do {                                                                                  \
    std::ifstream vhx_probe_(vhx_test::data_dir() + "/scenes.tsv");                     \
    if (!vhx_probe_)                                                                    \
      GTEST_SKIP() << "real-data test skipped: no data set at " << vhx_test::data_dir() \
                   << " (set VHX_DATA to the folder holding scenes.tsv)";               \
  } while (0)

// The number of random cases to run: n, or n / 10 (at least 1) when
// VHX_TEST_QUICK is set (for runs under compute-sanitizer, which is slow).
inline int cases(int n) {
  const char* q = std::getenv("VHX_TEST_QUICK");
  return (q != nullptr && *q != '\0' && *q != '0') ? std::max(1, n / 10) : n;
}

// Every backend this build has: CPU, and CUDA when it was compiled in. A test
// on a backend that cannot run here skips with the reason.
inline std::vector<vhx::Backend> built_backends() {
  std::vector<vhx::Backend> b{vhx::Backend::kCpu};
  if (vhx::cuda_built()) b.push_back(vhx::Backend::kCuda);
  return b;
}

inline std::string backend_param_name(const testing::TestParamInfo<vhx::Backend>& info) {
  return vhx::backend_name(info.param);
}

// Skips the current test (with the reason) when `b` cannot run here.
#define VHX_SKIP_IF_UNAVAILABLE(b)                                                       \
  do {                                                                                   \
    if ((b) == vhx::Backend::kCuda) {                                                    \
      const vhx::Status vhx_cuda_ = vhx::cuda_status();                                  \
      if (!vhx_cuda_.ok()) GTEST_SKIP() << "CUDA test skipped: " << vhx_cuda_.message(); \
    }                                                                                    \
  } while (0)

class BackendTest : public testing::TestWithParam<vhx::Backend> {
 protected:
  void SetUp() override { VHX_SKIP_IF_UNAVAILABLE(GetParam()); }
  vhx::Backend backend() const { return GetParam(); }
};

// Bitwise equality of two maps (NaN-safe), with the first difference reported.
inline testing::AssertionResult SameBits(vhx::ConstHintMapView a, vhx::ConstHintMapView b) {
  if (a.rows != b.rows || a.cols != b.cols || a.frames != b.frames) {
    return testing::AssertionFailure()
           << "shapes differ: " << a.rows << "x" << a.cols << "x" << a.frames << " vs " << b.rows
           << "x" << b.cols << "x" << b.frames;
  }
  std::size_t diffs = 0;
  std::string first;
  for (int f = 0; f < a.frames; ++f) {
    for (int r = 0; r < a.rows; ++r) {
      for (int c = 0; c < a.cols; ++c) {
        const float x = a.row(f, r)[c], y = b.row(f, r)[c];
        if (std::memcmp(&x, &y, 4) != 0) {
          if (diffs++ == 0) {
            first = "frame " + std::to_string(f) + " pixel (" + std::to_string(r) + "," +
                    std::to_string(c) + "): " + std::to_string(x) + " vs " + std::to_string(y);
          }
        }
      }
    }
  }
  if (diffs == 0) return testing::AssertionSuccess();
  return testing::AssertionFailure() << diffs << " pixel(s) differ; first at " << first;
}

// A random sparse hint map: `density` of the pixels hold a disparity from
// piecewise planes (so that 3D radii matter), the rest 0; a few pixels hold
// "no hint" values (NaN, -1, +Inf) that must read as empty.
inline vhx::HintMap random_hints(std::mt19937& rng, int rows, int cols, double density,
                                 float dmax = 40.f) {
  vhx::HintMap m(rows, cols);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const float a = 1.f + dmax * u(rng) * 0.5f, b = (u(rng) - 0.5f) * 0.4f,
              c = (u(rng) - 0.5f) * 0.4f;
  const int split = cols > 0 ? static_cast<int>(u(rng) * cols) : 0;
  for (int r = 0; r < rows; ++r) {
    for (int x = 0; x < cols; ++x) {
      const float p = u(rng);
      if (p < density) {
        float d = x < split ? a + b * x + c * r : a * 0.5f + 0.25f * dmax * u(rng);
        if (u(rng) < 0.15f) d = std::round(d);  // exact ties in disparity
        m.at(r, x) = std::max(0.25f, std::min(dmax, d));
      } else if (p < density + 0.01) {
        const float junk[] = {NAN, -1.f, INFINITY, -INFINITY, 0.f};
        m.at(r, x) = junk[static_cast<int>(u(rng) * 5) % 5];
      }
    }
  }
  return m;
}

// A random image with few distinct colours, so that the colour gate both
// passes and fails often; some pixels black.
inline vhx::Image random_image(std::mt19937& rng, int rows, int cols, int channels) {
  vhx::Image img(rows, cols, channels);
  std::uniform_int_distribution<int> pick(0, 5);
  static const std::uint8_t palette[6][4] = {{0, 0, 0, 9},       {200, 40, 40, 255},
                                             {190, 60, 30, 0},   {30, 200, 60, 128},
                                             {120, 120, 120, 7}, {1, 0, 0, 200}};
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const std::uint8_t* p = palette[pick(rng)];
      for (int ch = 0; ch < channels; ++ch) img.px(r, c)[ch] = p[ch];
    }
  }
  return img;
}

// A hint map copied into a buffer with `pad` extra floats per row, the padding
// filled with poison, so tests see any read or write outside the rows.
struct PitchedMap {
  std::vector<float> buf;
  vhx::HintMapView view;
  PitchedMap(const vhx::HintMap& m, int pad, float poison = NAN) {
    const int pitch_floats = m.cols() + pad;
    buf.assign(static_cast<std::size_t>(std::max(1, m.rows())) * pitch_floats, poison);
    for (int r = 0; r < m.rows(); ++r) {
      for (int c = 0; c < m.cols(); ++c)
        buf[static_cast<std::size_t>(r) * pitch_floats + c] = m.at(r, c);
    }
    view = vhx::HintMapView{buf.data(), m.rows(), m.cols(),
                            static_cast<std::size_t>(pitch_floats) * sizeof(float)};
  }
  vhx::HintMap packed() const {
    vhx::HintMap m(view.rows, view.cols);
    for (int r = 0; r < view.rows; ++r) {
      for (int c = 0; c < view.cols; ++c) m.at(r, c) = view.row(r)[c];
    }
    return m;
  }
};

}  // namespace vhx_test
