// vhx internal: the backend entry points behind the public dispatchers. The
// dispatcher has already validated every argument.
#pragma once

#include <cstddef>
#include <string>

#include "vhx/graph.h"
#include "vhx/linear.h"

namespace vhx {
namespace detail {

Status cpu_linear_expand(ConstHintMapView hints, HintMapView out, const LinearOptions& options,
                         ExpandStats* stats);

#if VHX_WITH_CUDA
// Host-pointer conveniences over the CUDA backend (kernels/host_api.cu).
Status cuda_graph_expand_host(ConstHintMapView hints, const ImageView* image, HintMapView out,
                              const GraphOptions& options, ExpandStats* stats);
Status cuda_linear_expand_host(ConstHintMapView hints, HintMapView out,
                               const LinearOptions& options, ExpandStats* stats);
Status cuda_runtime_status();
std::string cuda_runtime_description();
// cudaHostRegister / cudaHostUnregister (kernels/device.cu).
Status cuda_host_register(void* data, std::size_t bytes);
void cuda_host_unregister(void* data) noexcept;
#endif

}  // namespace detail
}  // namespace vhx
