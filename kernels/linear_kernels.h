// The fused Lin 3D kernels (kernels/linear_expand.cu), chosen by the tiling
// when each tile size divides the next and the outer tile fits in shared
// memory:
//  - fused_warp, a warp per 16 x 16 outer tile, for tilings of 8s and 16s
//    that end in 16 (the default {8, 16}), one frame or a batch;
//  - fused_small, a thread per pixel of an outer tile of at most 32, when
//    the call's outer tiles are few (up to 32 a multiprocessor);
//  - fused_passes, a warp per outer tile walking its lines, otherwise.
// All give the CPU's bits.
#pragma once

namespace vhx {
namespace detail {

// For the tests and benchmarks: whether tilings of 8s and 16s run
// fused_warp (true, the default) or the kernels above it would otherwise
// take.
void set_linear_warp_tiles(bool on) noexcept;

}  // namespace detail
}  // namespace vhx
