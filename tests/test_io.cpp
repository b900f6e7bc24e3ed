// File formats: round trips of every format, bad files, real images, and
// outputs that are written whole or not at all.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "io/image_codec.h"
#include "test_util.h"
#include "vhx/io.h"
#include "vhx/viz.h"

namespace fs = std::filesystem;
using vhx::Code;
using vhx::HintFormat;
using vhx::HintMap;

namespace {

using vhx_test::data_dir;
#define REQUIRE_DATA() VHX_REQUIRE_DATA()

#define REQUIRE_OPENCV()                                                              \
  do {                                                                                \
    if (!vhx::io_has_opencv()) GTEST_SKIP() << "this build has no OpenCV (PNG/JPEG)"; \
  } while (0)

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("vhx-io-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::vector<std::string> listing() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  fs::path path_;
  static inline int counter_ = 0;
};

HintMap sample_map(int rows, int cols, unsigned seed, bool all_finite = false) {
  std::mt19937 rng(seed);
  HintMap m = vhx_test::random_hints(rng, rows, cols, 0.3, 200.f);
  if (all_finite) {
    for (float& v : m.values()) v = (v > 0.f && std::isfinite(v)) ? v : 0.f;
  }
  m.at(0, 0) = 123.456789f;  // many significant digits
  return m;
}

std::string encode(const HintMap& m, HintFormat f) {
  std::string bytes;
  const vhx::Status s = vhx::encode_hints(m.view(), f, &bytes);
  EXPECT_TRUE(s.ok()) << s.to_string();
  return bytes;
}

vhx::Status decode(const std::string& bytes, HintFormat f, HintMap* out,
                   const vhx::HintReadOptions& o = {}) {
  return vhx::decode_hints(bytes, f, "test.file", out, o);
}

// ---- PFM ---------------------------------------------------------------------------

TEST(Pfm, RoundTripKeepsEveryBitIncludingNonHints) {
  HintMap m = sample_map(17, 23, 1);
  HintMap back;
  ASSERT_TRUE(decode(encode(m, HintFormat::kPfm), HintFormat::kPfm, &back).ok());
  EXPECT_TRUE(vhx_test::SameBits(back.view(), m.view()));
}

TEST(Pfm, BigEndianAndRowsBottomUp) {
  // A 2x3 big-endian PFM written by hand: the first stored row is the bottom one.
  std::string s = "Pf\n3 2\n1.0\n";
  const float file_rows[2][3] = {{4, 5, 6}, {1, 2, 3}};
  for (auto& row : file_rows) {
    for (float v : row) {
      unsigned char b[4];
      std::memcpy(b, &v, 4);
      for (int k = 3; k >= 0; --k) s.push_back(static_cast<char>(b[k]));  // host is little-endian
    }
  }
  HintMap m;
  ASSERT_TRUE(decode(s, HintFormat::kPfm, &m).ok());
  ASSERT_EQ(m.rows(), 2);
  ASSERT_EQ(m.cols(), 3);
  EXPECT_EQ(m.at(0, 0), 1.f);
  EXPECT_EQ(m.at(0, 2), 3.f);
  EXPECT_EQ(m.at(1, 0), 4.f);
}

TEST(Pfm, HeaderWithExtraSpacesAsSceneFlowWritesIt) {
  std::string s = "Pf \n2 1 \n-1.0\n";
  const float v[2] = {7.5f, 8.25f};
  s.append(reinterpret_cast<const char*>(v), 8);
  HintMap m;
  ASSERT_TRUE(decode(s, HintFormat::kPfm, &m).ok());
  EXPECT_EQ(m.at(0, 1), 8.25f);
}

TEST(Pfm, BadFilesGiveClearErrors) {
  HintMap m;
  std::string good = encode(sample_map(4, 5, 2), HintFormat::kPfm);
  vhx::Status s = decode(good.substr(0, good.size() - 3), HintFormat::kPfm, &m);
  EXPECT_EQ(s.code(), Code::kFormatError);
  EXPECT_NE(s.message().find("truncated"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("test.file"), std::string::npos) << s.message();
  s = decode("P6\n4 5\n255\n", HintFormat::kPfm, &m);
  EXPECT_NE(s.message().find("not a PFM"), std::string::npos) << s.message();
  s = decode("PF\n1 1\n-1\n0000000000000", HintFormat::kPfm, &m);
  EXPECT_NE(s.message().find("3-channel"), std::string::npos) << s.message();
  s = decode("Pf\nx 1\n-1\n0000", HintFormat::kPfm, &m);
  EXPECT_NE(s.message().find("bad PFM header"), std::string::npos) << s.message();
  s = decode("Pf\n1 1\n0\n0000", HintFormat::kPfm, &m);
  EXPECT_NE(s.message().find("scale"), std::string::npos) << s.message();
  s = decode("", HintFormat::kPfm, &m);
  EXPECT_EQ(s.code(), Code::kFormatError);
  s = decode("Pf\n3", HintFormat::kPfm, &m);
  EXPECT_EQ(s.code(), Code::kFormatError);
}

// ---- NPY ---------------------------------------------------------------------------

std::string npy_with(const std::string& dict, const std::string& payload, int version = 1) {
  std::string header = dict;
  const std::size_t pre = version == 1 ? 10 : 12;
  header.append((64 - (pre + header.size() + 1) % 64) % 64, ' ');
  header.push_back('\n');
  std::string s("\x93NUMPY", 6);
  s.push_back(static_cast<char>(version));
  s.push_back(0);
  const std::size_t n = header.size();
  s.push_back(static_cast<char>(n & 0xff));
  s.push_back(static_cast<char>((n >> 8) & 0xff));
  if (version != 1) {
    s.push_back(0);
    s.push_back(0);
  }
  return s + header + payload;
}

TEST(Npy, RoundTrip) {
  HintMap m = sample_map(9, 31, 3);
  HintMap back;
  const std::string bytes = encode(m, HintFormat::kNpy);
  EXPECT_EQ((bytes.find('\n') + 1) % 64, 0u);  // header padded as NumPy does
  ASSERT_TRUE(decode(bytes, HintFormat::kNpy, &back).ok());
  EXPECT_TRUE(vhx_test::SameBits(back.view(), m.view()));
}

TEST(Npy, BigEndianVersion2AndTrailingUnitAxis) {
  std::string payload;
  for (float v : {1.5f, 2.5f, 3.5f, 4.5f}) {
    unsigned char b[4];
    std::memcpy(b, &v, 4);
    for (int k = 3; k >= 0; --k) payload.push_back(static_cast<char>(b[k]));
  }
  HintMap m;
  ASSERT_TRUE(
      decode(npy_with("{'descr': '>f4', 'fortran_order': False, 'shape': (2, 2, 1), }", payload, 2),
             HintFormat::kNpy, &m)
          .ok());
  EXPECT_EQ(m.at(1, 0), 3.5f);
}

TEST(Npy, WrongDtypeOrderShapeOrSize) {
  HintMap m;
  const std::string eight(32, '\0');
  vhx::Status s =
      decode(npy_with("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }", eight),
             HintFormat::kNpy, &m);
  EXPECT_EQ(s.code(), Code::kFormatError);
  EXPECT_NE(s.message().find("wrong dtype '<f8'; expected float32"), std::string::npos)
      << s.message();
  s = decode(npy_with("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", eight),
             HintFormat::kNpy, &m);
  EXPECT_NE(s.message().find("Fortran"), std::string::npos) << s.message();
  s = decode(npy_with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2, 3), }", eight),
             HintFormat::kNpy, &m);
  EXPECT_NE(s.message().find("not a 2-D map"), std::string::npos) << s.message();
  s = decode(npy_with("{'descr': '<f4', 'fortran_order': False, 'shape': (3, 3), }", eight),
             HintFormat::kNpy, &m);
  EXPECT_NE(s.message().find("truncated"), std::string::npos) << s.message();
  s = decode("not numpy at all", HintFormat::kNpy, &m);
  EXPECT_NE(s.message().find("bad magic"), std::string::npos) << s.message();
}

