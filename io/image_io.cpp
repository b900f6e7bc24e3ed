// Images in files: OpenCV (PNG, JPEG, PPM/PGM) when built with it, and a
// small binary PNM codec that needs nothing.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <new>
#include <vector>

#include "core/detail/oom_status.h"
#include "io/image_codec.h"
#include "vhx/io.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define VHX_SWAP_SSSE3 1
#elif defined(__ARM_NEON) && defined(__aarch64__)
#include <arm_neon.h>
#endif

#if VHX_IO_WITH_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#endif

namespace vhx {
namespace detail {

namespace {

Status format_error(const std::string& name, const std::string& what) {
  return Status(Code::kFormatError, name + ": " + what);
}

bool pnm_token(const std::string& b, std::size_t* pos, long long* value) {
  std::size_t p = *pos;
  for (;;) {
    while (p < b.size() && std::isspace(static_cast<unsigned char>(b[p]))) ++p;
    if (p < b.size() && b[p] == '#') {
      while (p < b.size() && b[p] != '\n') ++p;
      continue;
    }
    break;
  }
  if (p >= b.size() || !std::isdigit(static_cast<unsigned char>(b[p]))) return false;
  long long v = 0;
  while (p < b.size() && std::isdigit(static_cast<unsigned char>(b[p]))) {
    v = v * 10 + (b[p] - '0');
    if (v > (1 << 24)) return false;
    ++p;
  }
  *value = v;
  *pos = p;
  return true;
}

#if defined(VHX_SWAP_SSSE3)
// Which byte of the three 16-byte input vectors of a 48-byte round (16
// pixels) goes to each byte of each output vector: m[o][v][k] is the byte
// of input vector v that output vector o takes at byte k, or 0x80 (none:
// pshufb writes 0 there). Out byte g = 16 o + k is channel g % 3 of pixel
// g / 3, which takes the input's channel 2 - g % 3.
struct SwapMasks {
  alignas(16) std::uint8_t m[3][3][16];
  SwapMasks() : m() {
    for (int o = 0; o < 3; ++o) {
      for (int k = 0; k < 16; ++k) {
        const int g = 16 * o + k, src = 3 * (g / 3) + (2 - g % 3);
        for (int v = 0; v < 3; ++v)
          m[o][v][k] = static_cast<std::uint8_t>(src / 16 == v ? src % 16 : 0x80);
      }
    }
  }
};

// 16 pixels a round: three 16-byte loads, seven byte shuffles (an output
// vector takes bytes of two or three input vectors), three 16-byte stores.
// Every load of a round comes before its stores and no two rounds touch the
// same bytes, so it also works in place (dst == src) without a load waiting
// on a store it overlaps. Returns the pixels done.
__attribute__((target("ssse3"))) std::size_t swap_red_blue_ssse3(const std::uint8_t* src,
                                                                 std::uint8_t* dst, std::size_t n) {
  static const SwapMasks masks;
  auto mask = [](int o, int v) {
    return _mm_load_si128(reinterpret_cast<const __m128i*>(masks.m[o][v]));
  };
  const __m128i m00 = mask(0, 0), m01 = mask(0, 1), m10 = mask(1, 0), m11 = mask(1, 1),
                m12 = mask(1, 2), m21 = mask(2, 1), m22 = mask(2, 2);
  std::size_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m128i* in = reinterpret_cast<const __m128i*>(src + 3 * i);
    const __m128i v0 = _mm_loadu_si128(in), v1 = _mm_loadu_si128(in + 1),
                  v2 = _mm_loadu_si128(in + 2);
    const __m128i o0 = _mm_or_si128(_mm_shuffle_epi8(v0, m00), _mm_shuffle_epi8(v1, m01));
    const __m128i o1 =
        _mm_or_si128(_mm_or_si128(_mm_shuffle_epi8(v0, m10), _mm_shuffle_epi8(v1, m11)),
                     _mm_shuffle_epi8(v2, m12));
    const __m128i o2 = _mm_or_si128(_mm_shuffle_epi8(v1, m21), _mm_shuffle_epi8(v2, m22));
    __m128i* out = reinterpret_cast<__m128i*>(dst + 3 * i);
    _mm_storeu_si128(out, o0);
    _mm_storeu_si128(out + 1, o1);
    _mm_storeu_si128(out + 2, o2);
  }
  return i;
}
#endif

// dst = src with the first and third byte of every 3-byte pixel swapped
// (PPM's RGB into OpenCV's BGR), n pixels.
void swap_red_blue(const std::uint8_t* src, std::uint8_t* dst, std::size_t n) {
  std::size_t i = 0;
#if defined(VHX_SWAP_SSSE3)
  // decode_pnm of a KITTI frame (1242 x 375): 0.25 ms with the 32-bit words
  // below, 0.04-0.05 ms here, on one core of the build VM (bench/README.md,
  // twenty-fifth session). Every x86-64 processor since 2006 has SSSE3; the
  // check keeps the build's baseline (SSE2) correct on any.
  static const bool ssse3 = __builtin_cpu_supports("ssse3") != 0;
  if (ssse3) i = swap_red_blue_ssse3(src, dst, n);
#elif defined(__ARM_NEON) && defined(__aarch64__)
  // 16 pixels a step, split into their three channel planes and back.
  for (; i + 16 <= n; i += 16) {
    uint8x16x3_t v = vld3q_u8(src + 3 * i);
    const uint8x16_t red = v.val[0];
    v.val[0] = v.val[2];
    v.val[2] = red;
    vst3q_u8(dst + 3 * i, v);
  }
#endif
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  // Four pixels (12 bytes) a step as three 32-bit words, red and blue
  // swapped with shifts and masks (0.35 -> 0.29 ms a KITTI frame against
  // the byte loop below, twenty-fourth session).
  for (; i + 4 <= n; i += 4) {
    std::uint32_t a, b, c;
    std::memcpy(&a, src + 3 * i, 4);
    std::memcpy(&b, src + 3 * i + 4, 4);
    std::memcpy(&c, src + 3 * i + 8, 4);
    const std::uint32_t oa =
        ((a >> 16) & 0xffu) | (a & 0xff00u) | ((a & 0xffu) << 16) | (((b >> 8) & 0xffu) << 24);
    const std::uint32_t ob =
        (b & 0xffu) | ((a >> 24) << 8) | ((c & 0xffu) << 16) | (b & 0xff000000u);
    const std::uint32_t oc =
        ((b >> 16) & 0xffu) | ((c >> 24) << 8) | (c & 0xff0000u) | (((c >> 8) & 0xffu) << 24);
    std::memcpy(dst + 3 * i, &oa, 4);
    std::memcpy(dst + 3 * i + 4, &ob, 4);
    std::memcpy(dst + 3 * i + 8, &oc, 4);
  }
#endif
  for (; i < n; ++i) {
    const std::uint8_t r = src[3 * i];
    dst[3 * i] = src[3 * i + 2];
    dst[3 * i + 1] = src[3 * i + 1];
    dst[3 * i + 2] = r;
  }
}

std::string lower_ext(const std::string& e) {
  std::string s = e;
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

// The header of a binary PGM/PPM: "P5" or "P6", width, height and maxval
// (comments allowed between them), then one whitespace character.
struct PnmHeader {
  int channels = 0;
  long long cols = 0, rows = 0, maxval = 0;
  std::size_t pixels_at = 0;  // where the samples begin
};

Status parse_pnm_header(const std::string& b, const std::string& name, PnmHeader* hd) {
  if (b.size() < 2 || b[0] != 'P' || (b[1] != '5' && b[1] != '6')) {
    return format_error(name, "not a binary PGM/PPM file (expected P5 or P6)");
  }
  hd->channels = b[1] == '5' ? 1 : 3;
  std::size_t p = 2;
  if (!pnm_token(b, &p, &hd->cols) || !pnm_token(b, &p, &hd->rows) ||
      !pnm_token(b, &p, &hd->maxval) || hd->maxval < 1 || hd->maxval > 65535) {
    return format_error(name, "bad PGM/PPM header");
  }
  if (p >= b.size()) return format_error(name, "truncated PGM/PPM header");
  hd->pixels_at = p + 1;  // one whitespace character
  return Status::Ok();
}

}  // namespace

Status decode_pnm(const std::string& b, const std::string& name, RawImage* out) {
  PnmHeader hd;
  Status hs = parse_pnm_header(b, name, &hd);
  if (!hs.ok()) return hs;
  const int channels = hd.channels;
  const long long w = hd.cols, h = hd.rows, maxval = hd.maxval;
  std::size_t p = hd.pixels_at;
  Status sz = check_map_size(name, h, w);
  if (!sz.ok()) return sz;
  RawImage img;
  img.rows = static_cast<int>(h);
  img.cols = static_cast<int>(w);
  img.channels = channels;
  img.depth = maxval > 255 ? 2 : 1;
  const std::size_t need = static_cast<std::size_t>(w) * h * channels * img.depth;
  if (b.size() - p < need) {
    return format_error(name, "truncated: the pixels need " + std::to_string(need) +
                                  " bytes, the file has " + std::to_string(b.size() - p));
  }
  img.data.resize(need);
  const auto* src = reinterpret_cast<const unsigned char*>(b.data()) + p;
  if (img.depth == 1) {  // 8-bit: a copy, RGB turned into BGR
    const std::size_t n = static_cast<std::size_t>(w) * h;
    std::uint8_t* dst = img.data.data();
    if (channels == 1) {
      std::copy(src, src + n, dst);
    } else {
      swap_red_blue(src, dst, n);
    }
    *out = std::move(img);
    return Status::Ok();
  }
  for (long long r = 0; r < h; ++r) {
    for (long long c = 0; c < w; ++c) {
      for (int ch = 0; ch < channels; ++ch) {
        const std::size_t i = (static_cast<std::size_t>(r) * w + c) * channels + ch;
        const unsigned v = img.depth == 1 ? src[i] : (src[2 * i] << 8) | src[2 * i + 1];
        // The file holds RGB; keep OpenCV's BGR order.
        const int dst_ch = channels == 3 ? 2 - ch : ch;
        img.set(static_cast<int>(r), static_cast<int>(c), dst_ch, v);
      }
    }
  }
  *out = std::move(img);
  return Status::Ok();
}

Status encode_pnm(const RawImage& img, std::string* bytes) {
  if (img.channels != 1 && img.channels != 3) {
    return Status(Code::kInvalidArgument, "PGM/PPM holds 1 or 3 channels");
  }
  std::string s = std::string(img.channels == 1 ? "P5\n" : "P6\n") + std::to_string(img.cols) +
                  " " + std::to_string(img.rows) + "\n" + (img.depth == 1 ? "255" : "65535") + "\n";
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      for (int ch = 0; ch < img.channels; ++ch) {
        const unsigned v = img.at(r, c, img.channels == 3 ? 2 - ch : ch);
        if (img.depth == 2) s.push_back(static_cast<char>(v >> 8));
        s.push_back(static_cast<char>(v & 0xff));
      }
    }
  }
  *bytes = std::move(s);
  return Status::Ok();
}

