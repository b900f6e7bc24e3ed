// vhx_soak: a reliability soak of the CUDA backend against the CPU reference.
//
//   vhx_soak [--cases N] [--minutes M] [--seed S] [--max-side P] [--threads T]
//            [--phase1-seconds S] [--concurrent]
//
// Phase 1: N seeded random cases (default 10000): shapes from 1x1 to
// max-side x max-side (log-uniform, default 2000), every density, radii,
// colour gate or not, 1 to 4 frames, padded pitches and frame gaps, in place
// or not, graph (both rank modes, all three pipelines; batches a block a
// frame under kFused and kFusedSparse) and Lin 3D (random
// tilings). Each case's
// GPU output and statistics must equal the CPU's bit for bit. CPU references
// run on T threads (default: all cores).
// Phase 2: M minutes (default 10) of random frames through one Workspace,
// with growth and deliberate edge overflow; every result is checked (an
// overflowing frame must come back as its sanitised input), and the GPU's
// free memory must be the same at the end as after the first minute.
// --concurrent runs phase 2 on its own thread, stream and workspace beside
// phase 1 (whose CPU references then take T - 1 threads by default), so the
// whole soak takes max(phase 1, M minutes); the memory baseline is then read
// after phase 1 has ended.
// Prints a summary and exits 1 on any difference, 0 otherwise.
#include <cuda_runtime_api.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "kernels/graph_tail.h"
#include "vhx/cuda.h"
#include "vhx/graph.h"
#include "vhx/linear.h"

