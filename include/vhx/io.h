// vhx I/O layer: hint maps and disparities in files, images, and outputs that
// are written whole or not at all.
//
// Hint maps / disparities, chosen by file extension:
//   .pfm   float32 PFM, either endianness (negative scale = little-endian),
//          rows stored bottom-up
//   .png   16-bit PNG, KITTI convention: disparity = value / 256, 0 = none
//   .npy   NumPy float32 ('<f4' or '>f4'), C order, shape (rows, cols)
//   .csv   one hint a line: row,col,disparity (a "# vhx hints rows=R cols=C"
//          line, as vhx writes, gives the map's size)
// Images: PNG, PPM/PGM and JPEG, 8-bit grey, BGR or BGRA (through OpenCV;
// binary PPM/PGM also without it).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vhx/status.h"
#include "vhx/views.h"

namespace vhx {

enum class HintFormat { kAuto, kPfm, kPng16, kNpy, kCsv };

const char* format_name(HintFormat format);
// The largest map a reader creates: 2^28 pixels (16384 x 16384, 1 GiB of
// float32). A size stated by a file (a PFM/NPY header, a CSV "rows= cols="
// line, an image header) or given on the command line (--size) is checked
// against it, and against the bytes the file holds, before anything is
// allocated; a larger one fails with kFormatError (kInvalidArgument for an
// option) naming the size.
constexpr std::uint64_t kMaxMapPixels = std::uint64_t{1} << 28;
// Ok, or the error for a rows x cols map beyond kMaxMapPixels; `what` names
// the file or option.
Status check_map_size(const std::string& what, long long rows, long long cols,
                      Code code = Code::kFormatError);

// The format a path's extension names (case-insensitive), or kAuto if none.
HintFormat format_from_path(const std::string& path);

struct HintReadOptions {
  // The map's size for a CSV list that does not state it (0: take it from the
  // file's "# vhx hints rows=R cols=C" line, or fail).
  int rows = 0;
  int cols = 0;
};

// How files are written. Every write is atomic (a temporary file, then a
// rename): a reader, or a run that stopped, sees the old file or the whole new
// one. `sync` also flushes the file to the disk before the rename (fsync), so
// that this holds after a power loss too; without it an output written just
// before one may come back empty. A data set written on a fast machine is
// bound by that flush (vhx expand --hints-dir ... --no-fsync turns it off).
struct WriteOptions {
  bool sync = true;
};

// Reads a hint map (or a disparity map) in the format its extension names.
Status read_hints(const std::string& path, HintMap* out, const HintReadOptions& options = {});
// Writes a hint map atomically (temporary file, then rename).
Status write_hints(const std::string& path, ConstHintMapView map,
                   HintFormat format = HintFormat::kAuto, const WriteOptions& options = {});

// In-memory codecs (`name` is the file name used in error messages).
Status encode_hints(ConstHintMapView map, HintFormat format, std::string* bytes);
Status decode_hints(const std::string& bytes, HintFormat format, const std::string& name,
                    HintMap* out, const HintReadOptions& options = {});

// How a ground-truth disparity is stored: "png:S" (8- or 16-bit single
// channel PNG/PGM, disparity = value / S, 0 = invalid), "pfm", "npy" or
// "auto" (by extension; .png as KITTI's png:256).
struct DisparityEncoding {
  enum Kind { kAuto, kPngScaled, kPfm, kNpy, kCsv } kind = kAuto;
  float scale = 256.f;  // for kPngScaled
};
Status parse_encoding(const std::string& text, DisparityEncoding* out);
std::string encoding_name(const DisparityEncoding& e);
Status read_disparity(const std::string& path, const DisparityEncoding& encoding, HintMap* out);

// Images. Colour images come back in the file's channel order as OpenCV gives
// it (BGR / BGRA); grey+alpha becomes grey; 16-bit images are refused.
Status read_image(const std::string& path, Image* out);
// Writes PNG (needs OpenCV) or binary PPM/PGM, by extension, atomically.
Status write_image(const std::string& path, const Image& image);
Status encode_image(const Image& image, const std::string& extension, std::string* bytes);

// True when this build reads and writes PNG/JPEG (it was built with OpenCV).
bool io_has_opencv();

// ---- files -------------------------------------------------------------------------

Status read_file(const std::string& path, std::string* bytes);
// Writes `bytes` to a temporary file beside `path`, then renames it over
// `path`: readers see the old file or the whole new one, never a part.
Status write_file_atomic(const std::string& path, const std::string& bytes,
                         const WriteOptions& options = {});

// Several outputs of one command: staged in memory, then written together by
// commit(). commit() writes every file to a temporary name first and renames
// them only when all were written, so a failure leaves no output behind.
class OutputSet {
 public:
  void stage(const std::string& path, std::string bytes);
  // Refuses (kInvalidArgument) an output that is one of `inputs` or that two
  // outputs share.
  Status check_against(const std::vector<std::string>& inputs) const;
  Status commit(const WriteOptions& options = {});
  bool empty() const { return files_.empty(); }

 private:
  std::vector<std::pair<std::string, std::string>> files_;
};

// True when the two paths name the same file (existing or not).
bool same_file(const std::string& a, const std::string& b);

}  // namespace vhx
