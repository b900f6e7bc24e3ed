// vhx internal (evaluation layer): a caption in the top-left corner of a BGR
// panel, white on black, scaled to the panel.
#pragma once

#include <string>

#include "vhx/views.h"

namespace vhx {
namespace eval {
namespace detail {

void label(Image* img, const std::string& text);

}  // namespace detail
}  // namespace eval
}  // namespace vhx
