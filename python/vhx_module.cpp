// The `vhx._vhx` extension: vhx's expansions, guidance operators, stereo
// matcher and file I/O over raw array descriptions (pointer, shape, byte
// strides), host or CUDA device memory. The Python layer (vhx/__init__.py)
// turns NumPy arrays, __cuda_array_interface__ objects (PyTorch, CuPy) and
// DLPack capsules into those descriptions; nothing here copies device data.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "core/detail/thread_slot.h"
#include "vhx/graph.h"
#include "vhx/guidance.h"
#include "vhx/io.h"
#include "vhx/linear.h"
#include "vhx/stereo.h"
#include "vhx/viz.h"
#if VHX_PY_WITH_CUDA
#include <cuda_runtime_api.h>

#include "vhx/cuda.h"
#include "vhx/cuda_guidance.h"
#include "vhx/cuda_stereo.h"
#endif

namespace py = pybind11;

namespace {

// vhx's Status as a Python exception: bad arguments are ValueError, a build
// without the backend NotImplementedError, everything from CUDA RuntimeError.
void raise(const vhx::Status& s) {
  if (s.ok()) return;
  switch (s.code()) {
    case vhx::Code::kInvalidArgument:
    case vhx::Code::kFormatError:
    case vhx::Code::kCapacityExceeded:
      throw py::value_error(s.to_string());
    case vhx::Code::kNotBuilt:
      throw std::runtime_error(s.to_string());
    case vhx::Code::kIoError:
      throw py::value_error(s.to_string());
    default:
      throw std::runtime_error(s.to_string());
  }
}

// An array as the Python layer describes it: a dict with ptr, shape (ints),
// strides (bytes), dtype ("f4" or "u1"), device ("cpu" or "cuda").
struct Desc {
  std::uintptr_t ptr = 0;
  std::vector<long long> shape, strides;
  std::string dtype, device;
};

Desc desc(const py::dict& d) {
  Desc r;
  r.ptr = d["ptr"].cast<std::uintptr_t>();
  r.shape = d["shape"].cast<std::vector<long long>>();
  r.strides = d["strides"].cast<std::vector<long long>>();
  r.dtype = d["dtype"].cast<std::string>();
  r.device = d["device"].cast<std::string>();
  return r;
}

[[noreturn]] void type_error(const std::string& m) { throw py::type_error(m); }

// (H, W) or (N, H, W) float32 with contiguous columns.
vhx::HintMapView map_view(const Desc& d, const char* name) {
  if (d.dtype != "f4") type_error(std::string(name) + ": float32 expected (got " + d.dtype + ")");
  if (d.shape.size() != 2 && d.shape.size() != 3)
    throw py::value_error(std::string(name) + ": shape (H, W) or (N, H, W) expected");
  const bool batch = d.shape.size() == 3;
  const std::size_t k = batch ? 1 : 0;
  vhx::HintMapView v;
  v.data = reinterpret_cast<float*>(d.ptr);
  v.frames = batch ? static_cast<int>(d.shape[0]) : 1;
  v.rows = static_cast<int>(d.shape[k]);
  v.cols = static_cast<int>(d.shape[k + 1]);
  if (d.strides[k + 1] != 4 && v.cols > 1)
    throw py::value_error(std::string(name) + ": columns must be contiguous");
  v.pitch =
      static_cast<std::size_t>(v.rows > 1 ? d.strides[k] : static_cast<long long>(v.cols) * 4);
  if (v.pitch < static_cast<std::size_t>(v.cols) * 4)
    v.pitch = static_cast<std::size_t>(v.cols) * 4;
  v.frame_stride = batch && v.frames > 1 ? static_cast<std::size_t>(d.strides[0]) : 0;
  return v;
}

#if VHX_PY_WITH_CUDA
// Whether two maps' byte ranges (first pixel to last pixel) overlap.
bool overlaps(const vhx::HintMapView& a, const vhx::HintMapView& b) {
  auto span = [](const vhx::HintMapView& v) {
    const auto lo = reinterpret_cast<std::uintptr_t>(v.data);
    if (v.rows <= 0 || v.cols <= 0 || v.frames <= 0) return std::make_pair(lo, lo);
    const std::uintptr_t hi = lo + static_cast<std::uintptr_t>(v.frames - 1) * v.stride() +
                              static_cast<std::uintptr_t>(v.rows - 1) * v.pitch +
                              static_cast<std::uintptr_t>(v.cols) * sizeof(float);
    return std::make_pair(lo, hi);
  };
  const auto x = span(a), y = span(b);
  return x.first < x.second && y.first < y.second && x.first < y.second && y.first < x.second;
}
#endif

// (H, W), (H, W, C) or (N, H, W, C) uint8, interleaved channels.
vhx::ImageView image_view(const Desc& d, int frames) {
  if (d.dtype != "u1") type_error("image: uint8 expected (got " + d.dtype + ")");
  vhx::ImageView v;
  v.data = reinterpret_cast<const std::uint8_t*>(d.ptr);
  std::size_t k = 0;
  if (d.shape.size() == 4) {
    v.frames = static_cast<int>(d.shape[0]);
    v.frame_stride = v.frames > 1 ? static_cast<std::size_t>(d.strides[0]) : 0;
    k = 1;
  } else if (d.shape.size() == 3 && frames > 1) {
    throw py::value_error("image: a batch of hints needs images of shape (N, H, W, C)");
  } else if (d.shape.size() != 2 && d.shape.size() != 3) {
    throw py::value_error("image: shape (H, W), (H, W, C) or (N, H, W, C) expected");
  }
  v.rows = static_cast<int>(d.shape[k]);
  v.cols = static_cast<int>(d.shape[k + 1]);
  v.channels = d.shape.size() == k + 3 ? static_cast<int>(d.shape[k + 2]) : 1;
  if (v.channels > 1 && d.strides[k + 2] != 1)
    throw py::value_error("image: channels must be interleaved (contiguous)");
  if (v.cols > 1 && d.strides[k + 1] != v.channels)
    throw py::value_error("image: pixels must be contiguous");
  v.pitch = static_cast<std::size_t>(v.rows > 1 ? d.strides[k]
                                                : static_cast<long long>(v.cols) * v.channels);
  return v;
}

py::dict stats_dict(const vhx::ExpandStats& s) {
  py::dict d;
  d["nodes"] = s.nodes;
  d["edges"] = s.edges;
  d["filled"] = s.filled;
  return d;
}

#if VHX_PY_WITH_CUDA
cudaStream_t as_stream(std::uintptr_t s) { return reinterpret_cast<cudaStream_t>(s); }

// The workspace for device arrays: one per host thread and device, from the
// library (kept, so repeated calls allocate nothing); nullptr where the host
// has no memory for it.
vhx::cuda::Workspace* workspace() { return vhx::cuda::thread_workspace(); }

vhx::Status no_workspace() {
  return vhx::Status(vhx::Code::kOutOfMemory, "out of host memory for the thread's CUDA workspace");
}
#endif

// The CPU graph expansion's buffers: the library's workspace of the host
// thread (kept, so repeated calls on frames of one size touch no fresh pages;
// this module keeps it whatever its size). nullptr where it cannot be made.
vhx::CpuWorkspace* cpu_workspace() { return vhx::thread_cpu_workspace(); }

vhx::GraphOptions graph_options(float radius, float tau, const std::string& order) {
  vhx::GraphOptions o;
  o.radius = radius;
  o.tau = tau;
  if (order == "3d") {
    o.order = vhx::EdgeOrder::kLength3d;
  } else if (order == "2d") {
    o.order = vhx::EdgeOrder::kLength2d;
  } else {
    throw py::value_error("order must be '3d' or '2d' (got '" + order + "')");
  }
  return o;
}

vhx::Backend backend_of(const std::string& b) {
  if (b == "cpu") return vhx::Backend::kCpu;
  if (b == "cuda") return vhx::Backend::kCuda;
  throw py::value_error("backend must be 'cpu' or 'cuda' (got '" + b + "')");
}

py::dict graph_expand(const py::dict& hints_d, const py::object& image_d, const py::dict& out_d,
                      float radius, float tau, const std::string& order, const std::string& backend,
                      std::uintptr_t stream) {
  const Desc h = desc(hints_d), o = desc(out_d);
  const vhx::HintMapView hv = map_view(h, "hints"), ov = map_view(o, "out");
  vhx::ImageView iv;
  const bool has_image = !image_d.is_none();
  if (has_image) iv = image_view(desc(image_d.cast<py::dict>()), hv.frames);
  const vhx::GraphOptions opt = graph_options(radius, tau, order);
  vhx::ExpandStats st;
  if (h.device == "cpu") {
    const vhx::Backend b = backend_of(backend);  // may raise: before the GIL is let go
    vhx::Status s;
    {
      py::gil_scoped_release nogil;
      vhx::CpuWorkspace* ws = b == vhx::Backend::kCpu ? cpu_workspace() : nullptr;
      // Without a workspace of the thread's, the plain call (its own).
      s = ws != nullptr ? vhx::graph_expand(*ws, hv, has_image ? &iv : nullptr, ov, opt, &st)
                        : vhx::graph_expand(hv, has_image ? &iv : nullptr, ov, opt, &st, b);
    }
    raise(s);
    return stats_dict(st);
  }
#if VHX_PY_WITH_CUDA
  // The run again below starts from the hints, which an output in their
  // memory would already have overwritten (the frames that fit are
  // expanded even when others overflow): refused, not answered wrongly.
  if (overlaps(hv, ov)) {
    throw py::value_error(
        "graph_expand on the GPU: out shares memory with hints; pass another out (a call "
        "whose edges outgrow the workspace runs again from the hints)");
  }
  vhx::Status s;
  {
    py::gil_scoped_release nogil;
    vhx::cuda::Workspace* wsp = workspace();
    cudaStream_t cs = as_stream(stream);
    if (wsp == nullptr) s = no_workspace();
    // Queue on the caller's stream, then wait for it to learn the outcome;
    // grow and run again when the frames need more edges.
    for (int attempt = 0; wsp != nullptr && attempt < 2; ++attempt) {
      vhx::cuda::Workspace& ws = *wsp;
      s = vhx::cuda::graph_expand(ws, hv, has_image ? &iv : nullptr, ov, opt, cs);
      if (!s.ok()) break;
      const cudaError_t e = cudaStreamSynchronize(cs);
      if (e != cudaSuccess) {
        s = vhx::Status(vhx::Code::kCudaError,
                        std::string("cudaStreamSynchronize: ") + cudaGetErrorString(e));
        break;
      }
      s = vhx::cuda::outcome_status(ws.graph_outcome());
      if (s.ok() || s.code() != vhx::Code::kCapacityExceeded || s.needed() > opt.max_edges ||
          attempt == 1)
        break;
      s = ws.reserve(hv.rows, hv.cols, hv.frames, s.needed());
      if (!s.ok()) break;
    }
    if (s.ok()) st = wsp->graph_outcome().total;
  }
  raise(s);
  return stats_dict(st);
#else
  (void)stream;
  throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
}

py::dict linear_expand(const py::dict& hints_d, const py::dict& out_d,
                       const std::vector<int>& tiles, bool extrapolate, bool border_tiles,
                       const std::string& backend, std::uintptr_t stream, bool want_stats) {
  const Desc h = desc(hints_d), o = desc(out_d);
  const vhx::HintMapView hv = map_view(h, "hints"), ov = map_view(o, "out");
  vhx::LinearOptions opt;
  opt.tiles = tiles;
  opt.extrapolate = extrapolate;
  opt.border_tiles = border_tiles;
  vhx::ExpandStats st;
  vhx::Status s;
  if (h.device == "cpu") {
    const vhx::Backend b = backend_of(backend);  // may raise: before the GIL is let go
    {
      py::gil_scoped_release nogil;
      s = vhx::linear_expand(hv, ov, opt, &st, b);
    }
    raise(s);
    return stats_dict(st);
  }
#if VHX_PY_WITH_CUDA
  {
    py::gil_scoped_release nogil;
    vhx::cuda::Workspace* ws = workspace();
    s = ws != nullptr ? vhx::cuda::linear_expand(*ws, hv, ov, opt, as_stream(stream))
                      : no_workspace();
    if (s.ok() && want_stats) {
      const cudaError_t e = cudaStreamSynchronize(as_stream(stream));
      if (e != cudaSuccess) s = vhx::Status(vhx::Code::kCudaError, cudaGetErrorString(e));
      if (s.ok()) st = ws->linear_outcome().total;
    }
  }
  raise(s);
  return stats_dict(st);
#else
  (void)stream;
  (void)want_stats;
  throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
}

void downsample_hints(const py::dict& in_d, const py::dict& out_d, int scale,
                      const std::string& mode, std::uintptr_t stream) {
  const Desc i = desc(in_d), o = desc(out_d);
  const vhx::HintMapView iv = map_view(i, "hints"), ov = map_view(o, "out");
  vhx::guidance::Downsample m;
  if (mode == "nearest") {
    m = vhx::guidance::Downsample::kNearest;
  } else if (mode == "valid-mean") {
    m = vhx::guidance::Downsample::kValidMean;
  } else {
    throw py::value_error("mode must be 'nearest' or 'valid-mean' (got '" + mode + "')");
  }
  vhx::Status s;
  if (i.device == "cpu") {
    py::gil_scoped_release nogil;
    s = vhx::guidance::downsample_hints(iv, ov, scale, m);
  } else {
#if VHX_PY_WITH_CUDA
    py::gil_scoped_release nogil;
    s = vhx::cuda::downsample_hints(iv, ov, scale, m, as_stream(stream));
#else
    (void)stream;
    throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
  }
  raise(s);
}

// Tensors of the guidance operators: contiguous float32, the shape given.
const float* tensor(const Desc& d, const char* name, std::size_t rank) {
  if (d.dtype != "f4") type_error(std::string(name) + ": float32 expected (got " + d.dtype + ")");
  if (d.shape.size() != rank)
    throw py::value_error(std::string(name) + ": " + std::to_string(rank) + " dimensions expected");
  long long expect = 4;
  for (std::size_t k = rank; k-- > 0;) {
    if (d.shape[k] > 1 && d.strides[k] != expect)
      throw py::value_error(std::string(name) + ": a contiguous tensor is expected");
    expect *= d.shape[k];
  }
  return reinterpret_cast<const float*>(d.ptr);
}

void gsm_modulate(const py::dict& in_d, const py::dict& out_d, const py::dict& hints_d, float k,
                  float c, std::uintptr_t stream) {
  const Desc i = desc(in_d), o = desc(out_d), h = desc(hints_d);
  const float* in = tensor(i, "volume", 5);
  float* out = const_cast<float*>(tensor(o, "out", 5));
  vhx::guidance::VolumeShape sh{static_cast<int>(i.shape[0]), static_cast<int>(i.shape[1]),
                                static_cast<int>(i.shape[2]), static_cast<int>(i.shape[3]),
                                static_cast<int>(i.shape[4])};
  const vhx::HintMapView hv = map_view(h, "hints");
  vhx::guidance::GsmOptions go{k, c};
  vhx::Status s;
  if (i.device == "cpu") {
    py::gil_scoped_release nogil;
    s = vhx::guidance::gsm_modulate(in, out, sh, hv, go);
  } else {
#if VHX_PY_WITH_CUDA
    py::gil_scoped_release nogil;
    s = vhx::cuda::gsm_modulate(in, out, sh, hv, go, as_stream(stream));
#else
    (void)stream;
    throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
  }
  raise(s);
}

void hint_search_range(const py::dict& hints_d, const py::dict& out_d, float alpha, float dmin,
                       float dmax, int candidates, std::uintptr_t stream) {
  const Desc h = desc(hints_d), o = desc(out_d);
  const vhx::HintMapView hv = map_view(h, "hints");
  float* out = const_cast<float*>(tensor(o, "out", 4));
  vhx::guidance::SearchRangeOptions so{alpha, dmin, dmax, candidates};
  vhx::Status s;
  if (h.device == "cpu") {
    py::gil_scoped_release nogil;
    s = vhx::guidance::hint_search_range(hv, out, so);
  } else {
#if VHX_PY_WITH_CUDA
    py::gil_scoped_release nogil;
    s = vhx::cuda::hint_search_range(hv, out, so, as_stream(stream));
#else
    (void)stream;
    throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
  }
  raise(s);
}

void confidence_filter(const py::dict& fl_d, const py::dict& fr_d, const py::dict& hints_d,
                       const py::dict& filtered_d, const py::dict& conf_d, float tau,
                       std::uintptr_t stream) {
  const Desc fl = desc(fl_d), fr = desc(fr_d), h = desc(hints_d), f = desc(filtered_d),
             c = desc(conf_d);
  const float* l = tensor(fl, "features_left", 4);
  const float* r = tensor(fr, "features_right", 4);
  vhx::guidance::FeatureShape sh{static_cast<int>(fl.shape[0]), static_cast<int>(fl.shape[1]),
                                 static_cast<int>(fl.shape[2]), static_cast<int>(fl.shape[3])};
  const vhx::HintMapView hv = map_view(h, "hints"), fv = map_view(f, "filtered"),
                         cv = map_view(c, "confidence");
  vhx::Status s;
  if (fl.device == "cpu") {
    py::gil_scoped_release nogil;
    s = vhx::guidance::confidence_filter(l, r, sh, hv, fv, cv,
                                         vhx::guidance::ConfidenceOptions{tau});
  } else {
#if VHX_PY_WITH_CUDA
    py::gil_scoped_release nogil;
    s = vhx::cuda::confidence_filter(l, r, sh, hv, fv, cv, vhx::guidance::ConfidenceOptions{tau},
                                     as_stream(stream));
#else
    (void)stream;
    throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
  }
  raise(s);
}

py::dict stereo(const py::dict& left_d, const py::dict& right_d, const py::object& hints_d,
                const py::dict& out_d, const py::dict& opts, std::uintptr_t stream) {
  const Desc ld = desc(left_d), rd = desc(right_d), od = desc(out_d);
  const vhx::HintMapView ov = map_view(od, "out");
  const vhx::ImageView lv = image_view(ld, ov.frames), rv = image_view(rd, ov.frames);
  vhx::HintMapView hv;
  const bool has_hints = !hints_d.is_none();
  if (has_hints) hv = map_view(desc(hints_d.cast<py::dict>()), "hints");
  const vhx::ConstHintMapView chv = hv;
  vhx::StereoOptions o;
  o.max_disparity = opts["max_disparity"].cast<int>();
  o.paths = opts["paths"].cast<int>();
  o.p1 = opts["p1"].cast<int>();
  o.p2 = opts["p2"].cast<int>();
  o.adaptive_p2 = opts["adaptive_p2"].cast<bool>();
  o.subpixel = opts["subpixel"].cast<bool>();
  o.lr_tolerance = opts["lr_tolerance"].cast<int>();
  o.median = opts["median"].cast<bool>();
  const std::string g = opts["guidance"].cast<std::string>();
  if (g == "gsm") {
    o.guidance = vhx::StereoGuidance::kGsm;
  } else if (g == "range") {
    o.guidance = vhx::StereoGuidance::kRange;
  } else if (g == "none") {
    o.guidance = vhx::StereoGuidance::kNone;
  } else {
    throw py::value_error("guidance must be 'gsm', 'range' or 'none' (got '" + g + "')");
  }
  o.gsm_k = opts["gsm_k"].cast<int>();
  o.gsm_c = opts["gsm_c"].cast<float>();
  o.range_delta = opts["delta"].cast<float>();
  vhx::StereoStats st;
  vhx::Status s;
  if (ld.device == "cpu") {
    // Python objects are read before the GIL is released (reading `opts`
    // without it crashed Python 3.12 on the GPU machine).
    const vhx::Backend backend = backend_of(opts["backend"].cast<std::string>());
    py::gil_scoped_release nogil;
    s = vhx::stereo_match(lv, rv, has_hints ? &chv : nullptr, ov, o, &st, backend);
  } else {
#if VHX_PY_WITH_CUDA
    py::gil_scoped_release nogil;
    // Scratch per host thread, kept between calls and freed when the thread
    // exits; on a thread key, not a thread_local (ThreadSlot says why).
    struct Cache {
      void* p = nullptr;
      std::size_t bytes = 0;
      vhx::cuda::Outcome* oc = nullptr;
      int frames = 0;
      ~Cache() {
        cudaFree(p);
        cudaFreeHost(oc);
      }
    };
    static vhx::detail::ThreadSlot<Cache> slot;
    Cache* cache = slot.get();
    if (cache == nullptr)
      s = vhx::Status(vhx::Code::kOutOfMemory, "stereo: out of host memory for the thread's cache");
    vhx::cuda::StereoPlan plan;
    if (s.ok())
      s = vhx::cuda::StereoPlan::create({lv.rows, lv.cols, lv.frames, o.max_disparity}, &plan);
    if (s.ok() && cache->bytes < plan.scratch_bytes()) {
      cudaFree(cache->p);
      cache->p = nullptr;
      cache->bytes = 0;
      if (cudaMalloc(&cache->p, plan.scratch_bytes()) != cudaSuccess) {
        s = vhx::Status(vhx::Code::kOutOfMemory, "stereo: cannot allocate " +
                                                     std::to_string(plan.scratch_bytes()) +
                                                     " bytes of GPU scratch");
      } else {
        cache->bytes = plan.scratch_bytes();
      }
    }
    if (s.ok() && cache->frames < lv.frames) {
      cudaFreeHost(cache->oc);
      cache->oc = nullptr;
      cache->frames = 0;
      if (cudaHostAlloc(reinterpret_cast<void**>(&cache->oc), vhx::cuda::outcome_bytes(lv.frames),
                        cudaHostAllocMapped) == cudaSuccess) {
        cache->frames = lv.frames;
      } else {
        cache->oc = nullptr;
        s = vhx::Status(vhx::Code::kOutOfMemory, "stereo: cannot allocate the pinned outcome of " +
                                                     std::to_string(lv.frames) + " frame(s)");
      }
    }
    if (s.ok())
      s = vhx::cuda::stereo_match(plan, {cache->p, cache->bytes}, lv, rv,
                                  has_hints ? &chv : nullptr, ov, o, cache->oc, as_stream(stream));
    if (s.ok()) {
      const cudaError_t e = cudaStreamSynchronize(as_stream(stream));
      if (e != cudaSuccess)
        s = vhx::Status(vhx::Code::kCudaError,
                        std::string("stereo: cudaStreamSynchronize: ") + cudaGetErrorString(e));
    }
    if (s.ok()) {
      st.pixels = static_cast<std::uint64_t>(lv.frames) * lv.rows * lv.cols;
      st.valid = cache->oc->total.filled;
      st.guided = cache->oc->total.nodes;
    }
#else
    (void)stream;
    throw std::runtime_error("this build of vhx has no CUDA backend");
#endif
  }
  raise(s);
  py::dict d;
  d["pixels"] = st.pixels;
  d["valid"] = st.valid;
  d["guided"] = st.guided;
  return d;
}

// ---- DLPack (the public ABI of dlpack.h, version 0.x: DLManagedTensor) --------

struct DLDeviceABI {
  std::int32_t device_type;  // 1 CPU, 2 CUDA
  std::int32_t device_id;
};
struct DLDataTypeABI {
  std::uint8_t code;  // 0 int, 1 uint, 2 float
  std::uint8_t bits;
  std::uint16_t lanes;
};
struct DLTensorABI {
  void* data;
  DLDeviceABI device;
  std::int32_t ndim;
  DLDataTypeABI dtype;
  std::int64_t* shape;
  std::int64_t* strides;  // in elements; null: C-contiguous
  std::uint64_t byte_offset;
};
struct DLManagedTensorABI {
  DLTensorABI dl_tensor;
  void* manager_ctx;
  void (*deleter)(DLManagedTensorABI*);
};

// A capsule from obj.__dlpack__() as a description. The capsule keeps its
// name, so its destructor (run when Python drops it) releases the tensor;
// the producing object itself stays alive in the caller.
py::dict dlpack_desc(const py::capsule& cap) {
  if (std::string(cap.name() ? cap.name() : "") != "dltensor")
    throw py::type_error("not an unconsumed DLPack capsule");
  const auto* m = static_cast<const DLManagedTensorABI*>(cap.get_pointer());
  const DLTensorABI& t = m->dl_tensor;
  py::dict d;
  if (t.device.device_type != 1 && t.device.device_type != 2)
    throw py::type_error("DLPack: only CPU and CUDA tensors are supported");
  d["device"] = t.device.device_type == 2 ? "cuda" : "cpu";
  d["device_id"] = t.device.device_id;
  std::string dtype;
  if (t.dtype.code == 2 && t.dtype.bits == 32 && t.dtype.lanes == 1) dtype = "f4";
  if (t.dtype.code == 1 && t.dtype.bits == 8 && t.dtype.lanes == 1) dtype = "u1";
  if (dtype.empty()) dtype = "other";
  const int elem = t.dtype.bits / 8;
  d["dtype"] = dtype;
  std::vector<long long> shape(t.shape, t.shape + t.ndim), strides(t.ndim);
  long long s = elem;
  for (int k = t.ndim - 1; k >= 0; --k) {
    strides[k] = t.strides != nullptr ? t.strides[k] * elem : s;
    s *= shape[k];
  }
  d["shape"] = shape;
  d["strides"] = strides;
  d["ptr"] = reinterpret_cast<std::uintptr_t>(static_cast<char*>(t.data) + t.byte_offset);
  return d;
}

}  // namespace

