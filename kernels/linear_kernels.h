// The fused Lin 3D kernels (kernels/linear_expand.cu), chosen by the tiling
// when each tile size divides the next and the outer tile fits in shared
// memory:
//  - fused_small, a thread per pixel of an outer tile of at most 32, when
//    the call's outer tiles are few (up to 32 a multiprocessor: one or two
//    KITTI frames);
//  - otherwise fused_warp, a warp per 16 x 16 outer tile with its pixels in
//    registers, for tilings of 8s and 16s that end in 16 (the default
//    {8, 16}),
//  - and fused_passes, a warp per outer tile walking its lines, for the
//    others.
// All give the CPU's bits.
#pragma once

namespace vhx {
namespace detail {

// For the tests and benchmarks: whether tilings of 8s and 16s run
// fused_warp (true, the default) or fused_passes.
void set_linear_warp_tiles(bool on) noexcept;

}  // namespace detail
}  // namespace vhx