Status decode_raw_image(const std::string& bytes, const std::string& name, RawImage* out) {
  if (bytes.empty()) return format_error(name, "empty file");
  // vhx reads binary PPM/PGM itself, everywhere.
  if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == '5' || bytes[1] == '6')) {
    return decode_pnm(bytes, name, out);
  }
#if VHX_IO_WITH_OPENCV
  // Only PNG and JPEG reach OpenCV: cv::imdecode would hand any other bytes
  // to whichever of its decoders claims them (DICOM, JPEG 2000, TIFF, ...),
  // and one of those aborts the process on malformed input (found by
  // fuzz_png16; kept in fuzz/regressions).
  const bool png = bytes.size() >= 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n", 8) == 0;
  const bool jpeg = bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xff &&
                    static_cast<unsigned char>(bytes[1]) == 0xd8 &&
                    static_cast<unsigned char>(bytes[2]) == 0xff;
  if (!png && !jpeg) {
    return format_error(name, "not a PNG, JPEG or binary PPM/PGM image");
  }
  // A PNG states its size in its first chunk: refuse a huge one before the
  // decoder allocates for it.
  if (bytes.size() >= 24 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n", 8) == 0) {
    auto be32 = [&](std::size_t at) {
      return (static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at])) << 24) |
             (static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 1])) << 16) |
             (static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 2])) << 8) |
             static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 3]));
    };
    Status sz = check_map_size(name, be32(20), be32(16));
    if (!sz.ok()) return sz;
  }
  cv::Mat m;
  try {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    m = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return format_error(name, std::string("cannot decode: ") + e.what());
  }
  if (m.empty()) return format_error(name, "not an image OpenCV can read (PNG, JPEG, PPM/PGM)");
  Status sz = check_map_size(name, m.rows, m.cols);
  if (!sz.ok()) return sz;
  if (m.depth() != CV_8U && m.depth() != CV_16U) {
    return format_error(name, "unsupported pixel type (8- or 16-bit integer images only)");
  }
  RawImage img;
  img.rows = m.rows;
  img.cols = m.cols;
  img.channels = m.channels();
  img.depth = m.depth() == CV_8U ? 1 : 2;
  const std::size_t row_bytes = static_cast<std::size_t>(m.cols) * img.channels * img.depth;
  img.data.resize(row_bytes * m.rows);
  for (int r = 0; r < m.rows; ++r) std::memcpy(&img.data[row_bytes * r], m.ptr(r), row_bytes);
  *out = std::move(img);
  return Status::Ok();