PYBIND11_MODULE(_vhx, m) {
  m.doc() = "vhx: expansion of sparse stereo hints (WACV 2023); see vhx/__init__.py";
  m.def("graph_expand", &graph_expand);
  m.def("linear_expand", &linear_expand);
  m.def("downsample_hints", &downsample_hints);
  m.def("gsm_modulate", &gsm_modulate);
  m.def("hint_search_range", &hint_search_range);
  m.def("confidence_filter", &confidence_filter);
  m.def("stereo", &stereo);
  m.def("dlpack_desc", &dlpack_desc);
  m.def("cpu_workspace_bytes", [] {
    vhx::CpuWorkspace* ws = cpu_workspace();
    return ws != nullptr ? ws->bytes() : std::size_t{0};
  });
  m.def("release_cpu_workspace", [] {
    if (vhx::CpuWorkspace* ws = cpu_workspace()) ws->release();
  });
  m.def("cuda_built", &vhx::cuda_built);
  m.def("cuda_available", [] { return vhx::cuda_status().ok(); });
  m.def("cuda_device_description", &vhx::cuda_device_description);
  m.attr("__version__") = VHX_PY_VERSION;
  // Files: read as (bytes of float32, rows, cols) / (bytes, rows, cols, channels).
  m.def("read_hints", [](const std::string& path, int rows, int cols) {
    vhx::HintMap h;
    vhx::HintReadOptions o;
    o.rows = rows;
    o.cols = cols;
    raise(vhx::read_hints(path, &h, o));
    return py::make_tuple(py::bytes(reinterpret_cast<const char*>(h.data()), h.values().size() * 4),
                          h.rows(), h.cols());
  });
  m.def("write_hints", [](const std::string& path, const py::dict& d) {
    const vhx::HintMapView v = map_view(desc(d), "map");
    if (desc(d).device != "cpu")
      throw py::value_error("write_hints: a host (NumPy) array is expected");
    raise(vhx::write_hints(path, v));
  });
  m.def("read_image", [](const std::string& path) {
    vhx::Image img;
    raise(vhx::read_image(path, &img));
    return py::make_tuple(
        py::bytes(reinterpret_cast<const char*>(img.data()),
                  static_cast<std::size_t>(img.rows()) * img.cols() * img.channels()),
        img.rows(), img.cols(), img.channels());
  });
  m.def("write_image", [](const std::string& path, const py::dict& d) {
    const Desc ds = desc(d);
    const vhx::ImageView v = image_view(ds, 1);
    vhx::Image img(v.rows, v.cols, v.channels);
    for (int r = 0; r < v.rows; ++r)
      std::memcpy(img.px(r, 0), v.row(0, r), static_cast<std::size_t>(v.cols) * v.channels);
    raise(vhx::write_image(path, img));
  });
  m.def("colorize", [](const py::dict& d, float vmin, float vmax) {
    const vhx::HintMapView v = map_view(desc(d), "map");
    vhx::ColorScale sc{vmin, vmax};
    if (!(vmax > vmin)) sc = vhx::common_scale({v});
    const vhx::Image img = vhx::colorize(v, sc);
    return py::make_tuple(py::bytes(reinterpret_cast<const char*>(img.data()),
                                    static_cast<std::size_t>(img.rows()) * img.cols() * 3),
                          img.rows(), img.cols());
  });
}
