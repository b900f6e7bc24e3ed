// vhx internal: the argument checks of stereo_match, one sequence for every
// backend, and the GSM table both backends read.
#pragma once

#include <cstdint>
#include <vector>

#include "vhx/stereo.h"

namespace vhx {
namespace detail {

Status check_stereo_call(const ImageView& left, const ImageView& right,
                         const ConstHintMapView* hints, HintMapView disparity,
                         const StereoOptions& options);

// table[i] = llround(64 exp(-(i/4)^2 / (2 c^2))), i = 0 .. 1023, in double.
std::vector<int> gsm_table(float c);

// The guided cost volume of frame f, [y][x][d] (for the matcher and tests).
Status cpu_stereo_costs(const ImageView& left, const ImageView& right,
                        const ConstHintMapView* hints, const StereoOptions& options, int f,
                        std::vector<std::uint8_t>* cost, std::uint64_t* guided = nullptr);
Status cpu_stereo_match(const ImageView& left, const ImageView& right,
                        const ConstHintMapView* hints, HintMapView disparity,
                        const StereoOptions& options, StereoStats* stats);
#if VHX_WITH_CUDA
Status cuda_stereo_match_host(const ImageView& left, const ImageView& right,
                              const ConstHintMapView* hints, HintMapView disparity,
                              const StereoOptions& options, StereoStats* stats);
#endif

}  // namespace detail
}  // namespace vhx
