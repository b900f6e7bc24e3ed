// vhx internal: what a CUDA workspace holds.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/cuda_util.h"
#include "kernels/scratch.h"
#include "vhx/cuda.h"

namespace vhx {
namespace cuda {

struct Workspace::Impl {
  int device = -1;
  Plan plan;
  detail::DeviceBuffer scratch;
  // The outcome of the last graph call and of the last linear call, in mapped
  // pinned memory: the stream writes them, the host reads them after its own
  // synchronisation, without a copy.
  detail::PinnedBuffer graph_oc;
  detail::PinnedBuffer linear_oc;
  GraphPipeline pipeline = GraphPipeline::kFused;
  int last_kind = 0;                  // 1: the last call was a graph expansion, 2: linear
  cudaStream_t own_stream = nullptr;  // the host conveniences' default stream
  // Host conveniences: pinned staging on the host, packed copies on the device.
  detail::PinnedBuffer host_map;
  detail::PinnedBuffer host_img;
  detail::DeviceBuffer dev_in;
  detail::DeviceBuffer dev_out;
  detail::DeviceBuffer dev_img;

  ~Impl();
  Status bind_device();
  Status stream(cudaStream_t* s);  // the own stream, created on first use
  // Makes the plan cover a call (growing it outside capture): pixels, frames,
  // edges, rank mode, Lin 3D tiling (nullptr: none).
  Status ensure(ConstHintMapView hints, std::uint64_t edges, RankMode mode,
                const std::vector<int>* tiles, cudaStream_t stream);
  Status replan(const PlanShape& shape, cudaStream_t stream);
  Scratch view() const { return Scratch{scratch.as<void>(), scratch.bytes()}; }
  std::size_t bytes() const;
};

}  // namespace cuda
}  // namespace vhx
