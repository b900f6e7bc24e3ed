// Hint-map file formats: PFM, NPY and CSV here; 16-bit PNG through the image
// codecs (io/image_io.cpp). Every decoder checks sizes before it reads and
// names the file and the problem when something is wrong.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "core/detail/oom_status.h"
#include "io/file_pieces.h"
#include "io/image_codec.h"
#include "vhx/io.h"

namespace vhx {

namespace {

Status format_error(const std::string& name, const std::string& what) {
  return Status(Code::kFormatError, name + ": " + what);
}

// A rows x cols map, or kOutOfMemory naming the bytes asked for.
Status alloc_map(const std::string& name, long long rows, long long cols, HintMap* m) {
  Status s = check_map_size(name, rows, cols);
  if (!s.ok()) return s;
  try {
    *m = HintMap(static_cast<int>(rows), static_cast<int>(cols));
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory,
                    name + ": cannot allocate a " + std::to_string(cols) + "x" +
                        std::to_string(rows) + " map (" +
                        std::to_string(static_cast<std::uint64_t>(rows) * cols * 4) + " bytes)");
    });
  }
  return Status::Ok();
}

// Runs `f`, turning an allocation failure anywhere in it into kOutOfMemory.
template <class F>
Status no_throw(const std::string& name, F&& f) {
  try {
    return f();
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, name + ": out of host memory");
    });
  } catch (const std::length_error&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, name + ": out of host memory (length error)");
    });
  } catch (const std::exception& e) {
    return detail::status_without_memory(Code::kInternal, [&] {
      return Status(Code::kInternal, name + ": unexpected error while decoding: " + e.what());
    });
  }
}

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string extension_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot));
}

bool host_little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

float load_float(const unsigned char* p, bool little) {
  unsigned char b[4];
  if (little == host_little_endian()) {
    std::memcpy(b, p, 4);
  } else {
    b[0] = p[3];
    b[1] = p[2];
    b[2] = p[1];
    b[3] = p[0];
  }
  float v;
  std::memcpy(&v, b, 4);
  return v;
}

void store_float_le(float v, unsigned char* p) {
  unsigned char b[4];
  std::memcpy(b, &v, 4);
  if (host_little_endian()) {
    std::memcpy(p, b, 4);
  } else {
    p[0] = b[3];
    p[1] = b[2];
    p[2] = b[1];
    p[3] = b[0];
  }
}

// ---- PFM ------------------------------------------------------------------------

// Reads one whitespace-delimited header token starting at *pos.
bool header_token(const std::string& bytes, std::size_t* pos, std::string* token) {
  std::size_t p = *pos;
  while (p < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[p]))) ++p;
  const std::size_t start = p;
  while (p < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[p])) &&
         p - start < 64) {
    ++p;
  }
  if (p == start) return false;
  *token = bytes.substr(start, p - start);
  *pos = p;
  return true;
}

bool parse_int(const std::string& t, long long lo, long long hi, long long* out) {
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(t.c_str(), &end, 10);
  if (errno != 0 || end != t.c_str() + t.size() || v < lo || v > hi) return false;
  *out = v;
  return true;
}

bool parse_float(const std::string& t, float* out);

// parse_int and parse_float on the bytes [p, p + n), with a fast path
// each for the plain tokens of a hint list (all digits; a decimal number
// std::from_chars reads whole) and the string functions for the rest, so
// that what is accepted, and every value, is what they give: from_chars and
// strtof both round correctly (tests: CsvFastParsingEqualsStrtof).
bool parse_int_at(const char* p, std::size_t n, long long lo, long long hi, long long* out) {
  if (n >= 1 && n <= 9) {
    long long v = 0;
    std::size_t k = 0;
    for (; k < n && p[k] >= '0' && p[k] <= '9'; ++k) v = v * 10 + (p[k] - '0');
    if (k == n) {
      if (v < lo || v > hi) return false;
      *out = v;
      return true;
    }
  }
  return parse_int(std::string(p, n), lo, hi, out);
}

bool parse_float_at(const char* p, std::size_t n, float* out) {
  if (n > 0 && ((p[0] >= '0' && p[0] <= '9') || p[0] == '.')) {
    float v = 0.f;
    const std::from_chars_result r = std::from_chars(p, p + n, v);
    if (r.ec == std::errc() && r.ptr == p + n) {
      *out = v;
      return true;
    }
  }
  return parse_float(std::string(p, n), out);
}