#else
  if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == '5' || bytes[1] == '6')) {
    return decode_pnm(bytes, name, out);
  }
  return Status(Code::kNotBuilt, name +
                                     ": this build of vhx has no OpenCV, so it reads only binary "
                                     "PGM/PPM images (rebuild with OpenCV for PNG and JPEG)");
#endif
}

Status encode_raw_image(const RawImage& img, const std::string& extension, std::string* bytes) {
  const std::string ext = lower_ext(extension);
#if VHX_IO_WITH_OPENCV
  const int type = CV_MAKETYPE(img.depth == 1 ? CV_8U : CV_16U, img.channels);
  const cv::Mat m(img.rows, img.cols, type, const_cast<std::uint8_t*>(img.data.data()));
  std::vector<std::uint8_t> buf;
  try {
    if (!cv::imencode(ext, m, buf)) {
      return Status(Code::kIoError, "OpenCV cannot encode a " + ext + " image");
    }
  } catch (const cv::Exception& e) {
    return Status(Code::kIoError, std::string("cannot encode ") + ext + ": " + e.what());
  }
  bytes->assign(buf.begin(), buf.end());
  return Status::Ok();
#else
  if (ext == ".ppm" || ext == ".pgm" || ext == ".pnm") return encode_pnm(img, bytes);
  return Status(Code::kNotBuilt, "this build of vhx has no OpenCV, so it cannot write " + ext +
                                     " (use .ppm/.pgm, or rebuild with OpenCV)");
#endif
}

}  // namespace detail