namespace {

struct Options {
  long cases = 10000;
  double minutes = 10;
  unsigned seed = 1;
  int max_side = 2000;
  int threads = 0;
  double phase1_seconds = 0;  // > 0: stop phase 1 after this long (reported)
  bool concurrent = false;    // phase 2 beside phase 1, on its own thread and stream
};

bool arg(int argc, char** argv, int* i, const char* name, std::string* v) {
  if (std::strcmp(argv[*i], name) != 0) return false;
  if (*i + 1 >= argc) {
    std::fprintf(stderr, "vhx_soak: %s needs a value\n", name);
    std::exit(2);
  }
  *v = argv[++*i];
  return true;
}

vhx::HintMap random_hints(std::mt19937& rng, int rows, int cols, double density) {
  vhx::HintMap m(rows, cols);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_real_distribution<float> d(0.5f, 120.f);
  for (float& v : m.values()) {
    if (u(rng) < density) {
      v = d(rng);
    } else if (u(rng) < 0.01) {  // invalid values that read as no hint
      const float bad[] = {NAN, INFINITY, -INFINITY, -3.f, -0.f};
      v = bad[rng() % 5];
    }
  }
  return m;
}

vhx::Image random_image(std::mt19937& rng, int rows, int cols, int channels) {
  vhx::Image im(rows, cols, channels);
  // Smooth colours with a few flat regions, so the gate passes and fails.
  const int a = static_cast<int>(rng() % 7) + 1, b = static_cast<int>(rng() % 5) + 1;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      for (int k = 0; k < channels; ++k)
        im.px(r, c)[k] =
            static_cast<std::uint8_t>((r / a * 37 + c / b * 53 + k * 91 + rng() % 9) & 0xff);
  return im;
}

bool same_bits(const vhx::HintMap& a, const vhx::HintMap& b) {
  return a.values().size() == b.values().size() &&
         std::memcmp(a.data(), b.data(), a.values().size() * 4) == 0;
}

// A stack of frames in device memory with padded rows and gaps. Its copies
// and fills run on the legacy default stream, which the soak's non-blocking
// stream does not wait for (and a pageable upload may still be in flight when
// cudaMemcpy returns), so each ends with a device synchronisation.
struct Dev {
  char* base = nullptr;
  int rows, cols, frames;
  std::size_t pitch, stride;
  Dev(int r, int c, int f, int pad, int gap) : rows(r), cols(c), frames(f) {
    pitch = static_cast<std::size_t>(c + pad) * 4;
    stride = pitch * (r + gap);
    if (cudaMalloc(reinterpret_cast<void**>(&base), std::max<std::size_t>(1, stride * f)) !=
        cudaSuccess) {
      base = nullptr;
    } else {
      cudaMemset(base, 0xA5, std::max<std::size_t>(1, stride * f));
      cudaDeviceSynchronize();
    }
  }
  ~Dev() { cudaFree(base); }
  vhx::HintMapView view() const {
    return {reinterpret_cast<float*>(base), rows, cols, pitch, frames, stride};
  }
  void up(int f, const vhx::HintMap& m) {
    cudaMemcpy2D(base + stride * f, pitch, m.data(), cols * 4, cols * 4, rows,
                 cudaMemcpyHostToDevice);
    cudaDeviceSynchronize();
  }
  vhx::HintMap down(int f) const {
    vhx::HintMap m(rows, cols);
    cudaMemcpy2D(m.data(), cols * 4, base + stride * f, pitch, cols * 4, rows,
                 cudaMemcpyDeviceToHost);
    return m;
  }
};

// The graph pipelines, each drawn as often (a case's, a phase-2 call's).
constexpr vhx::cuda::GraphPipeline kPipelines[] = {vhx::cuda::GraphPipeline::kStaged,
                                                   vhx::cuda::GraphPipeline::kFused,
                                                   vhx::cuda::GraphPipeline::kFusedSparse};

const char* pipeline_name(vhx::cuda::GraphPipeline p) {
  return p == vhx::cuda::GraphPipeline::kStaged  ? " staged"
         : p == vhx::cuda::GraphPipeline::kFused ? " fused"
                                                 : " fused-sparse";
}

struct Case {
  int rows, cols, frames, channels, pad, gap;
  double density;
  bool linear, in_place, sort;
  vhx::cuda::GraphPipeline pipeline;
  vhx::GraphOptions go;
  vhx::LinearOptions lo;
  std::vector<vhx::HintMap> in;
  std::vector<vhx::Image> img;
  std::vector<vhx::HintMap> want;
  std::vector<vhx::ExpandStats> want_st;
};

Case make_case(std::mt19937& rng, int max_side) {
  Case c;
  auto side = [&] {
    const double l = std::uniform_real_distribution<double>(0, std::log(max_side))(rng);
    return std::max(1, std::min(max_side, static_cast<int>(std::exp(l))));
  };
  c.rows = side();
  c.cols = side();
  const double px = static_cast<double>(c.rows) * c.cols;
  // Up to 4 frames; 1 or 2 above a megapixel (two reach the multi-block scan
  // of edge offsets, above 2^22 pixels a call).
  c.frames = 1 + static_cast<int>(rng() % (px > 1e6 ? 2 : 4));
  const double dens[] = {0.0, 0.0005, 0.002, 0.01, 0.05, 0.2, 0.6, 1.0};
  c.density = dens[rng() % 8];
  // Dense large maps make the CPU reference slow; keep those rarer.
  if (px > 2e5 && c.density > 0.05 && rng() % 4 != 0) c.density = 0.01;
  c.channels = std::vector<int>{0, 1, 3, 4}[rng() % 4];
  c.pad = static_cast<int>(rng() % 4);
  c.gap = static_cast<int>(rng() % 3);
  c.linear = rng() % 3 == 0;
  c.in_place = rng() % 4 == 0;
  c.sort = rng() % 6 == 0;
  c.pipeline = kPipelines[rng() % 3];
  const float radii[] = {1.f, 1.5f, 2.f, 3.f, 5.f, 8.f, 12.5f, 20.f, 25.f, 40.f};
  c.go.radius = radii[rng() % 10];
  if (c.density > 0.1 && c.go.radius > 8.f) c.go.radius = 8.f;
  c.go.tau = rng() % 5 == 0 ? 0.f : std::uniform_real_distribution<float>(0.5f, 0.99f)(rng);
  c.go.order = rng() % 2 ? vhx::EdgeOrder::kLength3d : vhx::EdgeOrder::kLength2d;
  const std::vector<std::vector<int>> tilings = {
      {8, 16}, {3}, {5, 7, 11}, {1, 2}, {64}, {}, {4, 8, 16, 32}, {3, 6, 12}, {8, 64}};
  c.lo.tiles = tilings[rng() % tilings.size()];
  c.lo.extrapolate = rng() % 2;
  c.lo.border_tiles = rng() % 2;
  for (int f = 0; f < c.frames; ++f) {
    c.in.push_back(random_hints(rng, c.rows, c.cols, c.density));
    c.img.push_back(random_image(rng, c.rows, c.cols, c.channels ? c.channels : 3));
  }
  return c;
}

void reference(Case& c) {
  for (int f = 0; f < c.frames; ++f) {
    vhx::HintMap o(c.rows, c.cols);
    vhx::ExpandStats st;
    const vhx::ImageView iv = c.img[f].view();
    vhx::Status s = c.linear ? vhx::linear_expand(c.in[f].view(), o.view(), c.lo, &st)
                             : vhx::graph_expand(c.in[f].view(), c.channels ? &iv : nullptr,
                                                 o.view(), c.go, &st);
    if (!s.ok())
      std::fprintf(stderr, "vhx_soak: CPU reference failed: %s\n", s.to_string().c_str());
    c.want.push_back(std::move(o));
    c.want_st.push_back(st);
  }
}

// Runs one case on the GPU; returns the number of differing frames.
int run_case(const Case& c, vhx::cuda::Workspace& ws, cudaStream_t stream, std::string* why) {
  Dev in(c.rows, c.cols, c.frames, c.pad, c.gap);
  Dev out(c.rows, c.cols, c.frames, c.pad + 1, c.gap);
  if (in.base == nullptr || out.base == nullptr) {
    *why = "cudaMalloc failed";
    return c.frames;
  }
  for (int f = 0; f < c.frames; ++f) in.up(f, c.in[f]);
  std::vector<std::uint8_t> packed;
  std::uint8_t* d_img = nullptr;
  vhx::ImageView iv;
  if (c.channels && !c.linear) {
    const std::size_t row = static_cast<std::size_t>(c.cols) * c.channels;
    cudaMalloc(reinterpret_cast<void**>(&d_img), std::max<std::size_t>(1, row * c.rows * c.frames));
    for (int f = 0; f < c.frames; ++f)
      cudaMemcpy(d_img + row * c.rows * f, c.img[f].data(), row * c.rows, cudaMemcpyHostToDevice);
    cudaDeviceSynchronize();
    iv = vhx::ImageView{d_img, c.rows, c.cols, c.channels, row, c.frames, 0};
  }
  const Dev& target = c.in_place ? in : out;
  vhx::Status s;
  ws.set_graph_pipeline(c.pipeline);
  for (int attempt = 0; attempt < 2; ++attempt) {
    s = c.linear ? vhx::cuda::linear_expand(ws, in.view(), target.view(), c.lo, stream)
                 : vhx::cuda::graph_expand(
                       ws, in.view(), d_img ? &iv : nullptr, target.view(), c.go, stream,
                       c.sort ? vhx::cuda::RankMode::kSort : vhx::cuda::RankMode::kKey);
    if (!s.ok()) break;
    cudaStreamSynchronize(stream);
    const vhx::Status r = c.linear ? vhx::cuda::outcome_status(ws.linear_outcome())
                                   : vhx::cuda::outcome_status(ws.graph_outcome());
    if (r.ok()) break;
    s = r;
    if (r.code() != vhx::Code::kCapacityExceeded || attempt == 1) break;
    s = ws.reserve(c.rows, c.cols, c.frames, r.needed());
    if (!s.ok()) break;
    for (int f = 0; f < c.frames; ++f) in.up(f, c.in[f]);  // in place: start again
  }
  cudaFree(d_img);
  if (!s.ok()) {
    *why = s.to_string();
    return c.frames;
  }
  int bad = 0;
  for (int f = 0; f < c.frames; ++f) {
    const vhx::HintMap got = target.down(f);
    if (!same_bits(got, c.want[f])) {
      ++bad;
      // Where and how: the count of differing pixels and the first of them.
      long n = 0, first = -1;
      for (std::size_t k = 0; k < got.values().size(); ++k) {
        if (std::memcmp(&got.values()[k], &c.want[f].values()[k], 4) != 0) {
          if (first < 0) first = static_cast<long>(k);
          ++n;
        }
      }
      if (first < 0) first = 0;  // same values, different sizes: cannot happen, but no OOB read
      char buf[200];
      std::snprintf(buf, sizeof buf, "output of frame %d (%ld pixels, first (%ld,%ld): %g, CPU %g)",
                    f, n, first / c.cols, first % c.cols, got.values()[first],
                    c.want[f].values()[first]);
      *why = buf;
    } else if (ws.stats(f) != c.want_st[f]) {
      ++bad;
      const vhx::ExpandStats g = ws.stats(f), w = c.want_st[f];
      char buf[200];
      std::snprintf(
          buf, sizeof buf,
          "statistics of frame %d (nodes/edges/filled %llu/%llu/%llu, CPU %llu/%llu/%llu)", f,
          static_cast<unsigned long long>(g.nodes), static_cast<unsigned long long>(g.edges),
          static_cast<unsigned long long>(g.filled), static_cast<unsigned long long>(w.nodes),
          static_cast<unsigned long long>(w.edges), static_cast<unsigned long long>(w.filled));
      *why = buf;
    }
  }
  return bad;
}

// The first exception (a failed allocation, say) of several threads, kept to
// be rethrown on the main thread: none may end the process from a thread.
class FirstError {
 public:
  template <class F>
  void guard(F&& f) {
    try {
      f();
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_);
      if (!e_) e_ = std::current_exception();
    }
  }
  void rethrow() {
    if (e_) std::rethrow_exception(e_);
  }

