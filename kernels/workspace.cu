// The CUDA workspace: device memory sized once, grown only for bigger frames.
#include <cuda_runtime_api.h>

#include <algorithm>

#include "kernels/workspace_impl.h"

namespace vhx {
namespace detail {
// Defined with the kernels that use them (kernels/graph_expand.cu).
Status graph_scan_temp_bytes(std::uint64_t pixels, std::size_t* bytes);
Status graph_sort_temp_bytes(std::uint64_t edges, std::size_t* bytes);
}  // namespace detail

namespace cuda {

Workspace::Impl::~Impl() {
  if (aux != nullptr) cudaStreamDestroy(aux);
}

Status Workspace::Impl::fetch(void* dst, const void* src, std::size_t bytes) {
  if (bytes == 0) return Status::Ok();
  VHX_CUDA_TRY(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToHost, aux));
  VHX_CUDA_TRY(cudaStreamSynchronize(aux));
  return Status::Ok();
}

Status Workspace::Impl::bind_device() {
  int current = 0;
  VHX_CUDA_TRY(cudaGetDevice(&current));
  if (device < 0) {
    device = current;
    VHX_CUDA_TRY(cudaStreamCreateWithFlags(&aux, cudaStreamNonBlocking));
    VHX_CUDA_TRY(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));
    int optin = 0;
    VHX_CUDA_TRY(cudaDeviceGetAttribute(&optin, cudaDevAttrMaxSharedMemoryPerBlockOptin, device));
    smem_optin = static_cast<std::size_t>(optin);
    return Status::Ok();
  }
  if (current != device) {
    return Status(Code::kInvalidArgument, "this workspace belongs to GPU " +
                                              std::to_string(device) + " but GPU " +
                                              std::to_string(current) + " is current");
  }
  return Status::Ok();
}

static bool capturing(cudaStream_t stream) {
  cudaStreamCaptureStatus st = cudaStreamCaptureStatusNone;
  if (cudaStreamIsCapturing(stream, &st) != cudaSuccess) {
    cudaGetLastError();
    return false;
  }
  return st != cudaStreamCaptureStatusNone;
}