bool parse_float(const std::string& t, float* out) {
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const float v = std::strtof(t.c_str(), &end);
  if (end != t.c_str() + t.size()) return false;
  *out = v;
  return true;
}

Status decode_pfm(const std::string& bytes, const std::string& name, HintMap* out) {
  std::size_t pos = 0;
  std::string magic, ws, hs, ss;
  if (!header_token(bytes, &pos, &magic) || (magic != "Pf" && magic != "PF")) {
    return format_error(name, "not a PFM file (expected 'Pf' at the start)");
  }
  if (magic == "PF") {
    return format_error(name, "a 3-channel PFM ('PF') is not a disparity map; expected 'Pf'");
  }
  long long w = 0, h = 0;
  if (!header_token(bytes, &pos, &ws) || !header_token(bytes, &pos, &hs) ||
      !parse_int(ws, 0, 1 << 20, &w) || !parse_int(hs, 0, 1 << 20, &h)) {
    return format_error(name, "bad PFM header: expected 'width height' after 'Pf'");
  }
  float scale = 0.f;
  if (!header_token(bytes, &pos, &ss) || !parse_float(ss, &scale) || scale == 0.f ||
      !std::isfinite(scale)) {
    return format_error(name,
                        "bad PFM header: the scale must be a non-zero number (got '" + ss + "')");
  }
  // Exactly one whitespace character ends the header.
  if (pos >= bytes.size() || !std::isspace(static_cast<unsigned char>(bytes[pos]))) {
    return format_error(name, "truncated PFM header");
  }
  ++pos;
  const std::size_t need = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4;
  if (bytes.size() - pos < need) {
    return format_error(name, "truncated: a " + std::to_string(w) + "x" + std::to_string(h) +
                                  " PFM needs " + std::to_string(need) +
                                  " bytes of pixels, the file has " +
                                  std::to_string(bytes.size() - pos));
  }
  const bool little = scale < 0.f;
  HintMap m;
  Status st = alloc_map(name, h, w, &m);
  if (!st.ok()) return st;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + pos;
  for (long long r = 0; r < h; ++r) {
    const long long file_row = h - 1 - r;  // stored bottom-up
    for (long long c = 0; c < w; ++c) {
      m.at(static_cast<int>(r), static_cast<int>(c)) =
          load_float(p + (static_cast<std::size_t>(file_row) * w + c) * 4, little);
    }
  }
  *out = std::move(m);
  return Status::Ok();
}

// A little-endian grey PFM's header (scale -1), for encode_pfm and the
// row-by-row write of write_hints.
std::string pfm_header(ConstHintMapView map) {
  return "Pf\n" + std::to_string(map.cols) + " " + std::to_string(map.rows) + "\n-1\n";
}

void encode_pfm(ConstHintMapView map, std::string* bytes) {
  std::string s = pfm_header(map);
  const std::size_t row_bytes = static_cast<std::size_t>(map.cols) * 4;
  // Appended row by row, bottom row first: no zero-fill of the 2 MB a KITTI
  // map takes before it is overwritten (a data set's writers spent 3% of
  // their time there).
  s.reserve(s.size() + row_bytes * static_cast<std::size_t>(map.rows));
  unsigned char le[4096];
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.row(map.rows - 1 - r);
    if (host_little_endian()) {
      s.append(reinterpret_cast<const char*>(row), row_bytes);
      continue;
    }
    for (int c0 = 0; c0 < map.cols; c0 += 1024) {
      const int n = std::min(1024, map.cols - c0);
      for (int c = 0; c < n; ++c) store_float_le(row[c0 + c], le + 4 * c);
      s.append(reinterpret_cast<const char*>(le), static_cast<std::size_t>(n) * 4);
    }
  }
  *bytes = std::move(s);
}

// ---- NPY ------------------------------------------------------------------------

