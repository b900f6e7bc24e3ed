// vhx guided stereo matching on the GPU: the matcher of vhx/stereo.h on
// device memory, ordered on the caller's stream, with the conventions of
// vhx/cuda.h: a plan sizes the scratch (no allocation), the caller owns the
// scratch, nothing is kept in it between calls, and the call's outcome is
// written by the stream into memory the caller provides. Bit for bit equal
// to the CPU reference.
//
// The outcome (kind 3): per frame, stats.nodes = pixels whose costs a hint
// changed, stats.filled = pixels with a disparity after the left-right check.
#pragma once

#include <cuda_runtime_api.h>

#include "vhx/cuda.h"
#include "vhx/stereo.h"

namespace vhx {
namespace cuda {

struct StereoShape {
  int rows = 0;
  int cols = 0;
  int frames = 1;
  int max_disparity = 128;  // the largest D a call may use
};

class StereoPlan {
 public:
  // Validates and sizes (census codes, the cost volume, the path sums).
  static Status create(const StereoShape& shape, StereoPlan* plan);
  const StereoShape& shape() const { return shape_; }
  std::size_t scratch_bytes() const { return bytes_; }

 private:
  StereoShape shape_;
  std::size_t bytes_ = 0;
};

// left/right: 8-bit grey device images; hints: nullptr or a device hint map
// of the same shape (for example the output of graph_expand on the same
// stream); disparity: float device output. outcome: nullptr, or
// outcome_bytes(frames) bytes of device or pinned host memory.
Status stereo_match(const StereoPlan& plan, Scratch scratch, const ImageView& left,
                    const ImageView& right, const ConstHintMapView* hints, HintMapView disparity,
                    const StereoOptions& options, Outcome* outcome, cudaStream_t stream);

}  // namespace cuda
}  // namespace vhx
