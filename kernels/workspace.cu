// The CUDA workspace: the easy path over Plan + Scratch. It owns a scratch
// sized by a plan, grows it for bigger calls (outside graph capture) and
// keeps each call's outcome in mapped pinned memory.
#include <cuda_runtime_api.h>

#include <algorithm>
#include <cstring>

#include "detail/validate.h"
#include "kernels/workspace_impl.h"

namespace vhx {
namespace cuda {

namespace {

const Outcome& empty_outcome_ref() {
  static const Outcome none{};
  return none;
}

std::uint64_t default_edges(std::uint64_t pixels) {
  return std::min<std::uint64_t>(0xffffffffull,
                                 std::max<std::uint64_t>(std::uint64_t{1} << 16, 2 * pixels));
}

}  // namespace

Workspace::Impl::~Impl() {
  if (own_stream != nullptr) cudaStreamDestroy(own_stream);
}

Status Workspace::Impl::bind_device() {
  int current = 0;
  VHX_CUDA_TRY(cudaGetDevice(&current));
  if (device < 0) {
    device = current;
    return Status::Ok();
  }
  if (current != device) {
    return Status(Code::kInvalidArgument, "this workspace belongs to GPU " +
                                              std::to_string(device) + " but GPU " +
                                              std::to_string(current) + " is current");
  }
  return Status::Ok();
}

Status Workspace::Impl::stream(cudaStream_t* s) {
  if (own_stream == nullptr) {
    VHX_CUDA_TRY(cudaStreamCreateWithFlags(&own_stream, cudaStreamNonBlocking));
  }
  *s = own_stream;
  return Status::Ok();
}

Status Workspace::Impl::replan(const PlanShape& shape, cudaStream_t stream) {
  if (detail::stream_capturing(stream)) {
    return Status(Code::kCapacityExceeded,
                  "the workspace holds " + std::to_string(plan.pixels()) + " pixels, " +
                      std::to_string(plan.shape().frames) + " frame(s) and " +
                      std::to_string(plan.shape().edge_capacity) +
                      " edges, less than this call needs; call reserve() before capturing a graph",
                  static_cast<std::uint64_t>(shape.frames) * shape.rows * shape.cols);
  }
  Plan p;
  VHX_TRY(Plan::create(shape, &p));
  // Growing frees the old buffers: cudaFree and cudaFreeHost wait for the
  // work that may still use them.
  plan = Plan();
  VHX_TRY(scratch.ensure(p.scratch_bytes(), "the workspace's scratch"));
  const std::size_t ob = outcome_bytes(shape.frames);
  if (graph_oc.bytes() < ob) {
    VHX_TRY(graph_oc.ensure(ob, "the workspace's graph outcome", true));
    std::memset(graph_oc.as<void>(), 0, ob);
  }
  if (linear_oc.bytes() < ob) {
    VHX_TRY(linear_oc.ensure(ob, "the workspace's Lin 3D outcome", true));
    std::memset(linear_oc.as<void>(), 0, ob);
  }
  plan = p;
  return Status::Ok();
}

Status Workspace::Impl::ensure(ConstHintMapView hints, std::uint64_t edges, RankMode mode,
                               const std::vector<int>* tiles, cudaStream_t stream) {
  const bool have = plan.scratch_bytes() > 0;
  const PlanShape& cur = plan.shape();
  const std::uint64_t pixels = static_cast<std::uint64_t>(hints.frames) * hints.rows * hints.cols;
  bool fits = have && pixels <= plan.pixels() && hints.frames <= cur.frames &&
              edges <= cur.edge_capacity &&
              (mode == RankMode::kKey || cur.rank_mode == RankMode::kSort);
  if (fits && tiles != nullptr) {
    fits = detail::linear_slots(hints.rows, hints.cols, hints.frames, *tiles) <= plan.tile_slots();
  }
  if (fits) return Status::Ok();
  PlanShape s;
  s.rows = have ? std::max(cur.rows, hints.rows) : hints.rows;
  s.cols = have ? std::max(cur.cols, hints.cols) : hints.cols;
  s.frames = have ? std::max(cur.frames, hints.frames) : hints.frames;
  std::uint64_t p = 0;
  VHX_TRY(detail::check_pixel_count("workspace", s.rows, s.cols, s.frames, &p));
  // `edges` > 0: the capacity asked for (reserve(), or what a call needed);
  // 0: the default for a first plan. A plan never shrinks.
  s.edge_capacity =
      have ? std::max(edges, cur.edge_capacity) : (edges > 0 ? edges : default_edges(p));
  s.rank_mode = (mode == RankMode::kSort || (have && cur.rank_mode == RankMode::kSort))
                    ? RankMode::kSort
                    : RankMode::kKey;
  // Lin 3D slots for the finer of the tilings seen, and at least pixels / 16.
  s.tiles = {4};
  if (have && detail::linear_slots(s.rows, s.cols, s.frames, cur.tiles) >
                  detail::linear_slots(s.rows, s.cols, s.frames, s.tiles)) {
    s.tiles = cur.tiles;
  }
  if (tiles != nullptr && detail::linear_slots(s.rows, s.cols, s.frames, *tiles) >
                              detail::linear_slots(s.rows, s.cols, s.frames, s.tiles)) {
    s.tiles = *tiles;
  }
  return replan(s, stream);
}

std::size_t Workspace::Impl::bytes() const {
  return scratch.bytes() + dev_in.bytes() + dev_out.bytes() + dev_img.bytes();
}

Workspace::Workspace() : impl_(std::make_unique<Impl>()) {}
Workspace::~Workspace() = default;
Workspace::Workspace(Workspace&&) noexcept = default;
Workspace& Workspace::operator=(Workspace&&) noexcept = default;

Status Workspace::reserve(int rows, int cols, int frames, std::uint64_t edge_capacity) {
  detail::ErrorStateGuard guard;
  if (rows < 0 || cols < 0 || frames < 1) {
    return Status(Code::kInvalidArgument, "reserve: rows, cols >= 0 and frames >= 1 expected");
  }
  if (edge_capacity > 0xffffffffull) {
    return Status(Code::kInvalidArgument, "reserve: at most 2^32 - 1 edges");
  }
  std::uint64_t pixels = 0;
  VHX_TRY(detail::check_pixel_count("reserve", rows, cols, frames, &pixels));
  VHX_TRY(impl_->bind_device());
  const HintMapView shape{reinterpret_cast<float*>(16), rows, cols,
                          static_cast<std::size_t>(cols) * 4, frames};
  const std::uint64_t edges = edge_capacity > 0 ? edge_capacity : default_edges(pixels);
  const std::vector<int> fine{4};
  return impl_->ensure(shape, edges, RankMode::kKey, &fine, nullptr);
}

std::uint64_t Workspace::edge_capacity() const { return impl_->plan.shape().edge_capacity; }
std::size_t Workspace::device_bytes() const { return impl_->bytes(); }
std::size_t Workspace::host_bytes() const {
  return impl_->host_map.bytes() + impl_->host_img.bytes();
}
const Plan& Workspace::plan() const { return impl_->plan; }
void Workspace::set_graph_pipeline(GraphPipeline pipeline) { impl_->pipeline = pipeline; }
GraphPipeline Workspace::graph_pipeline() const { return impl_->pipeline; }

const Outcome& Workspace::graph_outcome() const {
  if (impl_->graph_oc.bytes() == 0) return empty_outcome_ref();
  return *impl_->graph_oc.as<const Outcome>();
}
const Outcome& Workspace::linear_outcome() const {
  if (impl_->linear_oc.bytes() == 0) return empty_outcome_ref();
  return *impl_->linear_oc.as<const Outcome>();
}

Status Workspace::result() const {
  const Outcome& g = graph_outcome();
  if (g.kind == 1) {
    Status s = outcome_status(g);
    if (!s.ok()) return s;
  }
  const Outcome& l = linear_outcome();
  if (l.kind == 2) return outcome_status(l);
  return Status::Ok();
}

ExpandStats Workspace::stats(int frame) const {
  if (impl_->last_kind == 0) return ExpandStats{};
  const Outcome& o = impl_->last_kind == 1 ? graph_outcome() : linear_outcome();
  if (frame < 0) return o.total;
  if (static_cast<std::uint32_t>(frame) >= o.frames) return ExpandStats{};
  return o.frame(frame).stats;
}

Status graph_expand(Workspace& ws, ConstHintMapView hints, const ImageView* image, HintMapView out,
                    const GraphOptions& options, cudaStream_t stream, RankMode mode) {
  detail::ErrorStateGuard guard;
  VHX_TRY(detail::check_graph_call(hints, image, out, options));
  if (mode != RankMode::kKey && mode != RankMode::kSort) {
    return detail::invalid("rank mode must be kKey or kSort");
  }
  Workspace::Impl& w = *ws.impl();
  VHX_TRY(w.bind_device());
  VHX_TRY(w.ensure(hints, 0, mode, nullptr, stream));
  detail::ScratchCarve c;
  VHX_TRY(detail::carve_scratch(w.plan, w.view(), &c));
  w.last_kind = 1;
  return detail::graph_expand_carved(w.plan, c, hints, image, out, options,
                                     w.graph_oc.as<Outcome>(), stream, mode, w.pipeline);
}

Status linear_expand(Workspace& ws, ConstHintMapView hints, HintMapView out,
                     const LinearOptions& options, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  VHX_TRY(detail::check_linear_call(hints, out, options));
  Workspace::Impl& w = *ws.impl();
  VHX_TRY(w.bind_device());
  VHX_TRY(w.ensure(hints, 0, RankMode::kKey, &options.tiles, stream));
  detail::ScratchCarve c;
  VHX_TRY(detail::carve_scratch(w.plan, w.view(), &c));
  w.last_kind = 2;
  return detail::linear_expand_carved(w.plan, c, hints, out, options, w.linear_oc.as<Outcome>(),
                                      stream);
}

}  // namespace cuda
}  // namespace vhx