// The value of `key` in a NumPy header dict, as raw text ("'<f4'", "False",
// "(375, 1242)").
bool npy_field(const std::string& header, const std::string& key, std::string* value) {
  const std::size_t k = header.find("'" + key + "'");
  if (k == std::string::npos) return false;
  std::size_t p = header.find(':', k);
  if (p == std::string::npos) return false;
  ++p;
  while (p < header.size() && header[p] == ' ') ++p;
  std::size_t end;
  if (p < header.size() && header[p] == '(') {
    end = header.find(')', p);
    if (end == std::string::npos) return false;
    ++end;
  } else if (p < header.size() && header[p] == '\'') {
    end = header.find('\'', p + 1);
    if (end == std::string::npos) return false;
    ++end;
  } else {
    end = header.find_first_of(",}", p);
    if (end == std::string::npos) return false;
  }
  *value = header.substr(p, end - p);
  while (!value->empty() && value->back() == ' ') value->pop_back();
  return true;
}

Status decode_npy(const std::string& bytes, const std::string& name, HintMap* out) {
  static const char kMagic[] = "\x93NUMPY";
  if (bytes.size() < 10 || bytes.compare(0, 6, kMagic, 6) != 0) {
    return format_error(name, "not a NumPy .npy file (bad magic)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len = 0, header_at = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    header_at = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return format_error(name, "truncated .npy header");
    header_len = static_cast<std::size_t>(static_cast<unsigned char>(bytes[8])) |
                 (static_cast<std::size_t>(static_cast<unsigned char>(bytes[9])) << 8) |
                 (static_cast<std::size_t>(static_cast<unsigned char>(bytes[10])) << 16) |
                 (static_cast<std::size_t>(static_cast<unsigned char>(bytes[11])) << 24);
    header_at = 12;
  } else {
    return format_error(name, "unsupported .npy version " + std::to_string(major));
  }
  if (bytes.size() < header_at + header_len) return format_error(name, "truncated .npy header");
  const std::string header = bytes.substr(header_at, header_len);
  std::string descr, fortran, shape;
  if (!npy_field(header, "descr", &descr) || !npy_field(header, "fortran_order", &fortran) ||
      !npy_field(header, "shape", &shape)) {
    return format_error(name, "bad .npy header (needs descr, fortran_order and shape)");
  }
  bool little;
  if (descr == "'<f4'") {
    little = true;
  } else if (descr == "'>f4'") {
    little = false;
  } else {
    return format_error(name, "wrong dtype " + descr + "; expected float32 ('<f4')");
  }
  if (fortran != "False") {
    return format_error(name, "Fortran-ordered arrays are not supported; save it in C order");
  }
  // shape: "(rows, cols)" or "(rows, cols, 1)"
  std::vector<long long> dims;
  if (shape.size() < 2 || shape.front() != '(' || shape.back() != ')') {
    return format_error(name, "bad shape '" + shape + "' (expected '(rows, cols)')");
  }
  {
    std::string inner = shape.substr(1, shape.size() - 2);
    std::stringstream ss(inner);
    std::string item;
    while (std::getline(ss, item, ',')) {
      item.erase(std::remove(item.begin(), item.end(), ' '), item.end());
      if (item.empty()) continue;
      long long v;
      if (!parse_int(item, 0, 1 << 20, &v)) return format_error(name, "bad shape " + shape);
      dims.push_back(v);
    }
  }
  if (dims.size() == 3 && dims[2] == 1) dims.pop_back();
  if (dims.size() != 2) {
    return format_error(name, "shape " + shape + " is not a 2-D map (rows, cols)");
  }
  const std::size_t need =
      static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) * 4;
  const std::size_t at = header_at + header_len;
  if (bytes.size() - at < need) {
    return format_error(name, "truncated: shape " + shape + " needs " + std::to_string(need) +
                                  " bytes of data, the file has " +
                                  std::to_string(bytes.size() - at));
  }
  HintMap m;
  Status st = alloc_map(name, dims[0], dims[1], &m);
  if (!st.ok()) return st;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data()) + at;
  for (std::size_t k = 0; k < m.values().size(); ++k) m.values()[k] = load_float(p + 4 * k, little);
  *out = std::move(m);
  return Status::Ok();
}