TEST(Npy, ReadsTheTartanAirGroundTruth) {
  REQUIRE_DATA();
  HintMap m;
  const std::string path = data_dir() + "/tartanair/OldTown_EasyP000_001116/001116_left_disp.npy";
  ASSERT_TRUE(vhx::read_hints(path, &m).ok());
  EXPECT_EQ(m.rows(), 480);
  EXPECT_EQ(m.cols(), 640);
  std::size_t valid = 0;
  for (float v : m.values()) valid += v > 0.f && std::isfinite(v);
  EXPECT_GT(valid, 480u * 640u * 9 / 10);
}

// ---- CSV ---------------------------------------------------------------------------

TEST(Csv, RoundTripOfTheHints) {
  HintMap m = sample_map(12, 19, 4, true);
  HintMap back;
  ASSERT_TRUE(decode(encode(m, HintFormat::kCsv), HintFormat::kCsv, &back).ok());
  EXPECT_TRUE(vhx_test::SameBits(back.view(), m.view()));
}

TEST(Csv, SizeFromTheCallerAndErrorsWithLineNumbers) {
  HintMap m;
  vhx::HintReadOptions o;
  o.rows = 4;
  o.cols = 5;
  ASSERT_TRUE(decode("row,col,disparity\n1,2,3.5\n3,4,1e1\n", HintFormat::kCsv, &m, o).ok());
  EXPECT_EQ(m.at(1, 2), 3.5f);
  EXPECT_EQ(m.at(3, 4), 10.f);

  vhx::Status s = decode("1,2,3\n", HintFormat::kCsv, &m);
  EXPECT_NE(s.message().find("does not give the map's size"), std::string::npos) << s.message();
  s = decode("1,2,3\n1,2\n", HintFormat::kCsv, &m, o);
  EXPECT_NE(s.message().find("line 2: expected 'row,col,disparity'"), std::string::npos)
      << s.message();
  s = decode("1,2,3\n9,2,4\n", HintFormat::kCsv, &m, o);
  EXPECT_NE(s.message().find("line 2: pixel (row 9, col 2) is outside the 5x4 map"),
            std::string::npos)
      << s.message();
  s = decode("1,2,3\n\n1,2,4\n", HintFormat::kCsv, &m, o);
  EXPECT_NE(s.message().find("line 3: pixel (row 1, col 2) was already given on line 1"),
            std::string::npos)
      << s.message();
  s = decode("1,2,nan\n", HintFormat::kCsv, &m, o);
  EXPECT_NE(s.message().find("line 1: disparity nan is not a hint"), std::string::npos)
      << s.message();
  s = decode("1,2,-4\n", HintFormat::kCsv, &m, o);
  EXPECT_NE(s.message().find("is not a hint"), std::string::npos) << s.message();
  s = decode("-1,2,4\n", HintFormat::kCsv, &m, o);
  EXPECT_NE(s.message().find("line 1"), std::string::npos) << s.message();
}