 private:
  std::mutex m_;
  std::exception_ptr e_;
};

// Phase 1 on `stream`; its workspace is freed before this returns.
struct Phase1 {
  long diffs = 0;
};

Phase1 run_phase1(const Options& o, cudaStream_t stream) {
  Phase1 r;
  const auto t0 = std::chrono::steady_clock::now();

  // Phase 1, in batches: the CPU references of a batch on all threads, then
  // the GPU runs.
  long frames_checked = 0, graph_cases = 0, linear_cases = 0, pixels = 0;
  long& diffs = r.diffs;
  vhx::cuda::Workspace ws;
  const long batch = 64;
  long done = 0;
  for (long first = 0; first < o.cases; first += batch) {
    if (o.phase1_seconds > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >
            o.phase1_seconds) {
      std::printf("  phase 1 stopped after %.0f s (--phase1-seconds)\n", o.phase1_seconds);
      break;
    }
    const long n = std::min(batch, o.cases - first);
    std::vector<Case> cases;
    for (long k = 0; k < n; ++k) {
      std::mt19937 rng(o.seed * 1000003u + static_cast<unsigned>(first + k));
      cases.push_back(make_case(rng, o.max_side));
    }
    std::atomic<long> next{0};
    FirstError err;
    std::vector<std::thread> pool;
    for (int t = 0; t < o.threads; ++t)
      pool.emplace_back([&] {
        err.guard([&] {
          for (long k; (k = next++) < n;) reference(cases[k]);
        });
      });
    for (std::thread& th : pool) th.join();
    err.rethrow();
    for (long k = 0; k < n; ++k) {
      std::string why;
      const int bad = run_case(cases[k], ws, stream, &why);
      ++done;
      frames_checked += cases[k].frames;
      pixels += static_cast<long>(cases[k].frames) * cases[k].rows * cases[k].cols;
      (cases[k].linear ? linear_cases : graph_cases) += 1;
      if (bad > 0) {
        ++diffs;
        const Case& c = cases[k];
        std::printf("DIFF case %ld (seed %u): %dx%dx%d density %g R=%g channels %d %s%s%s: %s\n",
                    first + k, o.seed, c.rows, c.cols, c.frames, c.density, c.go.radius, c.channels,
                    c.linear ? "linear" : "graph", c.in_place ? " in place" : "",
                    c.linear ? "" : pipeline_name(c.pipeline), why.c_str());
      }
    }
    if ((first / batch) % 20 == 0) {
      std::printf("  %ld/%ld cases, %ld differences\n", first + n, o.cases, diffs);
      std::fflush(stdout);
    }
  }
  const double p1 = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "phase 1: %ld cases (%ld graph, %ld linear), %ld frames, %ld pixels, %ld with "
      "differences, %.0f s\n",
      done, graph_cases, linear_cases, frames_checked, pixels, diffs, p1);
  std::fflush(stdout);

  return r;
}

