// Host-pointer conveniences over the CUDA backend: copy in, expand, copy out.
#include <cuda_runtime_api.h>

#include "detail/backends.h"
#include "detail/validate.h"
#include "kernels/workspace_impl.h"
#include "vhx/cuda.h"

namespace vhx {
namespace cuda {

namespace {

// Copies a host map stack into packed device memory (and back).
Status upload_map(ConstHintMapView h, float* d, cudaStream_t stream) {
  const std::size_t row = static_cast<std::size_t>(h.cols) * sizeof(float);
  for (int f = 0; f < h.frames; ++f) {
    VHX_CUDA_TRY(cudaMemcpy2DAsync(d + static_cast<std::size_t>(f) * h.rows * h.cols, row,
                                   h.row(f, 0), h.pitch, row, h.rows, cudaMemcpyHostToDevice,
                                   stream));
  }
  return Status::Ok();
}

Status download_map(const float* d, HintMapView h, cudaStream_t stream) {
  const std::size_t row = static_cast<std::size_t>(h.cols) * sizeof(float);
  for (int f = 0; f < h.frames; ++f) {
    VHX_CUDA_TRY(cudaMemcpy2DAsync(h.row(f, 0), h.pitch,
                                   d + static_cast<std::size_t>(f) * h.rows * h.cols, row, row,
                                   h.rows, cudaMemcpyDeviceToHost, stream));
  }
  return Status::Ok();
}

// Stages the hints (and image) on the device; `dev` views the staged map.
Status stage(Workspace::Impl& w, ConstHintMapView hints, const ImageView* image, HintMapView* dev,
             ImageView* dev_img, cudaStream_t stream) {
  const std::size_t n = static_cast<std::size_t>(hints.frames) * hints.rows * hints.cols;
  Status s = w.stage_map.ensure(n * sizeof(float), "stage_map");
  if (!s.ok()) return s;
  *dev = HintMapView{w.stage_map.as<float>(),
                     hints.rows,
                     hints.cols,
                     static_cast<std::size_t>(hints.cols) * sizeof(float),
                     hints.frames,
                     0};
  if (n > 0) {
    s = upload_map(hints, dev->data, stream);
    if (!s.ok()) return s;
  }
  if (image != nullptr) {
    const std::size_t row = static_cast<std::size_t>(image->cols) * image->channels;
    s = w.stage_img.ensure(row * image->rows * image->frames, "stage_img");
    if (!s.ok()) return s;
    *dev_img = ImageView{w.stage_img.as<std::uint8_t>(),
                         image->rows,
                         image->cols,
                         image->channels,
                         row,
                         image->frames,
                         0};
    for (int f = 0; f < image->frames && row > 0 && image->rows > 0; ++f) {
      VHX_CUDA_TRY(cudaMemcpy2DAsync(w.stage_img.as<std::uint8_t>() + row * image->rows * f, row,
                                     image->row(f, 0), image->pitch, row, image->rows,
                                     cudaMemcpyHostToDevice, stream));
    }
  }
  return Status::Ok();
}

}  // namespace

Status graph_expand_host(Workspace& ws, ConstHintMapView hints, const ImageView* image,
                         HintMapView out, const GraphOptions& options, ExpandStats* stats,
                         cudaStream_t stream) {
  Status s = detail::check_graph_call(hints, image, out, options);
  if (!s.ok()) return s;
  Workspace::Impl& w = *ws.impl();
  s = w.bind_device();
  if (!s.ok()) return s;
  HintMapView dev;
  ImageView dev_img;
  s = stage(w, hints, image, &dev, &dev_img, stream);
  if (!s.ok()) return s;
  for (int attempt = 0; attempt < 2; ++attempt) {
    // In place on the staged copy: on overflow nothing is written, so a retry
    // starts from the same hints.
    s = graph_expand(ws, dev, image ? &dev_img : nullptr, dev, options, stream);
    if (!s.ok()) return s;
    VHX_CUDA_TRY(cudaStreamSynchronize(stream));
    s = ws.result();
    if (s.ok()) break;
    if (s.code() != Code::kCapacityExceeded || s.needed() > options.max_edges || attempt == 1)
      return s;
    s = w.ensure_edges(s.needed());
    if (!s.ok()) return s;
  }
  s = download_map(dev.data, out, stream);
  if (!s.ok()) return s;
  VHX_CUDA_TRY(cudaStreamSynchronize(stream));
  if (stats != nullptr) *stats = ws.stats();
  return Status::Ok();
}

Status linear_expand_host(Workspace& ws, ConstHintMapView hints, HintMapView out,
                          const LinearOptions& options, ExpandStats* stats, cudaStream_t stream) {
  Status s = detail::check_linear_call(hints, out, options);
  if (!s.ok()) return s;
  Workspace::Impl& w = *ws.impl();
  s = w.bind_device();
  if (!s.ok()) return s;
  HintMapView dev;
  ImageView unused;
  s = stage(w, hints, nullptr, &dev, &unused, stream);
  if (!s.ok()) return s;
  s = linear_expand(ws, dev, dev, options, stream);
  if (!s.ok()) return s;
  s = download_map(dev.data, out, stream);
  if (!s.ok()) return s;
  VHX_CUDA_TRY(cudaStreamSynchronize(stream));
  if (stats != nullptr) *stats = ws.stats();
  return Status::Ok();
}

}  // namespace cuda

namespace detail {

namespace {
// The workspace behind vhx::graph_expand(..., Backend::kCuda): one per thread,
// kept so that repeated calls do not allocate.
cuda::Workspace& thread_workspace() {
  thread_local cuda::Workspace ws;
  return ws;
}
}  // namespace

Status cuda_graph_expand_host(ConstHintMapView hints, const ImageView* image, HintMapView out,
                              const GraphOptions& options, ExpandStats* stats) {
  Status s = cuda_runtime_status();
  if (!s.ok()) return s;
  return cuda::graph_expand_host(thread_workspace(), hints, image, out, options, stats);
}

Status cuda_linear_expand_host(ConstHintMapView hints, HintMapView out,
                               const LinearOptions& options, ExpandStats* stats) {
  Status s = cuda_runtime_status();
  if (!s.ok()) return s;
  return cuda::linear_expand_host(thread_workspace(), hints, out, options, stats);
}

}  // namespace detail
}  // namespace vhx
