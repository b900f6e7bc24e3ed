// Plans, caller scratch and outcomes: sizing without allocating, carving a
// caller's memory, and the outcome that each call leaves for the caller.
#include <cuda_runtime_api.h>

#include <limits>
#include <string>

#include "detail/validate.h"
#include "kernels/cuda_util.h"
#include "kernels/scratch.h"
#include "vhx/cuda.h"

namespace vhx {
namespace detail {

namespace {

std::uintptr_t align_up(std::uintptr_t v) {
  return (v + (kScratchAlign - 1)) & ~static_cast<std::uintptr_t>(kScratchAlign - 1);
}

// Hands out aligned pieces from `at` on.
struct Cutter {
  std::uintptr_t at;
  template <class T>
  T* take(std::uint64_t bytes) {
    at = align_up(at);
    T* p = reinterpret_cast<T*>(at);
    at += static_cast<std::uintptr_t>(bytes);
    return p;
  }
};

}  // namespace

std::uint64_t linear_slots(int rows, int cols, int frames, const std::vector<int>& tiles) {
  if (rows <= 0 || cols <= 0 || frames <= 0) return 0;
  auto per = [&](int t) {
    const std::uint64_t ty = (static_cast<std::uint64_t>(rows) + t - 1) / t;
    const std::uint64_t tx = (static_cast<std::uint64_t>(cols) + t - 1) / t;
    return ty * tx * static_cast<std::uint64_t>(frames);
  };
  if (tiles.empty()) return per(32);
  std::uint64_t n = 0;
  for (int t : tiles) n += per(t < 1 ? 1 : t);
  return n;
}

std::size_t layout_scratch(const cuda::Plan& plan, std::uintptr_t base, ScratchCarve* out) {
  ScratchCarve c;
  const cuda::PlanShape& s = plan.shape();
  const std::uint64_t P = plan.pixels();
  const std::uint64_t E = s.graph ? s.edge_capacity : 0;
  Cutter cut{base};
  c.outcome = cut.take<cuda::Outcome>(cuda::outcome_bytes(s.frames));
  c.usable = cut.take<unsigned long long>(8);
  if (s.graph) {
    c.pos = cut.take<unsigned>(4 * (P + 1));
    c.node_pix = cut.take<unsigned>(4 * P);
    c.node_d = cut.take<float>(4 * P);
    c.node_rgb = cut.take<unsigned>(4 * P);
    c.cnt = cut.take<unsigned>(4 * P);
    c.eoff = cut.take<unsigned long long>(8 * (P + 1));
    c.owner = cut.take<unsigned long long>(8 * P);
    c.scan_bytes = plan.sizes().scan_temp;
    c.scan_temp = cut.take<void>(c.scan_bytes);
    c.edges = cut.take<uint2>(8 * E);
    c.fused.blk_nodes = cut.take<unsigned>(4 * kMaxFusedBlocks);
    c.fused.blk_edges = cut.take<unsigned long long>(8 * kMaxFusedBlocks);
    c.fused.filled = cut.take<unsigned long long>(8);
    c.fused.ticket = cut.take<unsigned>(4);
    c.fused.claim = cut.take<unsigned long long>(8);
    if (s.rank_mode == cuda::RankMode::kSort) {
      c.keys = cut.take<unsigned long long>(8 * E);
      c.sort_bytes = plan.sizes().sort_temp;
      c.sort_temp = cut.take<void>(c.sort_bytes);
    }
  }
  if (s.linear) c.slots = cut.take<uint2>(8 * plan.tile_slots());
  if (out != nullptr) *out = c;
  return static_cast<std::size_t>(align_up(cut.at) - base);
}

Status carve_scratch(const cuda::Plan& plan, cuda::Scratch scratch, ScratchCarve* out) {
  if (plan.scratch_bytes() == 0) {
    return invalid("the plan is empty: make it with vhx::cuda::Plan::create()");
  }
  if (scratch.data == nullptr) return invalid("scratch: null pointer");
  if (scratch.bytes < plan.scratch_bytes()) {
    return invalid("scratch: " + std::to_string(scratch.bytes) +
                   " bytes given but the plan needs " + std::to_string(plan.scratch_bytes()) +
                   " (Plan::scratch_bytes())");
  }
  const std::uintptr_t base = align_up(reinterpret_cast<std::uintptr_t>(scratch.data));
  layout_scratch(plan, base, out);
  return Status::Ok();
}

Status check_outcome_pointer(const void* outcome) {
  if (outcome == nullptr) return Status::Ok();
  if (reinterpret_cast<std::uintptr_t>(outcome) % alignof(cuda::Outcome) != 0) {
    return invalid("outcome: the pointer is not 8-byte aligned");
  }
  cudaPointerAttributes a{};
  const cudaError_t e = cudaPointerGetAttributes(&a, outcome);
  if (e != cudaSuccess) return cuda_error(e, "cudaPointerGetAttributes(outcome)");
  if (a.type == cudaMemoryTypeUnregistered) {
    return invalid(
        "outcome: pageable host memory; pass device memory or pinned host memory "
        "(cudaHostAlloc / cudaHostRegister), which the stream can write without a sync");
  }
  return Status::Ok();
}

Status publish_outcome(const ScratchCarve& c, cuda::Outcome* outcome, int frames,
                       cudaStream_t stream) {
  if (outcome == nullptr) return Status::Ok();
  VHX_CUDA_TRY(
      cudaMemcpyAsync(outcome, c.outcome, cuda::outcome_bytes(frames), cudaMemcpyDefault, stream));
  return Status::Ok();
}

cuda::Outcome* outcome_alias(cuda::Outcome* outcome) {
  if (outcome == nullptr) return nullptr;
  cudaPointerAttributes a{};
  if (cudaPointerGetAttributes(&a, outcome) != cudaSuccess) return nullptr;
  if (a.type == cudaMemoryTypeHost) return static_cast<cuda::Outcome*>(a.devicePointer);
  int device = -1;
  if (a.type == cudaMemoryTypeDevice && cudaGetDevice(&device) == cudaSuccess &&
      device == a.device) {
    return static_cast<cuda::Outcome*>(a.devicePointer);
  }
  return nullptr;
}

Status check_call_fits_plan(const cuda::Plan& plan, ConstHintMapView hints, bool graph,
                            const LinearOptions* linear) {
  const cuda::PlanShape& ps = plan.shape();
  if (plan.scratch_bytes() == 0) {
    return invalid("the plan is empty: make it with vhx::cuda::Plan::create()");
  }
  if (graph && !ps.graph)
    return invalid("the plan has no graph scratch (PlanShape::graph = false)");
  if (!graph && !ps.linear) {
    return invalid("the plan has no Lin 3D scratch (PlanShape::linear = false)");
  }
  const std::uint64_t pixels = static_cast<std::uint64_t>(hints.frames) * hints.rows * hints.cols;
  if (pixels > plan.pixels() || hints.frames > ps.frames) {
    return Status(Code::kCapacityExceeded,
                  "the call has " + std::to_string(hints.frames) + " frame(s) of " +
                      std::to_string(hints.rows) + "x" + std::to_string(hints.cols) + " (" +
                      std::to_string(pixels) + " pixels) but the plan holds " +
                      std::to_string(ps.frames) + " frame(s), " + std::to_string(plan.pixels()) +
                      " pixels; plan (or reserve()) for the larger shape, before capturing a graph",
                  pixels);
  }
  if (linear != nullptr) {
    const std::uint64_t slots = linear_slots(hints.rows, hints.cols, hints.frames, linear->tiles);
    if (slots > plan.tile_slots()) {
      return Status(Code::kCapacityExceeded,
                    "this tiling needs " + std::to_string(slots) +
                        " Lin 3D tile slots but the plan holds " +
                        std::to_string(plan.tile_slots()) +
                        "; plan with this tiling (PlanShape::tiles), or run the same call once "
                        "before capturing a graph",
                    slots);
    }
  }
  return Status::Ok();
}

}  // namespace detail

namespace cuda {

Status outcome_status(const Outcome& o) {
  if (o.code == 0) return Status::Ok();
  if (o.code != static_cast<std::int32_t>(Code::kCapacityExceeded)) {
    return Status(Code::kInternal, "outcome holds an unknown code " + std::to_string(o.code));
  }
  const std::string frames = std::to_string(o.frames_failed) + " of " + std::to_string(o.frames) +
                             " frame(s) left unexpanded";
  if (o.edges_needed > o.max_edges) {
    return Status(Code::kCapacityExceeded,
                  "graph expansion needs " + std::to_string(o.edges_needed) +
                      " edges but the edge budget (max_edges) is " + std::to_string(o.max_edges) +
                      "; " + frames,
                  o.edges_needed);
  }
  return Status(Code::kCapacityExceeded,
                "graph expansion needs " + std::to_string(o.edges_needed) +
                    " edges but the plan holds " + std::to_string(o.edge_capacity) +
                    "; reserve() (or plan) more edges and run it again; " + frames,
                o.edges_needed);
}

Status Plan::create(const PlanShape& shape, Plan* plan) {
  if (plan == nullptr) return detail::invalid("Plan::create: null plan pointer");
  *plan = Plan();
  if (shape.rows < 0 || shape.cols < 0 || shape.frames < 1) {
    return detail::invalid("plan: rows and cols must be >= 0 and frames >= 1 (got " +
                           std::to_string(shape.rows) + "x" + std::to_string(shape.cols) + "x" +
                           std::to_string(shape.frames) + ")");
  }
  std::uint64_t pixels = 0;
  Status s = detail::check_pixel_count("plan", shape.rows, shape.cols, shape.frames, &pixels);
  if (!s.ok()) return s;
  if (shape.image_channels != 0 && shape.image_channels != 1 && shape.image_channels != 3 &&
      shape.image_channels != 4) {
    return detail::invalid("plan: image_channels must be 0, 1, 3 or 4 (got " +
                           std::to_string(shape.image_channels) + ")");
  }
  if (shape.edge_capacity > 0xffffffffull) {
    return detail::invalid("plan: edge_capacity must be < 2^32 (got " +
                           std::to_string(shape.edge_capacity) + ")");
  }
  if (shape.rank_mode != RankMode::kKey && shape.rank_mode != RankMode::kSort) {
    return detail::invalid("plan: rank_mode must be kKey or kSort");
  }
  if (shape.graph_pipeline != GraphPipeline::kFused &&
      shape.graph_pipeline != GraphPipeline::kFusedSparse &&
      shape.graph_pipeline != GraphPipeline::kStaged) {
    return detail::invalid("plan: graph_pipeline must be kFused, kFusedSparse or kStaged");
  }
  LinearOptions lo;
  lo.tiles = shape.tiles;
  s = detail::check_linear_options(lo);
  if (!s.ok()) return s;
  Plan p;
  p.shape_ = shape;
  p.pixels_ = pixels;
  p.tile_slots_ =
      shape.linear ? detail::linear_slots(shape.rows, shape.cols, shape.frames, shape.tiles) : 0;
  if (shape.graph) {
    detail::ErrorStateGuard guard;
    s = detail::graph_scan_temp_bytes(pixels + 1, &p.sizes_.scan_temp);
    if (s.ok() && shape.rank_mode == RankMode::kSort) {
      s = detail::graph_sort_temp_bytes(shape.edge_capacity, &p.sizes_.sort_temp);
    }
    if (!s.ok()) return s;
  }
  // The first piece may start up to kScratchAlign - 1 bytes into the
  // caller's pointer.
  p.scratch_bytes_ = detail::layout_scratch(p, 0, nullptr) + detail::kScratchAlign;
  *plan = p;
  return Status::Ok();
}

}  // namespace cuda
}  // namespace vhx