// The decoder reads plain tokens on a fast path (digits; a decimal number
// std::from_chars reads whole) and the rest with strtoll / strtof: every
// value must be strtof's, bit for bit, and every token they accept or
// refuse must still be accepted or refused.
TEST(Csv, CsvFastParsingEqualsStrtof) {
  std::mt19937_64 rng(26);
  const int rows = 64, cols = 64;
  std::vector<std::string> tokens;
  char buf[64];
  for (int k = 0; k < rows * cols; ++k) {
    const double x = std::ldexp(static_cast<double>(rng() >> 11), -static_cast<int>(rng() % 70));
    switch (k % 8) {
      case 0:
        std::snprintf(buf, sizeof buf, "%.*f", static_cast<int>(rng() % 12), x);
        break;
      case 1:
        std::snprintf(buf, sizeof buf, "%.9g", x);
        break;
      case 2:
        std::snprintf(buf, sizeof buf, "%.17g", x);
        break;
      case 3:  // more digits than a float holds, halfway cases included
        std::snprintf(buf, sizeof buf, "%llu.%llu", static_cast<unsigned long long>(rng() % 1000),
                      static_cast<unsigned long long>(rng()));
        break;
      case 4:
        std::snprintf(buf, sizeof buf, "%.6E", x);
        break;
      case 5:  // forms only strtof reads: a sign, a hexadecimal float
        std::snprintf(buf, sizeof buf, rng() % 2 ? "+%.7g" : "%a", x);
        break;
      case 6:  // a leading point, a trailing point, leading zeros
        std::snprintf(buf, sizeof buf,
                      rng() % 3 == 0 ? ".%llu"
                      : rng() % 2    ? "%llu."
                                     : "000%llu",
                      static_cast<unsigned long long>(1 + rng() % 100000));
        break;
      default:
        std::snprintf(buf, sizeof buf, "%u", static_cast<unsigned>(1 + rng() % 1000));
        break;
    }
    tokens.push_back(buf);
  }
  std::string csv = "# vhx hints rows=64 cols=64\nrow,col,disparity\n";
  std::vector<float> want(rows * cols, 0.f);
  for (int k = 0; k < rows * cols; ++k) {
    const float v = std::strtof(tokens[k].c_str(), nullptr);
    if (!(v > 0.f) || !std::isfinite(v)) continue;  // not a hint: left out
    want[k] = v;
    const int r = k / cols, c = k % cols;
    // The pixel numbers in three spellings strtoll reads alike.
    const char* form = k % 3 == 0 ? "%d,%d," : k % 3 == 1 ? "+%d, %d ," : "00%d,\t%d,";
    std::snprintf(buf, sizeof buf, form, r, c);
    csv += buf + tokens[k] + "\n";
  }
  HintMap m;
  const vhx::Status s = decode(csv, HintFormat::kCsv, &m);
  ASSERT_TRUE(s.ok()) << s.message();
  for (int k = 0; k < rows * cols; ++k) {
    const float got = m.at(k / cols, k % cols);
    ASSERT_EQ(std::memcmp(&got, &want[k], 4), 0) << "token '" << tokens[k] << "'";
  }
  // Refused, as strtof and strtoll refuse them.
  vhx::HintReadOptions o;
  o.rows = 4;
  o.cols = 5;
  for (const char* bad : {"1,2,3.5x\n", "1,2,\n", "1,2,1e400\n", "1,2,1e-60\n", "1,2,.\n",
                          "1,2,1e\n", "1x,2,3\n", "1,2.0,3\n", "1,,3\n", "99999999999,2,3\n"}) {
    EXPECT_FALSE(decode(bad, HintFormat::kCsv, &m, o).ok()) << bad;
  }
  ASSERT_TRUE(decode("1,2,5.\n3,4,.25\n0,0,1e-2\n", HintFormat::kCsv, &m, o).ok());
  EXPECT_EQ(m.at(1, 2), 5.f);
  EXPECT_EQ(m.at(3, 4), 0.25f);
  EXPECT_EQ(m.at(0, 0), 0.01f);
}

