// vhx: expansion of sparse stereo hints (WACV 2023). The umbrella header of
// the core library (target vhx::vhx): it needs nothing else to link. The I/O
// layer is vhx/io.h and vhx/viz.h (target vhx::io), the CUDA API vhx/cuda.h
// and vhx/cuda_guidance.h, the evaluation layer vhx/eval.h, cv::Mat
// conveniences vhx/opencv.h.
#pragma once

#include "vhx/backend.h"
#include "vhx/config.h"
#include "vhx/graph.h"
#include "vhx/guidance.h"
#include "vhx/linear.h"
#include "vhx/stats.h"
#include "vhx/status.h"
#include "vhx/views.h"
