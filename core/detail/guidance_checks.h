// vhx internal: argument checks of the guidance operators, shared by the CPU
// and CUDA versions.
#pragma once

#include "vhx/guidance.h"

namespace vhx {
namespace detail {

Status check_downsample(ConstHintMapView in, HintMapView out, int scale);
Status check_gsm(const float* in, const float* out, const guidance::VolumeShape& shape,
                 ConstHintMapView hints, const guidance::GsmOptions& o);
Status check_search_range(ConstHintMapView hints, const float* out,
                          const guidance::SearchRangeOptions& o);
Status check_confidence(const float* fl, const float* fr, const guidance::FeatureShape& shape,
                        ConstHintMapView hints, HintMapView filtered, HintMapView confidence,
                        const guidance::ConfidenceOptions& o);

}  // namespace detail
}  // namespace vhx