// ---- KITTI 16-bit PNG -------------------------------------------------------------

TEST(Png16, RoundTripQuantisesToOne256th) {
  REQUIRE_OPENCV();
  HintMap m(6, 7);
  m.at(0, 0) = 1.f;
  m.at(1, 2) = 17.3f;
  m.at(5, 6) = 255.99f;
  m.at(3, 3) = 0.001f;  // rounds to 0: kept as the smallest hint, 1/256
  m.at(4, 4) = NAN;
  HintMap back;
  ASSERT_TRUE(decode(encode(m, HintFormat::kPng16), HintFormat::kPng16, &back).ok());
  EXPECT_EQ(back.at(0, 0), 1.f);
  EXPECT_EQ(back.at(1, 2), std::round(17.3f * 256.f) / 256.f);
  EXPECT_EQ(back.at(5, 6), std::round(255.99f * 256.f) / 256.f);
  EXPECT_EQ(back.at(3, 3), 1.f / 256.f);
  EXPECT_EQ(back.at(4, 4), 0.f);
  EXPECT_EQ(back.at(2, 2), 0.f);
}

TEST(Png16, DisparityTooLargeIsRefused) {
  REQUIRE_OPENCV();
  HintMap m(2, 2);
  m.at(1, 0) = 300.f;
  std::string bytes;
  const vhx::Status s = vhx::encode_hints(m.view(), HintFormat::kPng16, &bytes);
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_NE(s.message().find("pixel (row 1, col 0)"), std::string::npos) << s.message();
}

TEST(Png16, EightBitPngNeedsAScale) {
  REQUIRE_OPENCV();
  vhx::Image img(3, 3, 1, 40);
  std::string bytes;
  ASSERT_TRUE(vhx::encode_image(img, ".png", &bytes).ok());
  HintMap m;
  const vhx::Status s = decode(bytes, HintFormat::kPng16, &m);
  EXPECT_EQ(s.code(), Code::kFormatError);
  EXPECT_NE(s.message().find("png:S"), std::string::npos) << s.message();
}

TEST(Png16, ReadsKittiGroundTruth) {
  REQUIRE_DATA();
  REQUIRE_OPENCV();
  HintMap m;
  ASSERT_TRUE(
      vhx::read_hints(data_dir() + "/kitti2015/000046_10/disp_occ_0/000046_10.png", &m).ok());
  EXPECT_EQ(m.cols(), 1242);
  EXPECT_EQ(m.rows(), 375);
  std::size_t valid = 0;
  float hi = 0;
  for (float v : m.values()) {
    valid += v > 0.f;
    hi = std::max(hi, v);
  }
  EXPECT_GT(valid, 30000u);  // LiDAR ground truth, ~12% of the pixels
  EXPECT_LT(hi, 256.f);
}

// ---- encodings and ground truth -------------------------------------------------------

TEST(Encoding, Parse) {
  vhx::DisparityEncoding e;
  ASSERT_TRUE(vhx::parse_encoding("png:16", &e).ok());
  EXPECT_EQ(e.kind, vhx::DisparityEncoding::kPngScaled);
  EXPECT_EQ(e.scale, 16.f);
  ASSERT_TRUE(vhx::parse_encoding("PFM", &e).ok());
  EXPECT_EQ(e.kind, vhx::DisparityEncoding::kPfm);
  EXPECT_EQ(vhx::parse_encoding("png:0", &e).code(), Code::kInvalidArgument);
  EXPECT_EQ(vhx::parse_encoding("png:x", &e).code(), Code::kInvalidArgument);
  EXPECT_EQ(vhx::parse_encoding("tiff", &e).code(), Code::kInvalidArgument);
}