void encode_npy(ConstHintMapView map, std::string* bytes) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" +
                       std::to_string(map.rows) + ", " + std::to_string(map.cols) + "), }";
  // magic(6) + version(2) + len(2) + header + '\n', padded to a multiple of 64
  const std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string s("\x93NUMPY\x01\x00", 8);
  s.push_back(static_cast<char>(header.size() & 0xff));
  s.push_back(static_cast<char>((header.size() >> 8) & 0xff));
  s += header;
  const std::size_t at = s.size();
  s.resize(at + static_cast<std::size_t>(map.rows) * map.cols * 4);
  auto* p = reinterpret_cast<unsigned char*>(&s[at]);
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.row(r);
    for (int c = 0; c < map.cols; ++c)
      store_float_le(row[c], p + (static_cast<std::size_t>(r) * map.cols + c) * 4);
  }
  *bytes = std::move(s);
}

// ---- CSV ------------------------------------------------------------------------

Status decode_csv(const std::string& bytes, const std::string& name, HintMap* out,
                  const HintReadOptions& options) {
  int rows = options.rows, cols = options.cols;
  struct Entry {
    long long r, c;
    float d;
    int line;
  };
  std::vector<Entry> entries;
  // Line by line and field by field over the bytes, without a stream a line
  // (the streams' construction and locale lookups were most of the time of
  // a 600-line list). Each line is what std::getline gives: up to '\n', a
  // trailing '\r' dropped; its fields what std::getline(..., ',') gives (an
  // empty last field after a trailing comma is no field).
  std::string line;
  struct Field {
    std::size_t a, b;  // its bytes [a, b)
  };
  std::vector<Field> fields;
  auto text = [&](std::size_t k) {
    return std::string(bytes, fields[k].a, fields[k].b - fields[k].a);
  };
  int line_no = 0;
  bool seen_data = false;
  const char* const all = bytes.data();
  const std::size_t size = bytes.size();
  for (std::size_t pos = 0; pos < size;) {
    const void* nl = std::memchr(all + pos, '\n', size - pos);
    const std::size_t stop =
        nl != nullptr ? static_cast<std::size_t>(static_cast<const char*>(nl) - all) : size;
    std::size_t lend = stop;
    const std::size_t lbegin = pos;
    pos = stop + 1;
    ++line_no;
    if (lend > lbegin && all[lend - 1] == '\r') --lend;
    std::size_t first = lbegin;
    while (first < lend && (all[first] == ' ' || all[first] == '\t')) ++first;
    if (first == lend) continue;
    if (all[first] == '#') {
      // "# vhx hints rows=375 cols=1242"
      line.assign(all + lbegin, lend - lbegin);
      const std::size_t rp = line.find("rows="), cp = line.find("cols=");
      if (rp != std::string::npos && cp != std::string::npos && options.rows == 0) {
        long long rv, cv;
        std::string rt = line.substr(rp + 5, line.find_first_of(" \t", rp) - rp - 5);
        std::string ct = line.substr(cp + 5, line.find_first_of(" \t", cp) - cp - 5);
        if (!parse_int(rt, 0, 1 << 20, &rv) || !parse_int(ct, 0, 1 << 20, &cv)) {
          return format_error(name,
                              "line " + std::to_string(line_no) + ": bad size line '" + line + "'");
        }
        rows = static_cast<int>(rv);
        cols = static_cast<int>(cv);
      }
      continue;
    }
    std::size_t nfields = 0;
    for (std::size_t f = lbegin; f < lend;) {
      const void* comma = std::memchr(all + f, ',', lend - f);
      const std::size_t fend =
          comma != nullptr ? static_cast<std::size_t>(static_cast<const char*>(comma) - all) : lend;
      std::size_t a = f, b = fend;
      while (a < b && (all[a] == ' ' || all[a] == '\t')) ++a;
      while (b > a && (all[b - 1] == ' ' || all[b - 1] == '\t')) --b;
      if (nfields == fields.size()) fields.emplace_back();
      fields[nfields++] = Field{a, b};
      f = fend + 1;
    }
    if (!seen_data && nfields == 3 && lower(text(0)) == "row" && lower(text(1)) == "col") {
      seen_data = true;  // the header line
      continue;
    }
    seen_data = true;
    long long r, c;
    float d;
    auto at = [&](std::size_t k) { return all + fields[k].a; };
    auto len = [&](std::size_t k) { return fields[k].b - fields[k].a; };
    if (nfields != 3 || !parse_int_at(at(0), len(0), 0, 1 << 20, &r) ||
        !parse_int_at(at(1), len(1), 0, 1 << 20, &c) || !parse_float_at(at(2), len(2), &d)) {
      return format_error(name, "line " + std::to_string(line_no) +
                                    ": expected 'row,col,disparity' with a non-negative integer "
                                    "row and column, got '" +
                                    std::string(all + lbegin, lend - lbegin) + "'");
    }
    if (!(d > 0.f) || !std::isfinite(d)) {
      return format_error(name, "line " + std::to_string(line_no) + ": disparity " + text(2) +
                                    " is not a hint (must be finite and > 0)");
    }
    entries.push_back(Entry{r, c, d, line_no});
  }
  if (rows <= 0 || cols <= 0) {
    return format_error(name,
                        "a CSV hint list does not give the map's size; add a line "
                        "'# vhx hints rows=R cols=C' or pass the size (--size COLSxROWS, "
                        "or --image)");
  }
  HintMap m;
  Status st = alloc_map(name, rows, cols, &m);
  if (!st.ok()) return st;
  // Every hint is > 0 and the map starts at 0: a pixel that holds a value
  // was given before (the earlier line is looked up only then).
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const Entry& e = entries[k];
    if (e.r >= rows || e.c >= cols) {
      return format_error(name, "line " + std::to_string(e.line) + ": pixel (row " +
                                    std::to_string(e.r) + ", col " + std::to_string(e.c) +
                                    ") is outside the " + std::to_string(cols) + "x" +
                                    std::to_string(rows) + " map");
    }
    float& px = m.at(static_cast<int>(e.r), static_cast<int>(e.c));
    if (px != 0.f) {
      std::size_t earlier = 0;
      while (entries[earlier].r != e.r || entries[earlier].c != e.c) ++earlier;
      return format_error(name, "line " + std::to_string(e.line) + ": pixel (row " +
                                    std::to_string(e.r) + ", col " + std::to_string(e.c) +
                                    ") was already given on line " +
                                    std::to_string(entries[earlier].line));
    }
    px = e.d;
  }
  *out = std::move(m);
  return Status::Ok();
}

