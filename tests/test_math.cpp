// The shared arithmetic (core/detail/expansion_math.h) against its definitions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include "detail/expansion_math.h"

using namespace vhx::detail;

TEST(Math, IncrementalDigitalLineEqualsTheSpecFormula) {
  // The CUDA rasteriser walks lines incrementally; the CPU evaluates the
  // spec's floor((2*m*d + n) / (2*n)). They must agree for every line.
  for (int n = 1; n <= 300; ++n) {
    for (int d = -n; d <= n; ++d) {
      MinorAxisWalker w(d, n);
      for (int m = 1; m < n; ++m) {
        const int got = w.next();
        ASSERT_EQ(got, line_offset(d, n, m)) << "n=" << n << " d=" << d << " m=" << m;
      }
    }
  }
}

TEST(Math, ScaledDigitalLineEqualsTheSpecFormula) {
  // The CPU rasteriser's lines of up to ScaledLineOffset::kMaxSteps steps:
  // every line up to n = 300, and every line of the longest ones (their
  // products are the largest and their scale's rounding error too).
  std::vector<int> lengths;
  for (int n = 1; n <= 300; ++n) lengths.push_back(n);
  for (int n : {511, 512, 513, 767, 1000, 1021, 1023, ScaledLineOffset::kMaxSteps})
    lengths.push_back(n);
  for (int n : lengths) {
    const std::uint64_t scale = ScaledLineOffset::scale(n);
    for (int d = -n; d <= n; ++d) {
      ScaledLineOffset w(d, n, scale);
      for (int m = 1; m < n; ++m) {
        const int got = w.next();
        ASSERT_EQ(got, line_offset(d, n, m)) << "n=" << n << " d=" << d << " m=" << m;
      }
      // Backwards from the far end (the dense rasteriser's order).
      ScaledLineOffset back(d, n, scale);
      back.to_end();
      for (int m = n - 1; m >= 1; --m) {
        const int got = back.prev();
        ASSERT_EQ(got, line_offset(d, n, m)) << "back: n=" << n << " d=" << d << " m=" << m;
      }
    }
  }
}

TEST(Math, SmallQuotientEqualsIntegerDivision) {
  // The Lin 3D tile kernel divides pixel offsets inside a tile of at most 32
  // pixels by the tile sizes with a multiplication.
  for (int s = 1; s <= 32; ++s) {
    for (int u = 0; u < 64; ++u)
      ASSERT_EQ(small_quotient(u, small_recip(s)), u / s) << u << "/" << s;
  }
}

TEST(Math, ThirtyTwoBitLineOffsetEqualsTheSpecFormula) {
  for (int n = 1; n <= 300; ++n) {
    for (int d = -n; d <= n; ++d) {
      for (int m = 1; m < n; ++m) ASSERT_EQ(line_offset_fast(d, n, m), line_offset(d, n, m));
    }
  }
  std::srand(11);
  for (int k = 0; k < 200000; ++k) {  // long lines, up to and beyond the 32-bit limit
    const int n = 1 + std::rand() % 65535;
    const int d = std::rand() % (2 * n + 1) - n;
    const int m = std::rand() % n;
    ASSERT_EQ(line_offset_fast(d, n, m), line_offset(d, n, m)) << n << " " << d << " " << m;
  }
}

// The CUDA rasteriser steps the major axis (|d| = n) by m without the
// division (kernels/graph_expand.cu, line_pixel): the formula must give
// exactly m and -m there, for every step of every line length.
TEST(Math, MajorAxisOffsetIsTheStep) {
  for (int n = 1; n <= 4096; ++n) {
    for (int m = 0; m < n; ++m) {
      ASSERT_EQ(line_offset(n, n, m), m) << "n=" << n << " m=" << m;
      ASSERT_EQ(line_offset(-n, n, m), -m) << "n=" << n << " m=" << m;
    }
  }
  for (int n : {32767, 32768, 65535, 65536, 1 << 20}) {
    for (int m : {1, 2, n / 2, n - 2, n - 1}) {
      ASSERT_EQ(line_offset(n, n, m), m) << "n=" << n << " m=" << m;
      ASSERT_EQ(line_offset(-n, n, m), -m) << "n=" << n << " m=" << m;
      ASSERT_EQ(line_offset_fast(n, n, m), m) << "n=" << n << " m=" << m;
    }
  }
}

TEST(Math, DigitalLineStaysOnItsSegment) {
  for (int n = 2; n <= 60; ++n) {
    for (int d = -n; d <= n; ++d) {
      for (int m = 1; m < n; ++m) {
        const int o = line_offset(d, n, m);
        const double exact = static_cast<double>(m) * d / n;
        ASSERT_LE(std::fabs(o - exact), 0.5 + 1e-12);
        ASSERT_LE(std::abs(o), std::abs(d));
      }
      EXPECT_EQ(line_offset(n, n, 3 % n), 3 % n);  // the major axis moves by one per step
    }
  }
}

TEST(Math, FloorDivision) {
  EXPECT_EQ(floor_div(7, 2), 3);
  EXPECT_EQ(floor_div(-7, 2), -4);
  EXPECT_EQ(floor_div(-8, 2), -4);
  EXPECT_EQ(floor_div(0, 5), 0);
  EXPECT_EQ(floor_div(-1, 10), -1);
}