TEST(Encoding, EveryGroundTruthOfTheDataSetLoads) {
  REQUIRE_DATA();
  REQUIRE_OPENCV();
  std::ifstream tsv(data_dir() + "/scenes.tsv");
  std::string line;
  int n = 0;
  while (std::getline(tsv, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, '\t')) f.push_back(item);
    ASSERT_GE(f.size(), 5u) << line;
    vhx::DisparityEncoding e;
    ASSERT_TRUE(vhx::parse_encoding(f[4], &e).ok()) << f[4];
    HintMap gt;
    const vhx::Status s = vhx::read_disparity(data_dir() + "/" + f[3], e, &gt);
    ASSERT_TRUE(s.ok()) << s.to_string();
    vhx::Image left;
    ASSERT_TRUE(vhx::read_image(data_dir() + "/" + f[1], &left).ok()) << f[1];
    EXPECT_EQ(left.rows(), gt.rows()) << f[0];
    EXPECT_EQ(left.cols(), gt.cols()) << f[0];
    std::size_t valid = 0;
    for (float v : gt.values()) valid += v > 0.f && std::isfinite(v);
    EXPECT_GT(valid, gt.values().size() / 20) << f[0];
    ++n;
  }
  EXPECT_EQ(n, 12);
}

// ---- images ----------------------------------------------------------------------------

TEST(Images, PnmRoundTripWithoutOpenCv) {
  vhx::Image colour(5, 4, 3);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 4; ++c) {
      for (int ch = 0; ch < 3; ++ch)
        colour.px(r, c)[ch] = static_cast<std::uint8_t>(r * 40 + c * 9 + ch);
    }
  }
  std::string bytes;
  ASSERT_TRUE(vhx::encode_image(colour, ".ppm", &bytes).ok());
  EXPECT_EQ(bytes.substr(0, 2), "P6");
  vhx::detail::RawImage back;
  ASSERT_TRUE(vhx::detail::decode_pnm(bytes, "x.ppm", &back).ok());
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 4; ++c) {
      for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(back.at(r, c, ch), colour.px(r, c)[ch]);
    }
  }
  // P6 stores RGB: the file's first byte is the image's red, its channel 2 (BGR).
  EXPECT_EQ(static_cast<unsigned char>(bytes[bytes.size() - 60]), colour.px(0, 0)[2]);
}

TEST(Images, PpmOfAnyPixelCountReadsAsBgr) {
  // The decoder swaps red and blue 16 pixels at a time, then 4 (SSSE3), then
  // 4 in 32-bit words, then pixel by pixel: counts from 1 to 40 cover every
  // tail of each; each byte is distinct.
  for (int cols = 1; cols <= 40; ++cols) {
    std::string file = "P6\n" + std::to_string(cols) + " 1\n255\n";
    for (int k = 0; k < 3 * cols; ++k) file.push_back(static_cast<char>(7 + 11 * k + k / 23));
    vhx::detail::RawImage raw;
    ASSERT_TRUE(vhx::detail::decode_pnm(file, "x.ppm", &raw).ok());
    const std::size_t head = file.size() - 3 * static_cast<std::size_t>(cols);
    for (int c = 0; c < cols; ++c) {
      for (int ch = 0; ch < 3; ++ch) {
        ASSERT_EQ(raw.at(0, c, ch), static_cast<unsigned char>(file[head + 3 * c + 2 - ch]))
            << cols << " columns, pixel " << c << ", channel " << ch;
      }
    }
    // read_image hands the decoded buffer over as the image.
    const std::string path = ::testing::TempDir() + "/vhx_any_count.ppm";
    ASSERT_TRUE(vhx::write_file_atomic(path, file).ok());
    vhx::Image img;
    ASSERT_TRUE(vhx::read_image(path, &img).ok());
    ASSERT_EQ(img.rows(), 1);
    ASSERT_EQ(img.cols(), cols);
    ASSERT_EQ(img.channels(), 3);
    for (int c = 0; c < cols; ++c) {
      for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(img.px(0, c)[ch], raw.at(0, c, ch));
    }
  }
}

TEST(Images, AdoptTakesOnlyABufferOfTheRightSize) {
  vhx::Image img(2, 2, 1, 9);
  std::vector<std::uint8_t> short_buffer(5, 1);
  EXPECT_FALSE(img.adopt(2, 3, 1, std::move(short_buffer)));
  EXPECT_EQ(short_buffer.size(), 5u);  // left as it was
  EXPECT_EQ(img.cols(), 2);
  EXPECT_EQ(img.px(1, 1)[0], 9);
  std::vector<std::uint8_t> pixels = {1, 2, 3, 4, 5, 6};
  const std::uint8_t* where = pixels.data();
  ASSERT_TRUE(img.adopt(1, 2, 3, std::move(pixels)));
  EXPECT_EQ(img.data(), where);  // no copy
  EXPECT_EQ(img.rows(), 1);
  EXPECT_EQ(img.cols(), 2);
  EXPECT_EQ(img.channels(), 3);
  EXPECT_EQ(img.px(0, 1)[2], 6);
}

