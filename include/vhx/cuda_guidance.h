// vhx guidance operators on the GPU: the operators of vhx/guidance.h on
// device pointers, ordered on the caller's stream, allocating nothing and
// never synchronising. A PyTorch tensor's data_ptr() (contiguous float32) or
// a TensorRT binding is passed as is.
#pragma once

#include <cuda_runtime_api.h>

#include "vhx/guidance.h"

namespace vhx {
namespace cuda {

Status downsample_hints(ConstHintMapView in, HintMapView out, int scale, guidance::Downsample mode,
                        cudaStream_t stream);
Status gsm_modulate(const float* in, float* out, const guidance::VolumeShape& shape,
                    ConstHintMapView hints, const guidance::GsmOptions& options,
                    cudaStream_t stream);
Status hint_search_range(ConstHintMapView hints, float* out,
                         const guidance::SearchRangeOptions& options, cudaStream_t stream);
Status confidence_filter(const float* fl, const float* fr, const guidance::FeatureShape& shape,
                         ConstHintMapView hints, HintMapView filtered, HintMapView confidence,
                         const guidance::ConfidenceOptions& options, cudaStream_t stream);

}  // namespace cuda
}  // namespace vhx
