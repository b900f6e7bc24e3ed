// The staged graph pipeline's two tails (kernels/graph_expand.cu), chosen
// by the call's pixels:
//  - per pixel, up to kEdgeTailPixels: scatter_nodes sets every owner idle
//    and finalize makes one pass over every pixel (36 bytes of traffic a
//    pixel, one launch fewer);
//  - along the edges, above: segment_counts writes the sanitised output
//    (and the segments' hint words, which scatter_nodes reads instead of
//    every value), clear_owners and resolve_owners touch only the pixels
//    the edges cross (by pixels where the edges' steps outnumber a quarter
//    of the pixels): about 12 bytes a pixel on sparse frames.
// Both give the same bits. Measured on an H100 (bench/README.md,
// twenty-seventh session): the edge tail (with segment_counts' hint words)
// took a 256-frame batch of VIO-like KITTI frames from 2343 to 1357 us and
// made single frames 3-6 us slower (its extra launch), so it starts at
// about two KITTI frames.
#pragma once

#include <cstdint>

namespace vhx {
namespace detail {

inline constexpr std::uint64_t kEdgeTailPixels = std::uint64_t{1} << 20;

// For the tests: the staged pipeline takes the edge tail above `pixels`
// (kEdgeTailPixels by default; 0: always; UINT64_MAX: never).
void set_edge_tail_pixels(std::uint64_t pixels) noexcept;

// Batches of at least max(kFrameBlocksMin, the device's multiprocessors)
// frames (RankMode::kKey, not kStaged, frames of 64 pixels or more) run a
// block a frame (kernels/graph_expand.cu, "batches: a block a frame");
// smaller ones the staged pipeline, whose launches spread a few frames over
// every multiprocessor. Measured on an H100 (bench/README.md,
// twenty-eighth session): a block a frame took about 560 us for 16 to 64
// VIO-like KITTI frames (a block's own time) and 1015 us for 256, against
// the staged pipeline's 163, 407 and 1375 us.
inline constexpr std::uint64_t kFrameBlocksMin = 32;
inline constexpr std::uint64_t kFrameBlocksAuto = 0;

// For the tests: batches of at least `frames` frames run a block a frame
// (kFrameBlocksAuto, the default: the rule above; 2: every batch;
// UINT64_MAX: none).
void set_frame_blocks_min(std::uint64_t frames) noexcept;

}  // namespace detail
}  // namespace vhx