TEST(Images, TruncatedAndBogusFiles) {
  vhx::detail::RawImage img;
  vhx::Status s = vhx::detail::decode_pnm("P5\n4 4\n255\nabc", "t.pgm", &img);
  EXPECT_NE(s.message().find("truncated"), std::string::npos) << s.message();
  s = vhx::detail::decode_pnm("P5\n4\n", "t.pgm", &img);
  EXPECT_EQ(s.code(), Code::kFormatError);
  if (vhx::io_has_opencv()) {
    s = vhx::detail::decode_raw_image("definitely not a png", "t.png", &img);
    EXPECT_EQ(s.code(), Code::kFormatError);
    EXPECT_NE(s.message().find("t.png"), std::string::npos);
  }
}

// read_image reads an 8-bit PGM/PPM straight into the image's buffer when
// its header is in the file's first 4 KB; every other file goes through
// read_file and decode_raw_image. Both ways give the same image and the
// same errors: headers with comments, one of over 4 KB (comments), one
// whose token ends where the first read does, grey and colour, 16-bit
// (refused), truncated samples, trailing bytes.
TEST(Images, ReadImageReadsPnmLikeItsDecoder) {
  TempDir dir;
  auto pixels = [](int n) {
    std::string b;
    for (int k = 0; k < n; ++k) b.push_back(static_cast<char>(k * 37 + 5));
    return b;
  };
  std::vector<std::string> files = {
      "P6\n37 3\n255\n" + pixels(333),
      "P6 # a comment\n# another\n37 3 # size\n255\n" + pixels(333) + "trailing",
      "P6\n# " + std::string(5000, 'c') + "\n37 3\n255\n" + pixels(333),
      "P5\n41 2\n255\n" + pixels(82),
      "P6\n" + std::string(4096 - 3 - 6, '\n') + "37 3\n255\n" +
          pixels(333),                  // the first read cuts "255"
      "P6\n37 3\n255\n" + pixels(332),  // one byte short
      "P5\n4 4\n65535\n" + pixels(32),  // 16-bit
      "P6\n37 3\n",                     // no maxval
  };
  for (std::size_t k = 0; k < files.size(); ++k) {
    const std::string path = dir.file("f" + std::to_string(k) + ".ppm");
    ASSERT_TRUE(vhx::write_file_atomic(path, files[k]).ok());
    vhx::Image img;
    const vhx::Status got = vhx::read_image(path, &img);
    vhx::detail::RawImage raw;
    const vhx::Status want = vhx::detail::decode_raw_image(files[k], path, &raw);
    if (!want.ok() || raw.depth != 1) {
      EXPECT_FALSE(got.ok()) << k;
      if (!want.ok()) EXPECT_EQ(got.message(), want.message()) << k;
      continue;
    }
    ASSERT_TRUE(got.ok()) << k << ": " << got.message();
    ASSERT_EQ(img.rows(), raw.rows) << k;
    ASSERT_EQ(img.cols(), raw.cols) << k;
    ASSERT_EQ(img.channels(), raw.channels) << k;
    for (int r = 0; r < raw.rows; ++r)
      for (int c = 0; c < raw.cols; ++c)
        for (int ch = 0; ch < raw.channels; ++ch)
          ASSERT_EQ(img.px(r, c)[ch], raw.at(r, c, ch)) << k << " at " << r << "," << c;
  }
}

TEST(Images, EveryKindInTheDataSetLoads) {
  REQUIRE_DATA();
  REQUIRE_OPENCV();
  struct Want {
    const char* path;
    int channels;
  };
  const Want wants[] = {
      {"middlebury2001/venus/im2.ppm", 3},                                             // PPM
      {"middlebury2001/tsukuba/truedisp.row3.col3.pgm", 1},                            // PGM
      {"sceneflow/flyingthings3d_A-0032-0006/RGB_cleanpass/left/A-0032-0006.png", 4},  // BGRA
      {"middlebury2003/teddy/im2.png", 3},                                             // BGR
      {"middlebury_eval3/Motorcycle_Q/mask0nocc.png", 1},                              // grey
      {"middlebury2001/tsukuba/nonocc.png", 3},  // 1-bit palette PNG, expanded by OpenCV
  };
  for (const Want& w : wants) {
    vhx::Image img;
    const vhx::Status s = vhx::read_image(data_dir() + "/" + w.path, &img);
    ASSERT_TRUE(s.ok()) << s.to_string();
    EXPECT_EQ(img.channels(), w.channels) << w.path;
    EXPECT_GT(img.rows(), 100);
  }
  // JPEG: encode a real image and read it back.
  vhx::Image teddy;
  ASSERT_TRUE(vhx::read_image(data_dir() + "/middlebury2003/teddy/im2.png", &teddy).ok());
  std::string jpg;
  ASSERT_TRUE(vhx::encode_image(teddy, ".jpg", &jpg).ok());
  TempDir dir;
  ASSERT_TRUE(vhx::write_file_atomic(dir.file("teddy.jpg"), jpg).ok());
  vhx::Image back;
  ASSERT_TRUE(vhx::read_image(dir.file("teddy.jpg"), &back).ok());
  EXPECT_EQ(back.cols(), 450);
  EXPECT_EQ(back.channels(), 3);
}