void encode_csv(ConstHintMapView map, std::string* bytes) {
  std::ostringstream os;
  os << "# vhx hints rows=" << map.rows << " cols=" << map.cols << "\n";
  os << "row,col,disparity\n";
  char buf[64];
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.row(r);
    for (int c = 0; c < map.cols; ++c) {
      const float d = row[c];
      if (!(d > 0.f) || !std::isfinite(d)) continue;
      std::snprintf(buf, sizeof buf, "%d,%d,%.9g\n", r, c, static_cast<double>(d));
      os << buf;
    }
  }
  *bytes = os.str();
}

// ---- 16-bit PNG (KITTI) -------------------------------------------------------------

Status decode_png_scaled(const std::string& bytes, const std::string& name, float scale,
                         bool need16, HintMap* out) {
  detail::RawImage img;
  Status s = detail::decode_raw_image(bytes, name, &img);
  if (!s.ok()) return s;
  if (img.channels != 1) {
    return format_error(name, "a disparity image must have one channel (this one has " +
                                  std::to_string(img.channels) + ")");
  }
  if (need16 && img.depth != 2) {
    return format_error(name,
                        "an 8-bit image is not a KITTI 16-bit disparity PNG; give its "
                        "scale as an encoding (png:S, e.g. png:4)");
  }
  HintMap m;
  Status st = alloc_map(name, img.rows, img.cols, &m);
  if (!st.ok()) return st;
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const unsigned v = img.at(r, c, 0);
      m.at(r, c) = v == 0 ? 0.f : static_cast<float>(v) / scale;
    }
  }
  *out = std::move(m);
  return Status::Ok();
}

Status encode_png16(ConstHintMapView map, std::string* bytes) {
  detail::RawImage img;
  img.rows = map.rows;
  img.cols = map.cols;
  img.channels = 1;
  img.depth = 2;
  img.data.assign(static_cast<std::size_t>(map.rows) * map.cols * 2, 0);
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.row(r);
    for (int c = 0; c < map.cols; ++c) {
      const float d = row[c];
      if (!(d > 0.f) || !std::isfinite(d)) continue;
      const double v = std::round(static_cast<double>(d) * 256.0);
      if (v > 65535.0) {
        return Status(Code::kInvalidArgument,
                      "disparity " + std::to_string(d) + " at pixel (row " + std::to_string(r) +
                          ", col " + std::to_string(c) +
                          ") does not fit a KITTI 16-bit PNG (at most 255.996); use .pfm or .npy");
      }
      // The smallest hints would round to 0, which means "none": keep them.
      img.set(r, c, 0, static_cast<unsigned>(std::max(1.0, v)));
    }
  }
  return detail::encode_raw_image(img, ".png", bytes);
}

}  // namespace