Status Workspace::Impl::ensure_pixels(std::uint64_t pixels, int frames, cudaStream_t stream) {
  if (pixels <= pixel_cap && frames <= frame_cap && dstats.bytes() >= detail::stats_bytes(frames)) {
    return Status::Ok();
  }
  if (capturing(stream)) {
    return Status(Code::kCapacityExceeded,
                  "the workspace holds " + std::to_string(pixel_cap) + " pixels and " +
                      std::to_string(frame_cap) + " frames but this call needs " +
                      std::to_string(pixels) + " and " + std::to_string(frames) +
                      "; call reserve() before capturing a graph",
                  pixels);
  }
  const std::uint64_t p = std::max(pixels, pixel_cap);
  const int f = std::max(frames, frame_cap);
  std::size_t scan = 0;
  Status s = detail::graph_scan_temp_bytes(p, &scan);
  if (!s.ok()) return s;
  // The owner map must be all ones; growing loses it.
  if (p > pixel_cap) owner_clean = false;
  if (s.ok()) s = pos.ensure((p + 1) * 4, "pos");
  if (s.ok()) s = node_pix.ensure(p * 4, "node_pix");
  if (s.ok()) s = node_d.ensure(p * 4, "node_d");
  if (s.ok()) s = node_rgb.ensure(p * 4, "node_rgb");
  if (s.ok()) s = cnt.ensure(p * 4, "cnt");
  if (s.ok()) s = eoff.ensure((p + 1) * 8, "eoff");
  if (s.ok()) s = owner.ensure(p * 8, "owner");
  if (s.ok()) s = scan_temp.ensure(scan, "scan_temp");
  if (s.ok()) s = dstats.ensure(detail::stats_bytes(f), "stats");
  if (s.ok()) s = hstats.ensure(detail::stats_bytes(f));
  if (s.ok()) s = hcount.ensure(16);
  if (!s.ok()) {
    pixel_cap = 0;
    frame_cap = 0;
    return s;
  }
  pixel_cap = p;
  frame_cap = f;
  if (edge_cap == 0) {
    s = ensure_edges(std::max<std::uint64_t>(std::uint64_t{1} << 16, 2 * p));
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status Workspace::Impl::ensure_edges(std::uint64_t n) {
  if (n <= edge_cap) return Status::Ok();
  Status s = edges.ensure(n * 8, "edges");
  if (!s.ok()) {
    edge_cap = 0;
    return s;
  }
  edge_cap = n;
  sort_ready = false;
  return Status::Ok();
}

Status Workspace::Impl::ensure_sort(std::uint64_t n) {
  if (sort_ready && keys.bytes() >= n * 8) return Status::Ok();
  std::size_t temp = 0;
  Status s = detail::graph_sort_temp_bytes(n, &temp);
  if (s.ok()) s = keys.ensure(n * 8, "keys");
  if (s.ok()) s = sort_temp.ensure(temp, "sort_temp");
  sort_ready = s.ok();
  return s;
}

std::size_t Workspace::Impl::bytes() const {
  return pos.bytes() + node_pix.bytes() + node_d.bytes() + node_rgb.bytes() + cnt.bytes() +
         eoff.bytes() + owner.bytes() + scan_temp.bytes() + edges.bytes() + keys.bytes() +
         sort_temp.bytes() + dstats.bytes();
}

Workspace::Workspace() : impl_(std::make_unique<Impl>()) {}
Workspace::~Workspace() = default;
Workspace::Workspace(Workspace&&) noexcept = default;
Workspace& Workspace::operator=(Workspace&&) noexcept = default;

Status Workspace::reserve(int rows, int cols, int frames, std::uint64_t edge_capacity) {
  if (rows < 0 || cols < 0 || frames < 1) {
    return Status(Code::kInvalidArgument, "reserve: rows, cols >= 0 and frames >= 1 expected");
  }
  if (edge_capacity > 0xffffffffull) {
    return Status(Code::kInvalidArgument, "reserve: at most 2^32 - 1 edges");
  }
  Status s = impl_->bind_device();
  if (!s.ok()) return s;
  const std::uint64_t pixels = static_cast<std::uint64_t>(rows) * cols * frames;
  // An explicit capacity first, so that the default one is not taken.
  if (edge_capacity > 0) s = impl_->ensure_edges(edge_capacity);
  if (s.ok()) s = impl_->ensure_pixels(pixels, frames, nullptr);
  // Lin 3D's per-tile statistics, for tilings of up to pixels / 16 tiles in
  // all (the default 8,16 needs pixels / 51), so that such calls can be
  // captured in a graph right after reserve().
  if (s.ok())
    s = impl_->slots.ensure(std::max<std::uint64_t>(64, pixels / 16) * sizeof(uint2), "slots");
  if (s.ok() && !impl_->owner_clean) {
    VHX_CUDA_TRY(cudaMemset(impl_->owner.as<void>(), 0xff, impl_->owner.bytes()));
    impl_->owner_clean = true;
  }
  return s;
}

std::uint64_t Workspace::edge_capacity() const { return impl_->edge_cap; }
std::size_t Workspace::device_bytes() const { return impl_->bytes(); }

Status Workspace::result() const {
  Impl& m = *impl_;
  if (m.last_frames == 0 || !m.graph_call) return Status::Ok();
  Status s = m.fetch(m.hstats.as<void>(), m.dstats.as<void>(), sizeof(detail::DeviceStatsHeader));
  if (!s.ok()) return s;
  const auto* h = m.hstats.as<detail::DeviceStatsHeader>();
  if (h->overflow == 0) return Status::Ok();
  if (h->needed_edges > m.last_budget) {
    return Status(Code::kCapacityExceeded,
                  "graph expansion needs " + std::to_string(h->needed_edges) +
                      " edges but the edge budget (max_edges) is " + std::to_string(m.last_budget),
                  h->needed_edges);
  }
  return Status(Code::kCapacityExceeded,
                "graph expansion needs " + std::to_string(h->needed_edges) +
                    " edges but the workspace holds " + std::to_string(m.edge_cap) +
                    "; reserve() more edges and run it again",
                h->needed_edges);
}

ExpandStats Workspace::stats(int frame) const {
  Impl& m = *impl_;
  ExpandStats sum;
  if (m.last_frames == 0) return sum;
  if (m.graph_call) {
    if (!m.fetch(m.hstats.as<void>(), m.dstats.as<void>(), detail::stats_bytes(m.last_frames)).ok())
      return sum;
    const auto* f = reinterpret_cast<const detail::DeviceFrameStats*>(
        m.hstats.as<char>() + sizeof(detail::DeviceStatsHeader));
    for (int k = 0; k < m.last_frames; ++k) {
      if (frame >= 0 && k != frame) continue;
      sum.nodes += f[k].nodes;
      sum.edges += f[k].edges;
      sum.filled += f[k].filled;
    }
    return sum;
  }
  // Lin 3D: sum the per-tile slots of every pass.
  const Impl::LinearLayout& L = m.last_linear;
  std::size_t count = 0;
  for (int t : L.tiles) {
    count += static_cast<std::size_t>((L.rows + t - 1) / t) * ((L.cols + t - 1) / t) * L.frames;
  }
  if (!m.hslots.ensure(count * sizeof(uint2)).ok()) return sum;
  if (!m.fetch(m.hslots.as<void>(), m.slots.as<void>(), count * sizeof(uint2)).ok()) return sum;
  const uint2* slot = m.hslots.as<uint2>();
  for (std::size_t k = 0; k < L.tiles.size(); ++k) {
    const std::size_t per_frame = static_cast<std::size_t>((L.rows + L.tiles[k] - 1) / L.tiles[k]) *
                                  ((L.cols + L.tiles[k] - 1) / L.tiles[k]);
    for (int f = 0; f < L.frames; ++f, slot += per_frame) {
      if (frame >= 0 && f != frame) continue;
      for (std::size_t i = 0; i < per_frame; ++i) {
        if (k == 0) sum.nodes += slot[i].x;
        sum.filled += slot[i].y;
      }
    }
  }
  return sum;
}

}  // namespace cuda
}  // namespace vhx