bool io_has_opencv() { return VHX_IO_WITH_OPENCV != 0; }

Status read_image_impl(const std::string& path, Image* out);

Status read_image(const std::string& path, Image* out) {
  try {
    return read_image_impl(path, out);
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, path + ": out of host memory decoding the image");
    });
  }
}

namespace {

namespace fs = std::filesystem;

// An 8-bit binary PGM/PPM read straight into the image's buffer, red and
// blue swapped there: no copy of the whole file in memory first (read_image
// of a KITTI frame 0.14 -> 0.10 ms on one core of the build VM,
// bench/README.md). Anything else (another format, a 16-bit file, a header
// longer than the first read, a file shorter than its header says, any
// error) returns false and is read the general way, which gives the error.
bool read_pnm8_directly(const std::string& path, Image* out) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec || size < 8) return false;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  std::string head(4096, '\0');
  head.resize(std::fread(&head[0], 1, head.size(), f));
  detail::PnmHeader hd;
  if (!detail::parse_pnm_header(head, path, &hd).ok() || hd.maxval > 255 ||
      !check_map_size(path, hd.rows, hd.cols).ok()) {
    return false;
  }
  const std::size_t n = static_cast<std::size_t>(hd.rows) * static_cast<std::size_t>(hd.cols);
  const std::size_t need = n * static_cast<std::size_t>(hd.channels);
  if (size < hd.pixels_at || size - hd.pixels_at < need) return false;  // truncated
  std::vector<std::uint8_t> data(need);
  const std::size_t have = std::min(need, head.size() - hd.pixels_at);
  std::memcpy(data.data(), head.data() + hd.pixels_at, have);
  if (need > have && std::fread(data.data() + have, 1, need - have, f) != need - have) return false;
  if (hd.channels == 3) detail::swap_red_blue(data.data(), data.data(), n);  // in place
  Image img;
  if (!img.adopt(static_cast<int>(hd.rows), static_cast<int>(hd.cols), hd.channels,
                 std::move(data))) {
    return false;
  }
  *out = std::move(img);
  return true;
}

}  // namespace