const char* format_name(HintFormat f) {
  switch (f) {
    case HintFormat::kAuto:
      return "auto";
    case HintFormat::kPfm:
      return "pfm";
    case HintFormat::kPng16:
      return "png16";
    case HintFormat::kNpy:
      return "npy";
    case HintFormat::kCsv:
      return "csv";
  }
  return "unknown";
}

HintFormat format_from_path(const std::string& path) {
  const std::string ext = extension_of(path);
  if (ext == ".pfm") return HintFormat::kPfm;
  if (ext == ".png") return HintFormat::kPng16;
  if (ext == ".npy") return HintFormat::kNpy;
  if (ext == ".csv") return HintFormat::kCsv;
  return HintFormat::kAuto;
}

Status encode_hints_impl(ConstHintMapView map, HintFormat format, std::string* bytes) {
  if (map.frames != 1) return Status(Code::kInvalidArgument, "a hint file holds one frame");
  switch (format) {
    case HintFormat::kPfm:
      encode_pfm(map, bytes);
      return Status::Ok();
    case HintFormat::kNpy:
      encode_npy(map, bytes);
      return Status::Ok();
    case HintFormat::kCsv:
      encode_csv(map, bytes);
      return Status::Ok();
    case HintFormat::kPng16:
      return encode_png16(map, bytes);
    case HintFormat::kAuto:
      break;
  }
  return Status(Code::kInvalidArgument, "no hint format given");
}

Status encode_hints(ConstHintMapView map, HintFormat format, std::string* bytes) {
  return no_throw("encode_hints", [&] { return encode_hints_impl(map, format, bytes); });
}

Status decode_hints_impl(const std::string& bytes, HintFormat format, const std::string& name,
                         HintMap* out, const HintReadOptions& options) {
  switch (format) {
    case HintFormat::kPfm:
      return decode_pfm(bytes, name, out);
    case HintFormat::kNpy:
      return decode_npy(bytes, name, out);
    case HintFormat::kCsv:
      return decode_csv(bytes, name, out, options);
    case HintFormat::kPng16:
      return decode_png_scaled(bytes, name, 256.f, true, out);
    case HintFormat::kAuto:
      break;
  }
  return Status(Code::kInvalidArgument,
                name + ": unknown hint format (use .pfm, .png, .npy or .csv)");
}

Status decode_hints(const std::string& bytes, HintFormat format, const std::string& name,
                    HintMap* out, const HintReadOptions& options) {
  return no_throw(name, [&] { return decode_hints_impl(bytes, format, name, out, options); });
}

Status read_hints(const std::string& path, HintMap* out, const HintReadOptions& options) {
  const HintFormat f = format_from_path(path);
  if (f == HintFormat::kAuto) {
    return Status(Code::kInvalidArgument,
                  path + ": unknown hint-map extension (use .pfm, .png, .npy or .csv)");
  }
  std::string bytes;
  Status s = read_file(path, &bytes);
  if (!s.ok()) return s;
  return decode_hints(bytes, f, path, out, options);
}

Status write_hints(const std::string& path, ConstHintMapView map, HintFormat format,
                   const WriteOptions& options) {
  if (format == HintFormat::kAuto) format = format_from_path(path);
  if (format == HintFormat::kAuto) {
    return Status(Code::kInvalidArgument,
                  path + ": unknown hint-map extension (use .pfm, .png, .npy or .csv)");
  }
  if (format == HintFormat::kPfm && host_little_endian() && map.frames == 1 && map.rows > 0 &&
      map.cols > 0) {
    // The header and the rows, bottom row first, straight from the map: no
    // copy of the whole file in memory (the same bytes as encode_pfm).
    try {
      const std::string head = pfm_header(map);
      std::vector<detail::FilePiece> pieces;
      pieces.reserve(static_cast<std::size_t>(map.rows) + 1);
      pieces.push_back({head.data(), head.size()});
      const std::size_t row_bytes = static_cast<std::size_t>(map.cols) * sizeof(float);
      for (int r = map.rows - 1; r >= 0; --r) pieces.push_back({map.row(r), row_bytes});
      return detail::write_pieces_atomic(path, pieces.data(), pieces.size(), options);
    } catch (const std::bad_alloc&) {
      return detail::status_without_memory(Code::kOutOfMemory, [&] {
        return Status(Code::kOutOfMemory, path + ": out of host memory writing the file");
      });
    }
  }
  std::string bytes;
  Status s = encode_hints(map, format, &bytes);
  if (!s.ok()) return s;
  return write_file_atomic(path, bytes, options);
}