// Phase 2 on `stream`. With phase1 (phase 1 running beside it: kRunning,
// kDone or kFailed), the memory baseline waits for phase 1's end, and a failed
// phase 1 ends phase 2 at once.
struct Phase2 {
  long wrong = 0;
  bool warm = false;
  std::size_t free_after_warmup = 0;
  long long drift = 0;
};

enum Phase1State { kRunning, kDone, kFailed };

Phase2 run_phase2(const Options& o, cudaStream_t stream, const std::atomic<int>* phase1) {
  Phase2 r;
  // Phase 2: one workspace, random frames, growth and overflow, for M minutes.
  vhx::cuda::Workspace soak;
  std::mt19937 rng(o.seed ^ 0x5eed);
  const auto t1 = std::chrono::steady_clock::now();
  const double seconds = o.minutes * 60;
  long calls = 0, overflows = 0;
  long& wrong = r.wrong;
  std::size_t& free_after_warmup = r.free_after_warmup;
  std::size_t free_end = 0, total = 0;
  bool& warm = r.warm;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() < seconds) {
    if (phase1 != nullptr && phase1->load() == kFailed) break;
    const int rows = 1 + static_cast<int>(rng() % 400), cols = 1 + static_cast<int>(rng() % 600);
    const int frames = 1 + static_cast<int>(rng() % 3);
    const double density = std::vector<double>{0.001, 0.01, 0.05, 0.3}[rng() % 4];
    std::vector<vhx::HintMap> in;
    Dev din(rows, cols, frames, 0, 0), dout(rows, cols, frames, 0, 0);
    for (int f = 0; f < frames; ++f) {
      in.push_back(random_hints(rng, rows, cols, density));
      din.up(f, in[f]);
    }
    vhx::GraphOptions go;
    go.radius = std::vector<float>{3.f, 8.f, 20.f}[rng() % 3];
    // Now and then a budget far too small: the frames must come back
    // sanitised, and the workspace must stay usable.
    const bool starve = rng() % 5 == 0;
    if (starve) go.max_edges = rng() % 50;
    soak.set_graph_pipeline(kPipelines[rng() % 3]);
    if (!vhx::cuda::graph_expand(soak, din.view(), nullptr, dout.view(), go, stream).ok()) {
      ++wrong;
      continue;
    }
    cudaStreamSynchronize(stream);
    ++calls;
    const vhx::cuda::Outcome& oc = soak.graph_outcome();
    if (oc.code != 0) ++overflows;
    // Check one frame per call against the CPU (all of them would make the
    // CPU the bottleneck).
    const int f = static_cast<int>(rng() % frames);
    vhx::HintMap want(rows, cols);
    if (oc.frame(f).code == 0) {
      vhx::GraphOptions full = go;
      full.max_edges = vhx::GraphOptions{}.max_edges;
      (void)vhx::graph_expand(in[f].view(), nullptr, want.view(), full, nullptr);
    } else {
      for (std::size_t k = 0; k < want.values().size(); ++k) {
        const float v = in[f].values()[k];
        want.values()[k] = (v > 0.f && std::isfinite(v)) ? v : 0.f;
      }
    }
    if (!same_bits(dout.down(f), want)) ++wrong;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    // Concurrent with phase 1, the free memory after warm-up is read only once
    // phase 1 has ended and freed its workspace.
    if (!warm && el > std::min(60.0, seconds / 4) &&
        (phase1 == nullptr || phase1->load() == kDone)) {
      cudaMemGetInfo(&free_after_warmup, &total);
      warm = true;
    }
  }
  cudaMemGetInfo(&free_end, &total);
  r.drift = warm ? static_cast<long long>(free_after_warmup) - static_cast<long long>(free_end) : 0;
  std::printf(
      "phase 2: %ld calls in %.1f min (%ld with overflow), %ld wrong; GPU free memory "
      "%.1f MiB after warm-up, %.1f MiB at the end (drift %lld bytes), workspace %.1f MiB\n",
      calls, o.minutes, overflows, wrong, free_after_warmup / 1048576.0, free_end / 1048576.0,
      r.drift, soak.device_bytes() / 1048576.0);
  std::fflush(stdout);
  return r;
}

}  // namespace

