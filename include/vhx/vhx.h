// vhx: expansion of sparse stereo hints (WACV 2023). The umbrella header of
// the core library and its I/O layer. The CUDA API is in vhx/cuda.h and
// vhx/cuda_guidance.h, the evaluation layer in vhx/eval.h, cv::Mat
// conveniences in vhx/opencv.h.
#pragma once

#include "vhx/backend.h"
#include "vhx/config.h"
#include "vhx/graph.h"
#include "vhx/guidance.h"
#include "vhx/io.h"
#include "vhx/linear.h"
#include "vhx/stats.h"
#include "vhx/status.h"
#include "vhx/views.h"
#include "vhx/viz.h"