// ---- files and outputs -----------------------------------------------------------------

TEST(Files, WriteAndReadEveryFormatByExtension) {
  TempDir dir;
  HintMap m = sample_map(8, 9, 5, true);
  for (const char* ext : {".pfm", ".npy", ".csv", ".png"}) {
    if (std::string(ext) == ".png" && !vhx::io_has_opencv()) continue;
    for (float& v : m.values()) v = std::round(v * 256.f) / 256.f;  // exact in every format
    const std::string path = dir.file(std::string("h") + ext);
    ASSERT_TRUE(vhx::write_hints(path, m.view()).ok()) << ext;
    HintMap back;
    vhx::HintReadOptions o;
    const vhx::Status s = vhx::read_hints(path, &back, o);
    ASSERT_TRUE(s.ok()) << s.to_string();
    EXPECT_TRUE(vhx_test::SameBits(back.view(), m.view())) << ext;
  }
  HintMap back;
  EXPECT_EQ(vhx::read_hints(dir.file("h.tiff"), &back).code(), Code::kInvalidArgument);
  const vhx::Status s = vhx::read_hints(dir.file("missing.pfm"), &back);
  EXPECT_EQ(s.code(), Code::kIoError);
  EXPECT_NE(s.message().find("missing.pfm"), std::string::npos);
}

// Without the flush to disk a write is still atomic and whole; read_file reads
// files of every size, an empty one and a directory's error included.
TEST(Files, UnsyncedWritesAndWholeReads) {
  TempDir dir;
  HintMap m = sample_map(31, 47, 9, true);
  vhx::WriteOptions w;
  w.sync = false;
  ASSERT_TRUE(vhx::write_hints(dir.file("u.pfm"), m.view(), vhx::HintFormat::kAuto, w).ok());
  HintMap back;
  ASSERT_TRUE(vhx::read_hints(dir.file("u.pfm"), &back).ok());
  EXPECT_TRUE(vhx_test::SameBits(back.view(), m.view()));
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{65535}, std::size_t{65537},
                        std::size_t{300000}}) {
    std::string bytes(n, '\0');
    for (std::size_t i = 0; i < n; ++i) bytes[i] = static_cast<char>(i * 7 + 3);
    ASSERT_TRUE(vhx::write_file_atomic(dir.file("b.bin"), bytes, w).ok());
    std::string got = "stale";
    ASSERT_TRUE(vhx::read_file(dir.file("b.bin"), &got).ok());
    EXPECT_EQ(got, bytes) << n;
  }
  std::string got;
  EXPECT_EQ(vhx::read_file(dir.file(""), &got).code(), Code::kIoError);
  EXPECT_EQ(vhx::write_file_atomic(dir.file(""), "x").code(), Code::kIoError);
  EXPECT_EQ(vhx::read_file(dir.file("none"), &got).code(), Code::kIoError);
}

// A PFM is written from the map's rows as they are (writev, 256 pieces a
// round): the same bytes as encode_hints, for maps of 1 row to several
// rounds of rows, flushed or not, through a pitch wider than a row; a
// failed write leaves nothing behind.
TEST(Files, PfmWrittenFromTheRowsEqualsItsEncoding) {
  TempDir dir;
  for (int rows : {1, 2, 255, 256, 257, 600}) {
    for (bool sync : {false, true}) {
      HintMap m = sample_map(rows, 7, 5, true);
      std::vector<float> wide(static_cast<std::size_t>(rows) * 9, -3.f);
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < 7; ++c) wide[static_cast<std::size_t>(r) * 9 + c] = m.at(r, c);
      const vhx::ConstHintMapView view{wide.data(), rows, 7, 9 * sizeof(float)};
      std::string want;
      ASSERT_TRUE(vhx::encode_hints(m.view(), vhx::HintFormat::kPfm, &want).ok());
      vhx::WriteOptions w;
      w.sync = sync;
      const std::string path = dir.file("p" + std::to_string(rows) + ".pfm");
      ASSERT_TRUE(vhx::write_hints(path, view, vhx::HintFormat::kAuto, w).ok());
      std::string got;
      ASSERT_TRUE(vhx::read_file(path, &got).ok());
      ASSERT_EQ(got.size(), want.size()) << rows;
      ASSERT_TRUE(got == want) << rows << " rows";
    }
  }
  HintMap m = sample_map(4, 4, 3, true);
  const vhx::Status s = vhx::write_hints(dir.file("no/such/dir/x.pfm"), m.view());
  EXPECT_EQ(s.code(), Code::kIoError);
  EXPECT_NE(s.message().find("x.pfm"), std::string::npos) << s.message();
  EXPECT_EQ(vhx::write_hints(dir.file(""), m.view(), vhx::HintFormat::kPfm).code(), Code::kIoError);
}