static int soak(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string v;
    if (arg(argc, argv, &i, "--cases", &v))
      o.cases = std::atol(v.c_str());
    else if (arg(argc, argv, &i, "--minutes", &v))
      o.minutes = std::atof(v.c_str());
    else if (arg(argc, argv, &i, "--phase1-seconds", &v))
      o.phase1_seconds = std::atof(v.c_str());
    else if (arg(argc, argv, &i, "--seed", &v))
      o.seed = static_cast<unsigned>(std::atol(v.c_str()));
    else if (arg(argc, argv, &i, "--max-side", &v))
      o.max_side = std::max(1, std::atoi(v.c_str()));
    else if (arg(argc, argv, &i, "--threads", &v))
      o.threads = std::atoi(v.c_str());
    else if (std::strcmp(argv[i], "--concurrent") == 0)
      o.concurrent = true;
    else {
      std::fprintf(stderr,
                   "usage: vhx_soak [--cases N] [--minutes M] [--phase1-seconds S] [--seed S] "
                   "[--max-side P] [--threads T] [--concurrent]\n");
      return 2;
    }
  }
  const vhx::Status gpu = vhx::cuda_status();
  if (!gpu.ok()) {
    std::fprintf(stderr, "vhx_soak: %s\n", gpu.to_string().c_str());
    return 1;
  }
  if (o.threads <= 0)
    o.threads =
        std::max(1, static_cast<int>(std::thread::hardware_concurrency()) - (o.concurrent ? 1 : 0));
  o.threads = std::min(o.threads, 256);  // a thread that fails to start would end the process
  const bool concurrent = o.concurrent;
  std::printf("vhx_soak on %s: %ld cases, %.1f minutes, seed %u%s\n",
              vhx::cuda_device_description().c_str(), o.cases, o.minutes, o.seed,
              concurrent ? ", phases 1 and 2 concurrent" : "");
  cudaStream_t s1, s2;
  cudaStreamCreateWithFlags(&s1, cudaStreamNonBlocking);
  cudaStreamCreateWithFlags(&s2, cudaStreamNonBlocking);
  Phase1 r1;
  Phase2 r2;
  if (concurrent) {
    // Phase 2 on its own thread, stream and workspace, beside phase 1: the
    // soak takes max(phase 1, M minutes) instead of their sum.
    std::atomic<int> phase1{kRunning};
    FirstError err;
    std::thread t2([&] { err.guard([&] { r2 = run_phase2(o, s2, &phase1); }); });
    bool phase1_ok = false;
    err.guard([&] {
      r1 = run_phase1(o, s1);
      phase1_ok = true;
    });
    phase1 = phase1_ok ? kDone : kFailed;
    t2.join();
    err.rethrow();
  } else {
    r1 = run_phase1(o, s1);
    r2 = run_phase2(o, s2, nullptr);
  }
  cudaStreamDestroy(s1);
  cudaStreamDestroy(s2);
  // The workspace may grow during the soak to its largest shape; after
  // warm-up no memory may leak (a drift of more than what one growth could
  // explain, 64 MiB, fails). Concurrent, a phase 1 that outlasts phase 2 leaves
  // the drift unmeasured, which fails: the run proved less than it says.
  const bool unmeasured = concurrent && o.minutes > 0 && !r2.warm;
  if (unmeasured)
    std::printf("memory drift not measured: phase 1 outlasted phase 2 (use more --minutes)\n");
  const bool ok =
      r1.diffs == 0 && r2.wrong == 0 && !unmeasured && (!r2.warm || r2.drift < (64ll << 20));
  std::printf("vhx_soak: %s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}

int main(int argc, char** argv) {
  // No exception (a failed allocation for a large --max-side, say) ends the
  // soak without a message.
  // Batches under kFused and kFusedSparse run a block a frame from two
  // frames on (the library starts at the device's multiprocessor count), kStaged's the staged
  // pipeline: the soak's batches of 2 to 4 frames take both paths.
  vhx::detail::set_frame_blocks_min(2);
  try {
    return soak(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vhx_soak: error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "vhx_soak: error: unknown exception\n");
  }
  return 1;
}