Status parse_encoding(const std::string& text, DisparityEncoding* out) {
  DisparityEncoding e;
  const std::string t = lower(text);
  if (t == "auto") {
    e.kind = DisparityEncoding::kAuto;
  } else if (t == "pfm") {
    e.kind = DisparityEncoding::kPfm;
  } else if (t == "npy") {
    e.kind = DisparityEncoding::kNpy;
  } else if (t == "csv") {
    e.kind = DisparityEncoding::kCsv;
  } else if (t.rfind("png:", 0) == 0) {
    float s;
    if (!parse_float(t.substr(4), &s) || !(s > 0.f) || !std::isfinite(s)) {
      return Status(Code::kInvalidArgument,
                    "bad encoding '" + text + "': png:S needs a scale S > 0 (e.g. png:256)");
    }
    e.kind = DisparityEncoding::kPngScaled;
    e.scale = s;
  } else {
    return Status(Code::kInvalidArgument,
                  "unknown encoding '" + text + "' (use png:S, pfm, npy, csv or auto)");
  }
  *out = e;
  return Status::Ok();
}

std::string encoding_name(const DisparityEncoding& e) {
  switch (e.kind) {
    case DisparityEncoding::kAuto:
      return "auto";
    case DisparityEncoding::kPfm:
      return "pfm";
    case DisparityEncoding::kNpy:
      return "npy";
    case DisparityEncoding::kCsv:
      return "csv";
    case DisparityEncoding::kPngScaled: {
      std::ostringstream os;
      os << "png:" << e.scale;
      return os.str();
    }
  }
  return "unknown";
}

Status read_disparity_impl(const std::string& path, const DisparityEncoding& encoding,
                           HintMap* out);

Status read_disparity(const std::string& path, const DisparityEncoding& encoding, HintMap* out) {
  return no_throw(path, [&] { return read_disparity_impl(path, encoding, out); });
}

Status read_disparity_impl(const std::string& path, const DisparityEncoding& encoding,
                           HintMap* out) {
  switch (encoding.kind) {
    case DisparityEncoding::kAuto:
      return read_hints(path, out);
    case DisparityEncoding::kPngScaled: {
      std::string bytes;
      Status s = read_file(path, &bytes);
      if (!s.ok()) return s;
      return decode_png_scaled(bytes, path, encoding.scale, false, out);
    }
    case DisparityEncoding::kPfm:
    case DisparityEncoding::kNpy:
    case DisparityEncoding::kCsv: {
      std::string bytes;
      Status s = read_file(path, &bytes);
      if (!s.ok()) return s;
      const HintFormat f = encoding.kind == DisparityEncoding::kPfm   ? HintFormat::kPfm
                           : encoding.kind == DisparityEncoding::kNpy ? HintFormat::kNpy
                                                                      : HintFormat::kCsv;
      return decode_hints(bytes, f, path, out);
    }
  }
  return Status(Code::kInvalidArgument, "unknown encoding");
}

Status check_map_size(const std::string& what, long long rows, long long cols, Code code) {
  if (rows < 0 || cols < 0) {
    return Status(code,
                  what + ": negative size " + std::to_string(cols) + "x" + std::to_string(rows));
  }
  const std::uint64_t px = static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols);
  if (rows > 0x7fffffff || cols > 0x7fffffff || px > kMaxMapPixels) {
    return Status(code, what + ": a " + std::to_string(cols) + "x" + std::to_string(rows) +
                            " map (" + std::to_string(px) +
                            " pixels) is larger than vhx reads (at most 2^28 = " +
                            std::to_string(kMaxMapPixels) + " pixels)");
  }
  return Status::Ok();
}

}  // namespace vhx
