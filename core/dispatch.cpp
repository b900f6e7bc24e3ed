// The public entry points: validate once, then hand over to a backend.
#include <atomic>
#include <cstddef>
#include <new>

#include "core/detail/oom_status.h"
#include "core/detail/thread_slot.h"
#include "cpu/graph_cpu.h"
#include "detail/backends.h"
#include "detail/validate.h"
#include "vhx/config.h"
#include "vhx/graph.h"
#include "vhx/linear.h"

namespace vhx {

namespace {

[[maybe_unused]] Status not_built() {
  return Status(Code::kNotBuilt,
                "the CUDA backend is not in this build of vhx (configure with "
                "-DVHX_WITH_CUDA=ON on a machine with the CUDA toolkit)");
}

}  // namespace

const char* backend_name(Backend backend) {
  switch (backend) {
    case Backend::kCpu:
      return "cpu";
    case Backend::kCuda:
      return "cuda";
  }
  return "unknown";
}

bool cuda_built() { return VHX_WITH_CUDA != 0; }

Status cuda_status() {
#if VHX_WITH_CUDA
  return detail::cuda_runtime_status();
#else
  return not_built();
#endif
}

std::string cuda_device_description() {
#if VHX_WITH_CUDA
  return detail::cuda_runtime_description();
#else
  return not_built().message();
#endif
}

std::vector<Backend> available_backends() {
  std::vector<Backend> b{Backend::kCpu};
  if (cuda_status().ok()) b.push_back(Backend::kCuda);
  return b;
}

Status PinnedHostMemory::pin(const void* data, std::size_t bytes) {
  reset();
  if (bytes == 0) return Status::Ok();
  if (data == nullptr)
    return Status(Code::kInvalidArgument,
                  "pin: null pointer with " + std::to_string(bytes) + " bytes");
#if VHX_WITH_CUDA
  // cudaHostRegister takes a non-const pointer; it changes no byte.
  void* p = const_cast<void*>(data);
  Status s = detail::cuda_host_register(p, bytes);
  if (!s.ok()) return s;
  data_ = p;
  bytes_ = bytes;
  return Status::Ok();
#else
  return not_built();
#endif
}

void PinnedHostMemory::reset() noexcept {
#if VHX_WITH_CUDA
  if (data_ != nullptr) detail::cuda_host_unregister(data_);
#endif
  data_ = nullptr;
  bytes_ = 0;
}

CpuWorkspace::CpuWorkspace() noexcept = default;
CpuWorkspace::~CpuWorkspace() = default;
CpuWorkspace::CpuWorkspace(CpuWorkspace&&) noexcept = default;
CpuWorkspace& CpuWorkspace::operator=(CpuWorkspace&&) noexcept = default;
std::size_t CpuWorkspace::bytes() const noexcept {
  return scratch_ != nullptr ? scratch_->bytes() : 0;
}
void CpuWorkspace::release() noexcept { scratch_.reset(); }

namespace {

std::atomic<std::size_t> thread_keep{kThreadCpuWorkspaceKeep};

}  // namespace

namespace detail {

void set_thread_cpu_workspace_keep(std::size_t bytes) noexcept {
  thread_keep.store(bytes, std::memory_order_relaxed);
}

}  // namespace detail

// The thread's workspace hangs on a thread key (detail::ThreadSlot), not on
// a thread_local object, whose first use aborts the process where memory
// has run out; every failure here means no workspace (nullptr).
CpuWorkspace* thread_cpu_workspace() noexcept {
  static detail::ThreadSlot<CpuWorkspace> slot;
  return slot.get();
}

Status graph_expand(CpuWorkspace& ws, ConstHintMapView hints, const ImageView* image,
                    HintMapView out, const GraphOptions& options, ExpandStats* stats) {
  Status s = detail::check_graph_call(hints, image, out, options);
  if (!s.ok()) return s;
  try {
    if (ws.scratch_ == nullptr) ws.scratch_.reset(new detail::CpuGraphScratch());
    return detail::cpu_graph_expand_with(*ws.scratch_, hints, image, out, options, stats);
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "graph_expand: out of host memory");
    });
  }
}

Status graph_expand(ConstHintMapView hints, const ImageView* image, HintMapView out,
                    const GraphOptions& options, ExpandStats* stats, Backend backend) {
  Status s = detail::check_graph_call(hints, image, out, options);
  if (!s.ok()) return s;
  try {
    switch (backend) {
      case Backend::kCpu: {
        // The thread's workspace, kept while it is small (graph.h), and
        // freed by a call that ran out of memory; where none can be made,
        // a workspace of the call's own.
        CpuWorkspace* kept = thread_cpu_workspace();
        CpuWorkspace own;
        CpuWorkspace& ws = kept != nullptr ? *kept : own;
        Status r = graph_expand(ws, hints, image, out, options, stats);
        if (r.code() == Code::kOutOfMemory ||
            ws.bytes() > thread_keep.load(std::memory_order_relaxed))
          ws.release();
        return r;
      }
      case Backend::kCuda:
#if VHX_WITH_CUDA
        return detail::cuda_graph_expand_host(hints, image, out, options, stats);
#else
        return not_built();
#endif
    }
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "graph_expand: out of host memory");
    });
  }
  return detail::invalid("unknown backend");
}

Status linear_expand(ConstHintMapView hints, HintMapView out, const LinearOptions& options,
                     ExpandStats* stats, Backend backend) {
  Status s = detail::check_linear_call(hints, out, options);
  if (!s.ok()) return s;
  try {
    switch (backend) {
      case Backend::kCpu:
        return detail::cpu_linear_expand(hints, out, options, stats);
      case Backend::kCuda:
#if VHX_WITH_CUDA
        return detail::cuda_linear_expand_host(hints, out, options, stats);
#else
        return not_built();
#endif
    }
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "linear_expand: out of host memory");
    });
  }
  return detail::invalid("unknown backend");
}

}  // namespace vhx
