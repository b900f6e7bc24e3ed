// Host-pointer conveniences over the CUDA backend: stage through pinned
// memory, expand on the caller's (or the workspace's own non-blocking)
// stream, copy back.
#include <cuda_runtime_api.h>

#include <cstring>
#include <memory>
#include <vector>

#include "detail/backends.h"
#include "detail/thread_slot.h"
#include "detail/validate.h"
#include "kernels/workspace_impl.h"
#include "vhx/cuda.h"

namespace vhx {
namespace cuda {

namespace {

// Whether a view's bytes (rows of `row` bytes) are one packed block ([data,
// data + bytes): rows at their width, frames one after another) in
// page-locked host memory (cudaHostAlloc or cudaHostRegister, e.g.
// vhx::PinnedHostMemory), which the stream can copy directly. Both ends are
// checked; a range that starts and ends in pinned memory but crosses
// pageable memory between (two registrations with a gap) is still copied
// correctly, as cudaMemcpyAsync stages pageable memory itself.
template <class View>
bool packed_and_pinned(const View& v, std::size_t row) {
  if (v.data == nullptr || v.pitch != row || row == 0 || v.rows == 0 || v.frames == 0) return false;
  if (v.frames > 1 && v.frame_stride != 0 && v.frame_stride != v.pitch * v.rows) return false;
  const std::size_t bytes = row * v.rows * v.frames;
  const char* first = reinterpret_cast<const char*>(v.data);
  for (const char* p : {first, first + bytes - 1}) {
    cudaPointerAttributes a{};
    if (cudaPointerGetAttributes(&a, p) != cudaSuccess || a.type != cudaMemoryTypeHost) {
      return false;
    }
  }
  return true;
}

// Copies a host view (a map stack or an image stack, rows of `row` bytes) to
// `dev` as packed rows on the stream: straight from pinned memory, or packed
// into the pinned staging buffer first.
template <class View>
Status upload(const View& v, std::size_t row, detail::PinnedBuffer& staging, const char* what,
              void* dev, cudaStream_t stream) {
  const std::size_t bytes = row * v.rows * v.frames;
  if (bytes == 0) return Status::Ok();
  const void* src = v.data;
  if (!packed_and_pinned(v, row)) {
    VHX_TRY(staging.ensure(bytes, what));
    char* pinned = staging.as<char>();
    for (int f = 0; f < v.frames; ++f) {
      for (int r = 0; r < v.rows; ++r) {
        std::memcpy(pinned + (static_cast<std::size_t>(f) * v.rows + r) * row, v.row(f, r), row);
      }
    }
    src = pinned;
  }
  VHX_CUDA_TRY(cudaMemcpyAsync(dev, src, bytes, cudaMemcpyHostToDevice, stream));
  return Status::Ok();
}

Status upload_map(Workspace::Impl& w, ConstHintMapView h, float** dev, cudaStream_t stream) {
  const std::size_t row = static_cast<std::size_t>(h.cols) * sizeof(float);
  const std::size_t bytes = row * h.rows * h.frames;
  VHX_TRY(w.dev_in.ensure(bytes, "the device copy of the hints"));
  VHX_TRY(w.dev_out.ensure(bytes, "the device copy of the output"));
  *dev = w.dev_in.as<float>();
  return upload(h, row, w.host_map, "the pinned staging buffer for hint maps", w.dev_in.as<void>(),
                stream);
}

Status upload_image(Workspace::Impl& w, const ImageView& img, ImageView* dev, cudaStream_t stream) {
  const std::size_t row = static_cast<std::size_t>(img.cols) * img.channels;
  VHX_TRY(w.dev_img.ensure(row * img.rows * img.frames, "the device copy of the image"));
  *dev =
      ImageView{w.dev_img.as<std::uint8_t>(), img.rows, img.cols, img.channels, row, img.frames, 0};
  return upload(img, row, w.host_img, "the pinned staging buffer for images", w.dev_img.as<void>(),
                stream);
}

// Copies the device output back (straight into pinned memory, or through
// the pinned staging buffer) and waits.
Status download_map(Workspace::Impl& w, HintMapView out, cudaStream_t stream) {
  const std::size_t row = static_cast<std::size_t>(out.cols) * sizeof(float);
  const std::size_t bytes = row * out.rows * out.frames;
  if (bytes == 0) {
    VHX_CUDA_TRY(cudaStreamSynchronize(stream));
    return Status::Ok();
  }
  if (packed_and_pinned(out, row)) {
    VHX_CUDA_TRY(
        cudaMemcpyAsync(out.data, w.dev_out.as<void>(), bytes, cudaMemcpyDeviceToHost, stream));
    VHX_CUDA_TRY(cudaStreamSynchronize(stream));
    return Status::Ok();
  }
  VHX_TRY(w.host_map.ensure(bytes, "the pinned staging buffer for hint maps"));
  VHX_CUDA_TRY(cudaMemcpyAsync(w.host_map.as<void>(), w.dev_out.as<void>(), bytes,
                               cudaMemcpyDeviceToHost, stream));
  VHX_CUDA_TRY(cudaStreamSynchronize(stream));
  const char* pinned = w.host_map.as<const char>();
  for (int f = 0; f < out.frames; ++f) {
    for (int r = 0; r < out.rows; ++r) {
      std::memcpy(out.row(f, r), pinned + (static_cast<std::size_t>(f) * out.rows + r) * row, row);
    }
  }
  return Status::Ok();
}

HintMapView packed(float* data, ConstHintMapView like) {
  return HintMapView{data,        like.rows,
                     like.cols,   static_cast<std::size_t>(like.cols) * sizeof(float),
                     like.frames, 0};
}

}  // namespace

Status graph_expand_host(Workspace& ws, ConstHintMapView hints, const ImageView* image,
                         HintMapView out, const GraphOptions& options, ExpandStats* stats,
                         cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  VHX_TRY(detail::check_graph_call(hints, image, out, options));
  Workspace::Impl& w = *ws.impl();
  VHX_TRY(w.bind_device());
  if (stream == nullptr) VHX_TRY(w.stream(&stream));
  float* d_in = nullptr;
  VHX_TRY(upload_map(w, hints, &d_in, stream));
  ImageView d_img;
  if (image != nullptr) VHX_TRY(upload_image(w, *image, &d_img, stream));
  const ConstHintMapView din = packed(d_in, hints);
  const HintMapView dout = packed(w.dev_out.as<float>(), hints);
  for (int attempt = 0; attempt < 2; ++attempt) {
    // Out of place: frames that fit are expanded even when others overflow,
    // so a retry must start from the staged input again.
    VHX_TRY(graph_expand(ws, din, image ? &d_img : nullptr, dout, options, stream));
    VHX_CUDA_TRY(cudaStreamSynchronize(stream));
    Status r = outcome_status(ws.graph_outcome());
    if (r.ok()) break;
    if (r.code() != Code::kCapacityExceeded || r.needed() > options.max_edges || attempt == 1)
      return r;
    VHX_TRY(w.ensure(din, r.needed(), RankMode::kKey, nullptr, stream));
  }
  VHX_TRY(download_map(w, out, stream));
  if (stats != nullptr) *stats = ws.graph_outcome().total;
  return Status::Ok();
}

Status linear_expand_host(Workspace& ws, ConstHintMapView hints, HintMapView out,
                          const LinearOptions& options, ExpandStats* stats, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  VHX_TRY(detail::check_linear_call(hints, out, options));
  Workspace::Impl& w = *ws.impl();
  VHX_TRY(w.bind_device());
  if (stream == nullptr) VHX_TRY(w.stream(&stream));
  float* d_in = nullptr;
  VHX_TRY(upload_map(w, hints, &d_in, stream));
  VHX_TRY(linear_expand(ws, packed(d_in, hints), packed(w.dev_out.as<float>(), hints), options,
                        stream));
  VHX_TRY(download_map(w, out, stream));
  if (stats != nullptr) *stats = ws.linear_outcome().total;
  return Status::Ok();
}

namespace {

// A host thread's workspaces, one per device ordinal, made as they are asked
// for.
struct ThreadWorkspaces {
  std::vector<std::unique_ptr<Workspace>> per_device;
};

}  // namespace

Workspace* thread_workspace() noexcept {
  // One per host thread and device: a workspace belongs to one device, and
  // threads never share one. On a thread key, not a thread_local
  // (detail::ThreadSlot says why).
  static detail::ThreadSlot<ThreadWorkspaces> slot;
  ThreadWorkspaces* mine = slot.get();
  if (mine == nullptr) return nullptr;
  int device = 0;
  if (cudaGetDevice(&device) != cudaSuccess || device < 0) device = 0;
  try {
    const std::size_t d = static_cast<std::size_t>(device);
    if (mine->per_device.size() <= d) mine->per_device.resize(d + 1);
    std::unique_ptr<Workspace>& ws = mine->per_device[d];
    if (!ws) ws = std::make_unique<Workspace>();
    return ws.get();
  } catch (...) {
    return nullptr;
  }
}

}  // namespace cuda

namespace detail {

namespace {

Status no_thread_workspace() {
  return Status(Code::kOutOfMemory, "out of host memory for the thread's CUDA workspace");
}

}  // namespace

Status cuda_graph_expand_host(ConstHintMapView hints, const ImageView* image, HintMapView out,
                              const GraphOptions& options, ExpandStats* stats) {
  ErrorStateGuard guard;
  VHX_TRY(cuda_runtime_status());
  cuda::Workspace* ws = cuda::thread_workspace();
  if (ws == nullptr) return no_thread_workspace();
  return cuda::graph_expand_host(*ws, hints, image, out, options, stats);
}

Status cuda_linear_expand_host(ConstHintMapView hints, HintMapView out,
                               const LinearOptions& options, ExpandStats* stats) {
  ErrorStateGuard guard;
  VHX_TRY(cuda_runtime_status());
  cuda::Workspace* ws = cuda::thread_workspace();
  if (ws == nullptr) return no_thread_workspace();
  return cuda::linear_expand_host(*ws, hints, out, options, stats);
}

}  // namespace detail
}  // namespace vhx