TEST(Math, IsHint) {
  EXPECT_TRUE(is_hint(1e-38f));
  EXPECT_TRUE(is_hint(3.4e38f));
  EXPECT_FALSE(is_hint(0.f));
  EXPECT_FALSE(is_hint(-0.f));
  EXPECT_FALSE(is_hint(-1.f));
  EXPECT_FALSE(is_hint(NAN));
  EXPECT_FALSE(is_hint(INFINITY));
  EXPECT_FALSE(is_hint(-INFINITY));
}

TEST(Math, MaxOffsetWithin) {
  EXPECT_EQ(max_offset_within(64.f), 8);
  EXPECT_EQ(max_offset_within(63.99f), 7);
  EXPECT_EQ(max_offset_within(2.25f), 1);
  EXPECT_EQ(max_offset_within(0.5f), 0);
  // R*R rounds down in float32, but so does float(q) for q = R*R: the test
  // accepts q = 65535^2, so the window must reach offset 65535 (issue 8).
  EXPECT_EQ(max_offset_within(65535.f * 65535.f), 65535);
  EXPECT_EQ(max_offset_within(4097.f * 4097.f), 4097);
  for (int k = 1; k < 3000; ++k) {
    const float r2 = static_cast<float>(k) * static_cast<float>(k);
    EXPECT_EQ(max_offset_within(r2), k);
    EXPECT_EQ(max_offset_within(std::nextafter(r2, 0.f)), k - 1);
  }
}

// max_q_within(r2) is the largest integer q whose float32 rounding is <= r2,
// at every radius vhx accepts, also above 2^24 where float(q) != q.
TEST(Math, MaxQWithinIsTheLastIntegerTheFloatTestAccepts) {
  std::mt19937 rng(8);
  std::vector<float> radii = {1.f, 1.5f, 8.f, 4096.f, 4097.f, 4097.5f, 8191.f, 20000.f, 65535.f};
  for (int k = 0; k < 20000; ++k)
    radii.push_back(std::uniform_real_distribution<float>(0.1f, 65535.f)(rng));
  for (float R : radii) {
    const float r2 = R * R;
    const std::uint64_t q = max_q_within(r2);
    EXPECT_LE(static_cast<float>(q), r2) << R;
    EXPECT_GT(static_cast<float>(q + 1), r2) << R;
    EXPECT_LT(q, std::uint64_t{1} << 32) << R;
    const std::uint64_t k = isqrt_u64(q);
    EXPECT_LE(k * k, q);
    EXPECT_GT((k + 1) * (k + 1), q);
  }
  for (std::uint64_t v : {0ull, 1ull, 2ull, 3ull, 4ull, 16777215ull, 16777216ull, 16777217ull,
                          4294836225ull, 4294967295ull, 4294967296ull, 1099511627775ull}) {
    const std::uint64_t k = isqrt_u64(v);
    EXPECT_LE(k * k, v) << v;
    EXPECT_GT((k + 1) * (k + 1), v) << v;
  }
  for (int k = 0; k < 100000; ++k) {
    const std::uint64_t v = (static_cast<std::uint64_t>(rng()) << 8) ^ rng();
    const std::uint64_t r = isqrt_u64(v);
    ASSERT_LE(r * r, v);
    ASSERT_GT((r + 1) * (r + 1), v);
  }
}

TEST(Math, ColourGateMatchesTheCosineWhereItIsClearCut) {
  std::srand(3);
  for (int k = 0; k < 20000; ++k) {
    const std::uint32_t a = static_cast<std::uint32_t>(std::rand()) & 0xffffffu;
    const std::uint32_t b = static_cast<std::uint32_t>(std::rand()) & 0xffffffu;
    const float tau = static_cast<float>(std::rand() % 1000) / 1000.f;
    double dot = 0, na = 0, nb = 0;
    for (int ch = 0; ch < 3; ++ch) {
      const double x = (a >> (8 * ch)) & 0xff, y = (b >> (8 * ch)) & 0xff;
      dot += x * y;
      na += x * x;
      nb += y * y;
    }
    if (na == 0 || nb == 0) continue;
    const double cosv = dot / std::sqrt(na * nb);
    if (std::fabs(cosv - tau) < 1e-9) continue;
    ASSERT_EQ(colour_gate(a, b, 3, static_cast<double>(tau) * tau), dot > 0 && cosv >= tau);
  }
}

TEST(Math, EdgeKeyOrdersLikeTheTotalKey) {
  EdgeTest a{true, 16, 16.5f}, b{true, 16, 17.f};
  EXPECT_LT(edge_key(a, 9, false), edge_key(b, 1, false));  // s first
  EXPECT_LT(edge_key(a, 1, false), edge_key(a, 2, false));  // then (i, j) position
  EdgeTest c{true, 25, 25.f};
  EXPECT_LT(edge_key(b, 5, true), edge_key(c, 0, true));    // 2D: q first
  EXPECT_LT(edge_key(b, 5, false), edge_key(c, 0, false));  // 3D: s = 17 < 25
  EXPECT_GT(edge_key(a, 9, true), edge_key(b, 1, true));    // 2D: equal q, position decides
}
