// vhx: non-owning views over caller-owned buffers (host or device memory), and
// small owning containers for host code.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>
#include <vector>

namespace vhx {

// A stack of `frames` single-channel float32 maps, each `rows x cols`, rows
// `pitch` bytes apart and frames `frame_stride` bytes apart (0 means
// rows * pitch, i.e. frames stacked without a gap). A pixel holds a hint when
// its value is finite and > 0; everything else reads as "no hint".
template <class T>
struct PlaneView {
  T* data = nullptr;
  int rows = 0;
  int cols = 0;
  std::size_t pitch = 0;  // bytes between the starts of two rows
  int frames = 1;
  std::size_t frame_stride = 0;  // bytes between the starts of two frames; 0: rows * pitch

  std::size_t stride() const {
    return frame_stride != 0 ? frame_stride : static_cast<std::size_t>(rows) * pitch;
  }
  T* row(int frame, int r) const {
    using Byte = typename std::conditional<std::is_const<T>::value, const unsigned char,
                                           unsigned char>::type;
    return reinterpret_cast<T*>(reinterpret_cast<Byte*>(data) + frame * stride() +
                                static_cast<std::size_t>(r) * pitch);
  }
  T* row(int r) const { return row(0, r); }
  // One frame of the stack, as a view of its own.
  PlaneView frame(int f) const {
    PlaneView v = *this;
    v.data = row(f, 0);
    v.frames = 1;
    v.frame_stride = 0;
    return v;
  }
  // A mutable view is also a const one.
  template <class U = T, class = typename std::enable_if<!std::is_const<U>::value>::type>
  operator PlaneView<const U>() const {  // NOLINT(google-explicit-constructor)
    return PlaneView<const U>{data, rows, cols, pitch, frames, frame_stride};
  }
};

using HintMapView = PlaneView<float>;
using ConstHintMapView = PlaneView<const float>;

// An 8-bit image aligned with a hint map: 1 (grey), 3 (BGR or RGB) or 4
// (BGRA/RGBA; the fourth channel is ignored) interleaved channels.
struct ImageView {
  const std::uint8_t* data = nullptr;
  int rows = 0;
  int cols = 0;
  int channels = 3;
  std::size_t pitch = 0;  // bytes between the starts of two rows
  int frames = 1;
  std::size_t frame_stride = 0;  // 0: rows * pitch

  std::size_t stride() const {
    return frame_stride != 0 ? frame_stride : static_cast<std::size_t>(rows) * pitch;
  }
  const std::uint8_t* row(int frame, int r) const {
    return data + frame * stride() + static_cast<std::size_t>(r) * pitch;
  }
  ImageView frame(int f) const {
    ImageView v = *this;
    v.data = row(f, 0);
    v.frames = 1;
    v.frame_stride = 0;
    return v;
  }
};

// An owning float32 map in host memory, rows packed (pitch = cols * 4).
class HintMap {
 public:
  HintMap() = default;
  HintMap(int rows, int cols, float fill = 0.f)
      : rows_(rows), cols_(cols), data_(static_cast<std::size_t>(rows) * cols, fill) {}

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  bool empty() const { return data_.empty(); }
  float& at(int r, int c) { return data_[static_cast<std::size_t>(r) * cols_ + c]; }
  float at(int r, int c) const { return data_[static_cast<std::size_t>(r) * cols_ + c]; }
  float* data() { return data_.data(); }
  const float* data() const { return data_.data(); }
  std::vector<float>& values() { return data_; }
  const std::vector<float>& values() const { return data_; }

  HintMapView view() {
    return HintMapView{data_.data(), rows_, cols_, static_cast<std::size_t>(cols_) * sizeof(float)};
  }
  ConstHintMapView view() const {
    return ConstHintMapView{data_.data(), rows_, cols_,
                            static_cast<std::size_t>(cols_) * sizeof(float)};
  }

 private:
  int rows_ = 0;
  int cols_ = 0;
  std::vector<float> data_;
};

// An owning 8-bit interleaved image in host memory, rows packed.
class Image {
 public:
  Image() = default;
  Image(int rows, int cols, int channels, std::uint8_t fill = 0)
      : rows_(rows),
        cols_(cols),
        channels_(channels),
        data_(static_cast<std::size_t>(rows) * cols * channels, fill) {}

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  int channels() const { return channels_; }
  bool empty() const { return data_.empty(); }
  std::uint8_t* data() { return data_.data(); }
  const std::uint8_t* data() const { return data_.data(); }
  std::uint8_t* px(int r, int c) {
    return data_.data() + (static_cast<std::size_t>(r) * cols_ + c) * channels_;
  }
  const std::uint8_t* px(int r, int c) const {
    return data_.data() + (static_cast<std::size_t>(r) * cols_ + c) * channels_;
  }
  ImageView view() const {
    return ImageView{data_.data(), rows_, cols_, channels_,
                     static_cast<std::size_t>(cols_) * channels_};
  }
  // Takes `pixels` (rows * cols * channels bytes, interleaved, rows packed)
  // as the image's own buffer, without a copy. Returns false, and changes
  // neither the image nor `pixels`, when the sizes do not match.
  bool adopt(int rows, int cols, int channels, std::vector<std::uint8_t>&& pixels) {
    if (rows < 0 || cols < 0 || channels < 0 ||
        pixels.size() != static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols) *
                             static_cast<std::size_t>(channels)) {
      return false;
    }
    rows_ = rows;
    cols_ = cols;
    channels_ = channels;
    data_ = std::move(pixels);
    return true;
  }

 private:
  int rows_ = 0;
  int cols_ = 0;
  int channels_ = 0;
  std::vector<std::uint8_t> data_;
};

}  // namespace vhx