TEST(Files, OutputSetWritesAllOrNothing) {
  TempDir dir;
  {
    vhx::OutputSet set;
    set.stage(dir.file("a.txt"), "alpha");
    set.stage(dir.file("b.txt"), "beta");
    ASSERT_TRUE(set.commit().ok());
    EXPECT_EQ(dir.listing(), (std::vector<std::string>{"a.txt", "b.txt"}));
  }
  {
    vhx::OutputSet set;
    set.stage(dir.file("c.txt"), "gamma");
    set.stage(dir.file("no/such/dir/d.txt"), "delta");  // cannot be written
    const vhx::Status s = set.commit();
    EXPECT_EQ(s.code(), Code::kIoError);
    EXPECT_NE(s.message().find("d.txt"), std::string::npos) << s.message();
    // c.txt was not written either, and no temporary file is left behind.
    EXPECT_EQ(dir.listing(), (std::vector<std::string>{"a.txt", "b.txt"}));
  }
  {
    vhx::OutputSet set;
    set.stage(dir.file("a.txt"), "replaced");
    ASSERT_TRUE(set.commit().ok());
    std::string bytes;
    ASSERT_TRUE(vhx::read_file(dir.file("a.txt"), &bytes).ok());
    EXPECT_EQ(bytes, "replaced");
  }
}

TEST(Files, OutputsMayNotBeInputsOrEachOther) {
  TempDir dir;
  ASSERT_TRUE(vhx::write_file_atomic(dir.file("in.pfm"), "x").ok());
  vhx::OutputSet set;
  set.stage(dir.file("sub/../in.pfm"), "y");
  fs::create_directories(dir.file("sub"));
  vhx::Status s = set.check_against({dir.file("in.pfm")});
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_NE(s.message().find("it is an input"), std::string::npos) << s.message();
  vhx::OutputSet twice;
  twice.stage(dir.file("o.pfm"), "1");
  twice.stage(dir.file("./o.pfm"), "2");
  s = twice.check_against({});
  EXPECT_NE(s.message().find("same file"), std::string::npos) << s.message();
  std::error_code ec;
  fs::create_symlink(dir.file("in.pfm"), dir.file("link.pfm"), ec);
  if (!ec) {
    EXPECT_TRUE(vhx::same_file(dir.file("link.pfm"), dir.file("in.pfm")));
  }
}

// ---- pictures ----------------------------------------------------------------------------

TEST(Viz, CommonScaleAndSparseDots) {
  HintMap a(50, 60), b(50, 60);
  a.at(10, 10) = 5.f;
  b.at(20, 20) = 25.f;
  b.at(30, 30) = NAN;
  const vhx::ColorScale sc = vhx::common_scale({a.view(), b.view()});
  EXPECT_EQ(sc.vmin, 5.f);
  EXPECT_EQ(sc.vmax, 25.f);
  vhx::Image pa = vhx::colorize(a.view(), sc);
  // 1 hint in 3000 pixels: drawn as a dot, the rest black
  EXPECT_NE(pa.px(10, 11)[0] + pa.px(10, 11)[1] + pa.px(10, 11)[2], 0);
  EXPECT_EQ(pa.px(40, 40)[0] + pa.px(40, 40)[1] + pa.px(40, 40)[2], 0);
  vhx::ColorizeOptions exact;
  exact.point_radius = 0;
  vhx::Image pe = vhx::colorize(a.view(), sc, exact);
  EXPECT_EQ(pe.px(10, 11)[0] + pe.px(10, 11)[1] + pe.px(10, 11)[2], 0);
  // low and high ends of the scale differ
  vhx::Image pb = vhx::colorize(b.view(), sc);
  EXPECT_NE(std::memcmp(pa.px(10, 10), pb.px(20, 20), 3), 0);
}

}  // namespace