Status read_image_impl(const std::string& path, Image* out) {
  if (read_pnm8_directly(path, out)) return Status::Ok();
  std::string bytes;
  Status s = read_file(path, &bytes);
  if (!s.ok()) return s;
  detail::RawImage raw;
  s = detail::decode_raw_image(bytes, path, &raw);
  if (!s.ok()) return s;
  if (raw.depth != 1) {
    return Status(Code::kFormatError, path +
                                          ": a 16-bit image is not a colour image (8-bit "
                                          "grey, BGR or BGRA expected)");
  }
  const int channels = raw.channels == 2 ? 1 : raw.channels;  // grey+alpha: keep grey
  if (channels == raw.channels) {  // the same layout: the decoded buffer is the image
    Image img;
    if (!img.adopt(raw.rows, raw.cols, channels, std::move(raw.data))) {
      return Status(Code::kInternal, path + ": decoded image has the wrong size");
    }
    *out = std::move(img);
    return Status::Ok();
  }
  Image img(raw.rows, raw.cols, channels);
  for (int r = 0; r < raw.rows; ++r) {
    for (int c = 0; c < raw.cols; ++c) {
      for (int ch = 0; ch < channels; ++ch)
        img.px(r, c)[ch] = static_cast<std::uint8_t>(raw.at(r, c, ch));
    }
  }
  *out = std::move(img);
  return Status::Ok();
}

Status encode_image(const Image& image, const std::string& extension, std::string* bytes) {
  detail::RawImage raw;
  raw.rows = image.rows();
  raw.cols = image.cols();
  raw.channels = image.channels();
  raw.depth = 1;
  raw.data.assign(image.data(), image.data() + static_cast<std::size_t>(image.rows()) *
                                                   image.cols() * image.channels());
  return detail::encode_raw_image(raw, extension, bytes);
}

Status write_image(const std::string& path, const Image& image) {
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos) {
    return Status(Code::kInvalidArgument, path + ": no extension (use .png, .ppm or .pgm)");
  }
  std::string bytes;
  Status s = encode_image(image, path.substr(dot), &bytes);
  if (!s.ok()) return Status(s.code(), path + ": " + s.message());
  return write_file_atomic(path, bytes);
}

}  // namespace vhx
